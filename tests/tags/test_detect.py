"""TagDetector on rendered tags: round trip, graceful degradation, several tags, tilt, bad input."""
import math

import cv2
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from hri_sim.tags import DEFAULT_FAMILY, TagDetector, render_tag

F = DEFAULT_FAMILY
DET = TagDetector()


def _card(value, size):
    return render_tag(value, size, margin=int(math.ceil(F.surround * size / 2)) + 2)


def _paste(canvas, img, x, y):
    canvas[y:y + img.shape[0], x:x + img.shape[1]] = img
    return (x + img.shape[1] / 2, y + img.shape[0] / 2)


def _truth(v):
    return format(v, f"0{F.payload_bits}b")


def test_round_trip_every_value_at_a_comfortable_size():
    tile = _card(0, 56).shape[0]
    wrong = []
    for v in range(F.max_value):
        canvas = np.full((tile + 8, tile + 8), 128, np.uint8)
        _paste(canvas, _card(v, 56), 4, 4)
        found = DET.detect(canvas)
        if len(found) != 1 or found[0].value != v:
            wrong.append((v, [(d.bits, d.value) for d in found]))
    assert not wrong, f"values not read back: {wrong[:10]}"


def test_detection_record():
    canvas = np.full((120, 160), 128, np.uint8)
    c = _paste(canvas, _card(210, 64), 30, 10)
    (d,) = DET.detect(canvas)
    assert d.bits == "11010010" and d.value == 210
    assert abs(d.center[0] - c[0]) < 0.3 and abs(d.center[1] - c[1]) < 0.3
    assert abs(d.radius - 32) < 0.5
    assert len(d.confidence) == 8 and all(0 < p <= 1 for p in d.confidence)
    assert d.to_json()["bits"] == "11010010"


def _degrade(img, rng, sigma=0.8, noise=3.0):
    out = cv2.GaussianBlur(img.astype(np.float32), (0, 0), sigma) + rng.normal(0, noise, img.shape)
    return np.clip(out, 0, 255).astype(np.uint8)


