"""The bench's camera chain: photos load offline, markers land where the truth says, at the right size."""
from __future__ import annotations

import math

import numpy as np
import pytest

from hri_sim.bench.photos import (
    FRAME_HEIGHT, FRAME_WIDTH, PHOTO_NAMES, Scene, background, degrade, load_photo, random_scene, render_scene,
)
from hri_sim.bench.tags import (
    FREE_VARIANTS, make_bench_frames, make_free_frames, match_tolerance, planar_marker,
)
from hri_sim.tags import render_tag


def _scene(**kw) -> Scene:
    base = dict(photo="camera", zoom=1.0, shift=(0.5, 0.5), flip=False, footprint=32.0, center=(320.0, 240.0),
                tilt=0.0, tilt_axis=0.0, roll=0.0, gain=1.0, offset=0.0, noise_seed=0)
    base.update(kw)
    return Scene(**base)


def test_every_photo_loads_without_network():
    for name in PHOTO_NAMES:
        img = load_photo(name)
        assert img.ndim == 2 and img.dtype == np.uint8 and min(img.shape) >= 150, name
        assert img.std() > 10, name  # a photograph, not a blank
    with pytest.raises(ValueError, match="photo must be one of"):
        load_photo("lena")


def test_background_covers_the_frame_and_mirrors():
    a = background("coins", zoom=1.3, shift=(0.2, 0.7))
    b = background("coins", zoom=1.3, shift=(0.2, 0.7), flip=True)
    assert a.shape == (FRAME_HEIGHT, FRAME_WIDTH)
    np.testing.assert_array_equal(b, a[:, ::-1])
    with pytest.raises(ValueError, match="zoom"):
        background("coins", zoom=0.5)


def _disc_coverage(scene: Scene) -> np.ndarray:
    """Per-pixel coverage of the marker plane's disc |X| < 1/2, from two composites."""
    def disc(x, y):
        return (np.hypot(x, y) < 0.5).astype(float)

    lit = render_scene(scene, disc, 0.6)
    dark = render_scene(scene, lambda x, y: np.zeros_like(x), 0.6)
    return (lit - dark) / 255.0


@pytest.mark.parametrize("seed", range(6))
def test_warp_puts_the_disc_at_the_truth_with_the_footprint(seed):
    rng = np.random.default_rng(seed)
    footprint = float(rng.choice([12, 24, 48, 64]))
    scene = random_scene(rng, footprint)
    cov = _disc_coverage(scene)
    ys, xs = np.mgrid[0:FRAME_HEIGHT, 0:FRAME_WIDTH]
    xs, ys = xs + 0.5, ys + 0.5  # pixel centres
    m = cov.sum()
    cx, cy = (cov * xs).sum() / m, (cov * ys).sum() / m
    # Perspective moves the area centroid off the image of the centre by a fraction of a pixel.
    assert math.hypot(cx - scene.center[0], cy - scene.center[1]) < 0.02 * footprint + 0.05
    cxx = (cov * (xs - cx) ** 2).sum() / m
    cyy = (cov * (ys - cy) ** 2).sum() / m
    cxy = (cov * (xs - cx) * (ys - cy)).sum() / m
    lam = np.linalg.eigvalsh(np.array([[cxx, cxy], [cxy, cyy]]))
    major, minor = 4 * math.sqrt(lam[1]), 4 * math.sqrt(lam[0])  # full axes of a uniform ellipse
    # The local map at the centre: its singular values are the footprint and the foreshortened
    # axis, which the tilt (from the optical axis) and the line of sight's own obliqueness set.
    h = scene.homography
    jac = (h[:2, :2] - np.outer(h[:2, 2], h[2, :2])) / h[2, 2]
    sv = np.linalg.svd(jac, compute_uv=False)
    assert sv[0] == pytest.approx(footprint, rel=1e-9)
    off_axis = math.atan(math.hypot(scene.center[0] - 320, scene.center[1] - 240) / 600)
    assert math.cos(scene.tilt + off_axis) - 1e-9 <= sv[1] / sv[0] <= 1 + 1e-9
    # Pixel aperture adds 1/12 px^2 of variance along each axis; within 2 % otherwise.
    assert major == pytest.approx(footprint, rel=0.02, abs=0.3)
    assert minor == pytest.approx(sv[1], rel=0.02, abs=0.3)


def test_face_on_fourier_tag_is_the_rendered_tag():
    marker = planar_marker("fourier", 210)
    scene = _scene(footprint=32.0, center=(320.0, 240.0))
    frame = render_scene(scene, marker.intensity, marker.half_extent, ss=8)
    ref = render_tag(210, 32, margin=4, samples=8).astype(float)  # the card reaches 21.6 px
    patch = frame[240 - 20:240 + 20, 320 - 20:320 + 20]
    diff = np.abs(patch - ref)
    assert diff.mean() < 0.7 and diff.max() < 12  # sub-pixel sampling patterns differ slightly


