"""JPEG's quantisation as the detector sees it: the steps of a decoded frame, and the share of a
pattern's energy they keep."""
import cv2
import numpy as np
import pytest

from hri_sim.tags import TagDetector, render_tag
from hri_sim.tags.jpeg import STANDARD_LUMINANCE, quantisation_steps, surviving_share


def ijg_table(quality):
    s = 5000 / quality if quality < 50 else 200 - 2 * quality
    return np.clip(np.floor((STANDARD_LUMINANCE * s + 50) / 100), 1, 255)


def jpeg(img, quality):
    ok, buf = cv2.imencode(".jpg", img, [cv2.IMWRITE_JPEG_QUALITY, quality])
    assert ok
    return cv2.imdecode(buf, cv2.IMREAD_GRAYSCALE)


def textured(seed=0, shape=(240, 320)):
    rng = np.random.default_rng(seed)
    base = cv2.GaussianBlur(rng.uniform(40, 215, shape), (0, 0), 3.0)
    return np.clip(np.round(base + rng.normal(0, 3.0, shape)), 0, 255).astype(np.uint8)


@pytest.mark.parametrize("quality", [15, 25, 50, 70, 85])
def test_the_steps_of_a_compressed_frame_are_its_tables(quality):
    got = quantisation_steps(jpeg(textured(), quality))
    assert got is not None
    # The probed low frequencies pin the quality's scale; the higher steps follow it to within
    # a few per cent.
    want = ijg_table(quality)
    assert np.all(np.abs(got - want) <= np.maximum(1, 0.05 * want))


def test_a_frame_never_compressed_shows_no_steps():
    assert quantisation_steps(textured()) is None
    assert quantisation_steps(render_tag(173, 64, margin=32)) is None
    # Its blocks shifted off the frame's origin, a JPEG shows none either (no guard: no guess).
    assert quantisation_steps(jpeg(textured(), 25)[3:, 5:]) is None


def test_the_share_of_a_pattern_the_steps_keep():
    steps = ijg_table(25)
    y, x = np.mgrid[0:16, 0:16]
    wave = np.cos(np.pi * (2 * (x % 8) + 1) / 16)   # one block coefficient (0, 1) in every block
    step = steps[0, 1]
    # Orthonormal DCT: amplitude a of this cosine is a coefficient of a * 8 / sqrt(2).
    strong, weak = (k * step / 2 / (8 / np.sqrt(2)) for k in (1.5, 0.5))
    assert surviving_share(strong * wave, 0, 0, steps, noise=0.0) == pytest.approx(1.0)
    assert surviving_share(weak * wave, 0, 0, steps, noise=0.0) == pytest.approx(0.0, abs=1e-12)
    # Noise of half a step or more dithers the quantiser: the weak coefficient survives on average.
    assert surviving_share(weak * wave, 0, 0, steps, noise=step / 2) == pytest.approx(1.0)
    assert surviving_share(np.zeros((8, 8)), 0, 0, steps, noise=0.0) == 1.0
    with pytest.raises(ValueError, match="whole 8x8 blocks from a multiple of 8"):
        surviving_share(np.zeros((8, 8)), 4, 0, steps, noise=0.0)


def test_a_bit_coarse_jpeg_can_have_erased_is_not_vouched():
    # 56 px cards on a textured card-holder photo, JPEG quality 15: the quantisation deletes
    # the weak last harmonics (read as wrong values before the guard).
    det = TagDetector()
    read = 0
    for value in range(1, 256, 24):
        frame = textured(value)
        tag = render_tag(value, 56, margin=28)
        frame[60:60 + tag.shape[0], 80:80 + tag.shape[1]] = tag
        for d in det.detect(jpeg(frame, 15)):
            if abs(d.center[0] - (80 + 56)) < 8 and abs(d.center[1] - (60 + 56)) < 8:
                assert format(value, "08b").startswith(d.bits), (value, d.bits)
                read += len(d.bits)
    assert read >= 3 * 11   # the strong bits still read