def test_graceful_order_prefix_shrinks_and_stays_correct():
    """As the footprint shrinks, the vouched prefix shrinks MSB-first and never lies."""
    rng = np.random.default_rng(0)
    for v in (210, 37, 255, 128):
        counts = []
        for size in (64, 48, 32, 24, 16, 12):
            big = _card(v, size * 4)
            small = cv2.resize(big, (big.shape[1] // 4, big.shape[0] // 4), interpolation=cv2.INTER_AREA)
            canvas = np.full((small.shape[0] + 20, small.shape[1] + 20), 128, np.uint8)
            _paste(canvas, small, 10, 10)
            found = DET.detect(_degrade(canvas, rng))
            bits = found[0].bits if found else ""
            assert _truth(v).startswith(bits), f"value {v} at {size} px: vouched {bits!r}, truth {_truth(v)}"
            counts.append(len(bits))
        assert counts[0] == F.payload_bits, f"value {v}: {counts}"
        assert counts[-1] < F.payload_bits
        # non-increasing up to one bit of noise between neighbouring sizes
        assert all(b <= a + 1 for a, b in zip(counts, counts[1:])), counts


def test_stricter_vouching_reads_a_prefix_of_the_default_reading():
    """Raising either vouching threshold can only shorten the reading, never change a bit."""
    rng = np.random.default_rng(5)
    strict_llr, strict_z = TagDetector(llr_vouch=60.0), TagDetector(z_vouch=4.5)
    shorter = 0
    for v in (210, 37, 99):
        for size in (32, 24, 16):
            big = _card(v, size * 4)
            small = cv2.resize(big, (big.shape[1] // 4, big.shape[0] // 4), interpolation=cv2.INTER_AREA)
            canvas = np.full((small.shape[0] + 20, small.shape[1] + 20), 128, np.uint8)
            _paste(canvas, small, 10, 10)
            img = _degrade(canvas, rng)
            base = DET.detect(img)
            base_bits = base[0].bits if base else ""
            assert _truth(v).startswith(base_bits)
            for det in (strict_llr, strict_z):
                found = det.detect(img)
                bits = found[0].bits if found else ""
                assert base_bits.startswith(bits), (v, size, bits, base_bits)
                shorter += len(bits) < len(base_bits)
    assert shorter > 0  # the thresholds bind on some of these discs


def test_several_tags_in_one_cluttered_frame():
    rng = np.random.default_rng(1)
    canvas = rng.integers(40, 220, (480, 640)).astype(np.uint8)
    canvas = cv2.GaussianBlur(canvas, (0, 0), 3)
    truth = {}
    for v, size, (x, y) in [(210, 64, (40, 40)), (77, 48, (300, 60)), (150, 96, (420, 260)), (5, 40, (80, 330))]:
        truth[v] = _paste(canvas, _card(v, size), x, y)
    found = DET.detect(canvas)
    values = sorted(d.value for d in found if d.value is not None)
    assert values == sorted(truth)
    for d in found:
        if d.value is not None:
            cx, cy = truth[d.value]
            assert math.hypot(d.center[0] - cx, d.center[1] - cy) < 1.0


@pytest.mark.parametrize("tilt_deg", [0, 30, 45, 60])
def test_tilted_tag_is_read(tilt_deg):
    v = 173
    card = _card(v, 240)
    n = card.shape[0]
    src = np.float32([[0, 0], [n, 0], [n, n], [0, n]])
    # a plane turned about the vertical axis, seen by a pinhole camera (f = 600 px) from 1.5 m
    f, z0, half = 600.0, 1.5, 0.15
    t = math.radians(tilt_deg)
    dst = []
    for sx, sy in src:
        X, Y = (sx / n - 0.5) * 2 * half, (sy / n - 0.5) * 2 * half
        Xc, Zc = X * math.cos(t), z0 + X * math.sin(t)
        dst.append([320 + f * Xc / Zc, 240 + f * Y / Zc])
    H = cv2.getPerspectiveTransform(src, np.float32(dst))
    frame = cv2.warpPerspective(card, H, (640, 480), flags=cv2.INTER_AREA, borderValue=90)
    found = DET.detect(frame)
    assert found, f"no detection at {tilt_deg} deg"
    d = found[0]
    assert _truth(v).startswith(d.bits)
    # The decoder models the plane's perspective, so a close, steep view still reads in full.
    want = 8 if tilt_deg <= 45 else 6
    assert len(d.bits) >= want, f"{tilt_deg} deg: only {d.bits!r}"
    if tilt_deg >= 30:
        assert d.axes[1] < d.axes[0] * math.cos(t) * 1.15


def test_partial_occlusion_keeps_the_prefix_honest():
    canvas = np.full((180, 180), 128, np.uint8)
    _paste(canvas, _card(201, 96), 16, 16)
    canvas[16:80, 120:180] = 60  # a diver's finger over part of the rim and code
    for d in DET.detect(canvas):
        assert _truth(201).startswith(d.bits)


def test_grey_and_colour_uint8_and_float_agree():
    canvas = np.full((120, 120), 128, np.uint8)
    _paste(canvas, _card(99, 64), 10, 10)
    rgb = np.repeat(canvas[:, :, None], 3, axis=2)
    for img in (canvas, rgb, canvas.astype(np.float32) / 255.0, rgb.astype(np.float64) / 255.0):
        (d,) = DET.detect(img)
        assert d.value == 99


@pytest.mark.parametrize("image, match", [
    (np.zeros((4, 4, 4, 4), np.uint8), "must be \\(H, W\\) or \\(H, W, 3\\)"),
    (np.zeros((5,), np.uint8), "must be \\(H, W\\)"),
    (np.zeros((0, 10), np.uint8), "must not be empty"),
    (np.zeros((10, 10), np.int32), "dtype"),
    (np.full((10, 10), np.nan, np.float32), "NaN or inf"),
    (np.full((10, 10), 2.0, np.float32), "\\[0, 1\\]"),
    ([[0, 1], [1, 0]], "numpy array"),
])
def test_bad_images_raise_value_error_naming_the_parameter(image, match):
    with pytest.raises(ValueError, match=match) as exc:
        DET.detect(image)
    assert '"image"' in str(exc.value)


def test_bad_options_are_named():
    with pytest.raises(ValueError, match="z_vouch"):
        TagDetector(z_vouch=-1)
    with pytest.raises(ValueError, match="llr_vouch"):
        TagDetector(llr_vouch=float("nan"))
    with pytest.raises(TypeError, match="valid"):
        TagDetector(zvouch=3)
    with pytest.raises(ValueError, match="quick_retry_radii"):
        TagDetector(quick_retry_radii=[0.9])
    with pytest.raises(ValueError, match="quick_retry_radii"):
        TagDetector(quick_retry_radii=(0.2,))
    with pytest.raises(ValueError, match="max_excursion_z"):
        TagDetector(max_excursion_z=-1.0)


def test_a_contour_too_large_is_screened_again_at_smaller_radii():
    """Where a disc's outline took in dark pixels beside the rim, the quick fit at the contour's
    radius fails; retried at smaller radii it passes, and the full fit reads correct bits. On the
    bench's seed-1 discs of 12 and 20 px the retry finds several discs more, none with a wrong
    bit."""
    from hri_sim.bench.tags import iter_bench_frames, score_fourier

    no_retry = TagDetector(quick_retry_radii=())
    gained = extra_bits = 0
    for fr in iter_bench_frames("fourier", footprints=(12, 20), trials=40, seed=1):
        with_retry, without = score_fourier(DET.detect(fr.image), fr), score_fourier(no_retry.detect(fr.image), fr)
        assert with_retry.wrong_bits == 0 and without.wrong_bits == 0
        gained += with_retry.found and not without.found
        extra_bits += with_retry.bits - without.bits
    assert gained >= 4
    assert extra_bits >= 8


def test_no_detection_in_a_uniform_or_noise_frame():
    rng = np.random.default_rng(3)
    assert DET.detect(np.full((240, 320), 128, np.uint8)) == []
    noise = rng.integers(0, 256, (240, 320)).astype(np.uint8)
    assert all(d.value is None for d in DET.detect(noise))


@settings(max_examples=40, deadline=None, derandomize=True)
@given(hnp.arrays(np.uint8, st.tuples(st.integers(1, 90), st.integers(1, 90)),
                  elements=st.integers(0, 255)))
def test_detect_never_raises_on_valid_images(img):
    for d in DET.detect(img):
        assert len(d.confidence) == len(d.bits)
