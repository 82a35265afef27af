"""Range, bearing and elevation against an explicit pinhole projection of a 3-D disc."""
import math

import cv2
import numpy as np
import pytest

from hri_sim.perception import intrinsics_from_fovy, range_bearing

K = (500.0, 500.0, 320.0, 240.0)
RADIUS_M = 0.10  # card_diameter 0.20


def direction(bearing, elevation):
    """Unit line of sight in the camera frame (x right, y down, z forward)."""
    return np.array([math.sin(bearing) * math.cos(elevation), -math.sin(elevation),
                     math.cos(bearing) * math.cos(elevation)])


def project(points, k=K):
    fx, fy, cx, cy = k
    return np.stack([fx * points[:, 0] / points[:, 2] + cx, fy * points[:, 1] / points[:, 2] + cy], axis=1)


def imaged_disc(centre, normal, k=K, n=720):
    """Project the rim of a disc and fit its ellipse: centre, (semi-major, semi-minor), major-axis angle."""
    normal = normal / np.linalg.norm(normal)
    helper = np.array([1.0, 0.0, 0.0]) if abs(normal[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    e1 = np.cross(normal, helper)
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(normal, e1)
    phi = np.linspace(0, 2 * np.pi, n, endpoint=False)
    rim = centre + RADIUS_M * (np.cos(phi)[:, None] * e1 + np.sin(phi)[:, None] * e2)
    px = project(rim, k)
    (xc, yc), (w, h), _ = cv2.fitEllipse(px.astype(np.float32))
    far = px[np.argmax(np.hypot(px[:, 0] - xc, px[:, 1] - yc))]
    angle = math.atan2(far[1] - yc, far[0] - xc)
    return (xc, yc), (max(w, h) / 2, min(w, h) / 2), angle


def tilt(normal, angle, axis):
    """Rotate ``normal`` by ``angle`` about ``axis`` (Rodrigues)."""
    axis = axis / np.linalg.norm(axis)
    return (normal * math.cos(angle) + np.cross(axis, normal) * math.sin(angle)
            + axis * axis.dot(normal) * (1 - math.cos(angle)))


def test_on_axis_is_the_plain_formula():
    rb = range_bearing((320.0, 240.0), 20.0, K, card_diameter=0.20)
    assert rb.range_m == pytest.approx(0.10 * 500 / 20.0, rel=1e-12)
    assert (rb.bearing, rb.elevation) == (0.0, 0.0)


@pytest.mark.parametrize("bearing, elevation, rng", [(0.0, 0.0, 3.0), (0.5, 0.0, 2.5), (-0.4, 0.3, 1.5),
                                                     (0.2, -0.35, 6.0)])
@pytest.mark.parametrize("tilt_deg", [0.0, 55.0])
def test_card_facing_the_camera_any_tilt(bearing, elevation, rng, tilt_deg):
    d = direction(bearing, elevation)
    centre = rng * d
    normal = tilt(-d, math.radians(tilt_deg), np.cross(d, [0.0, 1.0, 0.0]) + [0.0, 0.3, 0.0])
    c, axes, angle = imaged_disc(centre, normal)
    rb = range_bearing(c, axes[0], K, card_diameter=2 * RADIUS_M, axes=axes, angle=angle)
    assert rb.range_m == pytest.approx(rng, rel=0.01)
    assert rb.bearing == pytest.approx(bearing, abs=0.005)
    assert rb.elevation == pytest.approx(elevation, abs=0.005)


def test_bearing_and_elevation_of_a_projected_point_are_exact():
    for b, e in [(0.3, 0.2), (-0.6, -0.1), (0.05, 0.5)]:
        (x, y), = project((2.0 * direction(b, e))[None, :])
        rb = range_bearing((x, y), 10.0, K)
        assert rb.bearing == pytest.approx(b, abs=1e-12)
        assert rb.elevation == pytest.approx(e, abs=1e-12)


def test_sign_convention_right_and_up_are_positive():
    right = range_bearing((400.0, 240.0), 10.0, K)
    up = range_bearing((320.0, 100.0), 10.0, K)
    assert right.bearing > 0 and right.elevation == 0.0
    assert up.elevation > 0 and up.bearing == 0.0


def test_fronto_parallel_card_off_axis_from_a_circle():
    # A card parallel to the image plane images as an exact circle of radius f R / Z; the range
    # along the line of sight is Z / cos(off-axis angle), not Z.
    centre = np.array([1.2, -0.5, 2.0])
    c, axes, _ = imaged_disc(centre, np.array([0.0, 0.0, -1.0]))
    assert axes[1] / axes[0] == pytest.approx(1.0, abs=1e-3)
    rb = range_bearing(c, axes[0], K, card_diameter=0.20)
    assert rb.range_m == pytest.approx(np.linalg.norm(centre), rel=0.01)
    assert abs(rb.range_m - 2.0) > 0.1  # the plain formula would be wrong here


def test_non_square_pixels():
    k = (600.0, 450.0, 320.0, 240.0)
    c, axes, angle = imaged_disc(np.array([0.0, 0.0, 2.0]), np.array([0.0, 0.0, -1.0]), k=k)
    rb = range_bearing(c, axes[0], k, axes=axes, angle=angle)
    assert rb.range_m == pytest.approx(2.0, rel=0.005)


def test_intrinsics_from_fovy_top_edge_is_half_the_fov():
    fovy = math.radians(60)
    k = intrinsics_from_fovy(fovy, 640, 480)
    assert k[2:] == (320.0, 240.0)
    assert range_bearing((320.0, 0.0), 5.0, k).elevation == pytest.approx(fovy / 2, abs=1e-12)


@pytest.mark.parametrize("kwargs, match", [
    (dict(intrinsics=(0.0, 500.0, 320.0, 240.0)), r"fx and fy must be in \[1, 1e\+06\] pixels, got fx=0"),
    (dict(intrinsics=(1e200, 1e200, 320.0, 240.0)), r"fx and fy must be in \[1, 1e\+06\]"),   # was ZeroDivisionError
    (dict(intrinsics=(500.0, 500.0, 3e6, 240.0)), r"principal point cx and cy must be in \[-1e\+06, 1e\+06\]"),
    (dict(intrinsics=(True, 500.0, 320.0, 240.0)), "four numbers"),
    (dict(intrinsics=(500.0, 500.0, 320.0)), "four finite numbers"),
    (dict(intrinsics="camera"), "four"),
    (dict(radius=0.0), r"radius must be a number of pixels in \[0.001, 1e\+06\], got 0.0"),
    (dict(radius=float("nan")), "radius must be"),
    (dict(radius=True), "radius must be .* got True"),   # was taken as 1 px
    (dict(radius=1e-300), "radius must be"),             # was ZeroDivisionError
    (dict(card_diameter=-0.2), "card_diameter must be"),
    (dict(center=(1.0,)), "center must be"),
    (dict(center=(True, False)), r"center must be \(x, y\) in pixels, got \(True, False\)"),
    (dict(center=(1e9, 240.0)), "center must lie within 1e\\+06 pixels"),
    (dict(angle=float("nan")), "angle must be a finite number of radians, got nan"),  # was a NaN range
    (dict(angle="0.3"), "angle must be a finite number"),
    (dict(axes=(10.0, float("nan"))), r"axes must be \(semi_major, semi_minor\) in pixels, finite"),  # a NaN range
    (dict(axes=(10.0, -5.0)), "0 <= semi_minor <= semi_major"),
    (dict(axes=(5.0, 10.0)), "0 <= semi_minor <= semi_major"),
])
def test_bad_input_names_the_parameter(kwargs, match):
    args = dict(center=(320.0, 240.0), radius=10.0, intrinsics=K)
    args.update(kwargs)
    extra = {k: args.pop(k) for k in ("card_diameter", "angle", "axes") if k in args}
    with pytest.raises(ValueError, match=match):
        range_bearing(args["center"], args["radius"], args["intrinsics"], **extra)
    assert isinstance(range_bearing((320.0, 240.0), 10.0, K, card_diameter=np.int64(1)).range_m, float)


def test_intrinsics_from_fovy_rejects_degrees():
    with pytest.raises(ValueError, match="fovy must be .* radians"):
        intrinsics_from_fovy(60.0, 640, 480)


def test_intrinsics_beyond_a_floats_range_are_refused_by_name():
    from hri_sim.perception.geometry import check_intrinsics

    with pytest.raises(ValueError, match=r"^intrinsics must be four numbers \(fx, fy, cx, cy\) in pixels"):
        check_intrinsics((10 ** 400, 500, 1, 1))
