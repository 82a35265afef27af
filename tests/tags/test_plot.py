"""Detection overlay and decode figure: drawn where the detection says, profile measured right."""
from __future__ import annotations

import math

import cv2
import imageio.v3 as iio
import numpy as np
import pytest

from hri_sim.bench.photos import Scene, render_scene
from hri_sim.bench.tags import planar_marker
from hri_sim.tags import DEFAULT_FAMILY, TagDetection, render_tag
from hri_sim.tags.plot import COLOURS, draw_detections, plot_reading, put_outlined_text, radial_profile


def _det(center, radius, bits="", value=None, axes=None, angle=0.0, spectrum=(), spectrum_std=()):
    return TagDetection(center=center, radius=radius, bits=bits, confidence=tuple(0.99 for _ in bits),
                        value=value, axes=axes or (radius, radius), angle=angle, score=0.9,
                        spectrum=spectrum, spectrum_std=spectrum_std)


def test_draw_detections_returns_a_new_coloured_frame():
    grey = np.full((120, 160), 100, np.uint8)
    before = grey.copy()
    d = _det((80.5, 60.5), 30.0, bits="11010010", value=210)
    out = draw_detections(grey, [d])
    assert out.shape == (120, 160, 3) and out.dtype == np.uint8
    np.testing.assert_array_equal(grey, before)
    green = np.array(COLOURS["value"])
    # The ellipse passes through (cx + a, cy) and the cross through the centre (pixel 80, 60).
    assert np.abs(out[60, 110].astype(int) - green).max() < 60
    assert np.abs(out[60, 80].astype(int) - green).max() < 60
    # Far from the detection nothing changes.
    np.testing.assert_array_equal(out[5:15, 150:158], 100)


def test_draw_detections_colours_by_reading_and_keeps_rgb_input():
    rgb = np.zeros((80, 240, 3), np.uint8)
    dets = [_det((40.5, 40.5), 20.0, bits="110"), _det((120.5, 40.5), 20.0), _det((200.5, 40.5), 20.0, "1" * 8, 255)]
    out = draw_detections(rgb, dets)
    for cx, status in zip([40, 120, 200], ["partial", "none", "value"]):
        # The most strongly drawn pixel where the ellipse crosses y = 40 has the status colour.
        win = out[37:44, cx + 17:cx + 24].reshape(-1, 3).astype(float)
        px = win[win.sum(1).argmax()]
        want = np.array(COLOURS[status], float)
        np.testing.assert_allclose(px / px.max(), want / want.max(), atol=0.08)
    assert not rgb.any()
    out_f = draw_detections(rgb.astype(float), dets)  # floats in [0, 1] are accepted
    np.testing.assert_array_equal(out_f, out)


@pytest.mark.parametrize("image, match", [
    (np.zeros((4, 4, 2), np.uint8), "shape"),
    (np.zeros(5, np.uint8), "shape"),
    (np.full((4, 4), 2.0), r"in \[0, 1\]"),
    (np.zeros((4, 4), np.int32), "dtype"),
])
def test_draw_detections_rejects_bad_images(image, match):
    with pytest.raises(ValueError, match=match):
        draw_detections(image, [])


def test_a_float_frame_out_of_range_shows_the_offending_extremes():
    g = np.full((4, 4), 0.5)
    g[0, 0] = 1 + 1e-9
    with pytest.raises(ValueError, match=r"got range \[0\.5, 1\.000000001\] \(1 of 16 values outside it or not finite\)"):
        draw_detections(g, [])


def test_draw_detections_rejects_non_detections():
    with pytest.raises(ValueError, match=r"detections\[0\]"):
        draw_detections(np.zeros((4, 4), np.uint8), [(1, 2)])


def test_radial_profile_of_a_render_is_the_family_profile():
    img = render_tag(210, 96, margin=16, samples=8).astype(float) / 255
    rho, mean, std, cnt = radial_profile(img, _det((64.0, 64.0), 48.0))
    ideal = DEFAULT_FAMILY.profile(210, rho)
    # Away from the rim's edges (where a bin straddles a jump) pixels match the profile.
    smooth = (np.abs(rho - DEFAULT_FAMILY.rim_inner) > 0.03) & (np.abs(rho - 1.0) > 0.03) & (rho > 0.05)
    assert np.abs(mean[smooth] - ideal[smooth]).max() < 0.03
    assert (cnt > 0).all() and rho.max() < 1.5


def _ellipse_of_disc(h: np.ndarray, radius: float):
    """Image ellipse (centre, semi-axes, angle) of the plane circle |X| = radius under homography h."""
    hi = np.linalg.inv(h)
    c = hi.T @ np.diag([1.0, 1.0, -radius ** 2]) @ hi
    a2 = c[:2, :2]
    centre = -np.linalg.solve(a2, c[:2, 2])
    k = centre @ a2 @ centre - c[2, 2]
    evals, evecs = np.linalg.eigh(a2 / k)
    axes = 1.0 / np.sqrt(evals)  # ascending eigenvalues: major axis first
    angle = math.atan2(evecs[1, 0], evecs[0, 0])
    return (float(centre[0]), float(centre[1])), (float(axes[0]), float(axes[1])), angle