def test_square_marker_modules_and_quiet_zone():
    m = planar_marker("apriltag", 3)
    assert m.half_extent == pytest.approx(0.5 + 1 / 8)
    # The black border, a white quiet zone just outside it.
    assert m.intensity(np.array([-0.49, 0.49, 0.0]), np.array([0.0, 0.0, -0.49])).max() == 0.0
    assert (m.intensity(np.array([0.55, -0.55]), np.array([0.0, 0.1])) == 1.0).all()
    with pytest.raises(ValueError, match="aruco id must be in"):
        planar_marker("aruco", 50)
    with pytest.raises(ValueError, match="marker must be one of"):
        planar_marker("qr", 1)


def test_degrade_adds_the_stated_noise_and_exposure():
    flat = np.full((FRAME_HEIGHT, FRAME_WIDTH), 128.0)
    out = degrade(flat, _scene(gain=0.8, offset=20.0, noise_seed=3))
    assert out.dtype == np.uint8
    assert out.mean() == pytest.approx(0.8 * 128 + 20, abs=0.5)
    # sigma 3 of white noise, then JPEG 85 smooths a little of it away.
    assert 1.8 < out.astype(float).std() < 3.3
    # Same scene, same noise.
    np.testing.assert_array_equal(out, degrade(flat, _scene(gain=0.8, offset=20.0, noise_seed=3)))


def test_same_seed_same_frames_and_paired_scenes():
    a = make_bench_frames("fourier", footprints=[12, 32], trials=2, seed=5)
    b = make_bench_frames("fourier", footprints=[12, 32], trials=2, seed=5)
    c = make_bench_frames("aruco", footprints=[12, 32], trials=2, seed=5)
    assert len(a) == 4 and [f.footprint for f in a] == [12, 12, 32, 32]
    for fa, fb, fc in zip(a, b, c):
        np.testing.assert_array_equal(fa.image, fb.image)
        assert fa.value == fb.value and fa.scene == fc.scene and fa.center == fc.center
        # Far from the card the two markers' frames are the same photo with the same noise.
        ys, xs = np.mgrid[0:FRAME_HEIGHT, 0:FRAME_WIDTH]
        far = np.hypot(xs - fa.center[0], ys - fa.center[1]) > fa.footprint + 24
        np.testing.assert_array_equal(fa.image[far], fc.image[far])
    d = make_bench_frames("fourier", footprints=[12, 32], trials=2, seed=6)
    assert any(x.scene != y.scene for x, y in zip(a, d))


def test_square_markers_decode_at_the_truth_through_the_chain():
    pytest.importorskip("pupil_apriltags")
    import cv2

    from hri_sim.bench.apriltag import apriltag_detector

    april = apriltag_detector(families="tag36h11", nthreads=1, quad_decimate=1.0)
    aruco = cv2.aruco.ArucoDetector(cv2.aruco.getPredefinedDictionary(cv2.aruco.DICT_4X4_50),
                                    cv2.aruco.DetectorParameters())
    for fr in make_bench_frames("apriltag", footprints=[48], trials=4, seed=2):
        hits = [d for d in april.detect(fr.image) if d.tag_id == fr.value]
        assert hits and math.dist(hits[0].center, fr.center) < match_tolerance(fr.footprint)
    for fr in make_bench_frames("aruco", footprints=[48], trials=4, seed=2):
        corners, ids, _ = aruco.detectMarkers(fr.image)
        assert ids is not None and fr.value in ids.ravel()
        c = corners[list(ids.ravel()).index(fr.value)].reshape(-1, 2).mean(0) + 0.5
        assert math.dist(c, fr.center) < match_tolerance(fr.footprint)


def test_tag_free_frames():
    free = make_free_frames(seed=0, photos=PHOTO_NAMES[:3])
    assert len(free) == 3 * FREE_VARIANTS
    assert all(f.marker == "none" and f.value is None and f.image.shape == (FRAME_HEIGHT, FRAME_WIDTH) for f in free)
    assert not np.array_equal(free[0].image, free[1].image)  # as is vs mirrored


@pytest.mark.parametrize("kwargs, match", [
    (dict(marker="qr"), "marker must be one of"),
    (dict(footprints=[]), "footprints must list"),
    (dict(footprints=[2]), "footprints must be numbers"),
    (dict(trials=0), "trials must be an int"),
    (dict(max_tilt=2.0), "max_tilt"),
])
def test_bad_frame_requests(kwargs, match):
    args = dict(marker="fourier", footprints=[16], trials=1)
    args.update(kwargs)
    with pytest.raises(ValueError, match=match):
        make_bench_frames(args.pop("marker"), **args)