def test_radial_profile_rectifies_a_tilted_disc():
    marker = planar_marker("fourier", 210)
    scene = Scene(photo="camera", zoom=1.0, shift=(0.5, 0.5), flip=False, footprint=120.0, center=(320.0, 240.0),
                  tilt=math.radians(35), tilt_axis=0.6, roll=0.3, gain=1.0, offset=0.0, noise_seed=0,
                  focal_px=1e5)  # nearly affine: concentric circles stay concentric ellipses
    frame = render_scene(scene, marker.intensity, marker.half_extent) / 255
    centre, axes, angle = _ellipse_of_disc(scene.homography, 0.5)
    assert axes[1] / axes[0] == pytest.approx(math.cos(math.radians(35)), abs=0.02)
    rho, mean, _, _ = radial_profile(frame, _det(centre, axes[0], axes=axes, angle=angle))
    ideal = DEFAULT_FAMILY.profile(210, rho)
    smooth = (np.abs(rho - DEFAULT_FAMILY.rim_inner) > 0.04) & (np.abs(rho - 1.0) > 0.04) & (rho > 0.05) & (rho < 1.3)
    assert np.abs(mean[smooth] - ideal[smooth]).max() < 0.04
    # With the wrong angle the rectification fails and the profile no longer matches.
    rho2, mean2, _, _ = radial_profile(frame, _det(centre, axes[0], axes=axes, angle=angle + math.pi / 2))
    smooth2 = (rho2 > 0.05) & (rho2 < 0.75)
    assert np.abs(mean2[smooth2] - DEFAULT_FAMILY.profile(210, rho2[smooth2])).max() > 0.1


def test_plot_reading_writes_a_png_with_a_hand_made_detection(tmp_path):
    img = render_tag(210, 96, margin=16)
    spec = tuple(float(b) for b in DEFAULT_FAMILY.bits_of(210))[:5] + (math.nan,) * 3
    d = _det((64.0, 64.0), 48.0, bits="11010", spectrum=spec, spectrum_std=(0.05,) * 5 + (math.nan,) * 3)
    out = tmp_path / "reading.png"
    plot_reading(img, [d], out, title="hand-made")
    png = iio.imread(out)
    assert png.shape[0] == 850 and png.shape[1] == 1200
    assert png[..., :3].std() > 10  # not blank


def test_plot_reading_without_detections_still_writes(tmp_path):
    out = tmp_path / "none.png"
    plot_reading(np.zeros((48, 64), np.uint8), [], out)
    assert iio.imread(out).shape[:2] == (850, 1200)


def test_plot_reading_of_a_real_detection(tmp_path):
    from hri_sim.tags import TagDetector

    img = render_tag(210, 96, margin=16)
    dets = TagDetector().detect(img)
    assert dets, "the detector found no tag in a clean render"
    out = tmp_path / "real.png"
    plot_reading(img, dets, out)
    assert out.stat().st_size > 10_000


@pytest.mark.parametrize("kwargs, match", [
    (dict(path="x.jpg"), "suffix '.jpg' is not supported; use .png"),
    (dict(index=3), "index must be an int in"),
    (dict(profile=(np.zeros(3), np.zeros(4))), "profile must be"),
])
def test_plot_reading_bad_inputs(tmp_path, kwargs, match):
    path = tmp_path / kwargs.pop("path", "ok.png")
    with pytest.raises(ValueError, match=match):
        plot_reading(np.zeros((32, 32), np.uint8), [_det((16.0, 16.0), 8.0)], path, **kwargs)


def test_plot_reading_takes_a_numpy_index_and_refuses_a_bool(tmp_path):
    dets = [_det((10.0, 10.0), 6.0), _det((22.0, 22.0), 6.0)]
    plot_reading(np.zeros((32, 32), np.uint8), dets, tmp_path / "a.png", index=np.int64(1))
    assert (tmp_path / "a.png").stat().st_size > 0
    with pytest.raises(ValueError, match=r"^index must be an int in \[0, 2\) for 2 detections, got True$"):
        plot_reading(np.zeros((32, 32), np.uint8), dets, tmp_path / "b.png", index=True)  # taken as 1 before


def test_outlined_text_keeps_its_outline_on_its_own_strokes():
    """The dark outline follows the thin strokes to the last letter: no dark pixel lies more than
    a pixel from the text's own ink (a thicker copy of the text would run ahead of it)."""
    text = "last token: take_picture and turn_left"
    img = np.full((24, 260, 3), 128, np.uint8)
    put_outlined_text(img, text, (3, 16), 0.35)
    ink = np.zeros(img.shape[:2], np.uint8)
    cv2.putText(ink, text, (3, 16), cv2.FONT_HERSHEY_SIMPLEX, 0.35, 255, 1, cv2.LINE_AA)
    near = cv2.dilate((ink > 0).astype(np.uint8), np.ones((3, 3), np.uint8)) > 0
    changed = (img != 128).any(axis=2)
    assert changed.any() and not (changed & ~near).any()
    top = int(ink.max())   # thin anti-aliased strokes: their fullest pixels are white, the halo black
    assert top > 200 and img[ink == top].min() >= top - 1 and img[changed & (ink == 0)].min() <= 2


def test_outlined_text_clips_at_the_border_and_refuses_a_grey_image():
    img = np.zeros((10, 10, 3), np.uint8)
    put_outlined_text(img, "clipped text", (-20, 30), 0.4)      # nothing in view: nothing drawn
    assert img.max() == 0
    put_outlined_text(img, "clipped text", (2, 8), 0.4)         # partly in view
    assert img.max() > 200
    with pytest.raises(ValueError, match=r"image must be an \(H, W, 3\) uint8 array, got \(10, 10\) uint8"):
        put_outlined_text(np.zeros((10, 10), np.uint8), "x", (1, 8), 0.4)
