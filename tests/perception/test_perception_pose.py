"""A tag's 3-D pose from its imaged disc: exact cones, the detector's fits of tilted tags in the
benchmark's camera chain, and markers rendered by MuJoCo, each against the true pose."""
import dataclasses
import math

import cv2
import numpy as np
import pytest

from hri_sim.bench.photos import FRAME_HEIGHT, FRAME_WIDTH, Scene, degrade, render_scene
from hri_sim.bench.tags import PlanarMarker
from hri_sim.bench.tilt import _angle_deg as angle_between
from hri_sim.bench.tilt import _true_pose
from hri_sim.perception import PoseEstimate, TagPose, estimate_pose
from hri_sim.perception.pose import PERSPECTIVE_MIN_RADIUS_PX, _circle_poses, outline_conic
from hri_sim.tags import TagDetection, TagDetector, render_tag

K = (500.0, 500.0, 320.0, 240.0)
K_MAT = np.array([[500.0, 0.0, 320.0], [0.0, 500.0, 240.0], [0.0, 0.0, 1.0]])


def test_the_two_circular_sections_of_an_exact_cone_include_the_true_pose():
    rng = np.random.default_rng(3)
    for _ in range(200):
        rot, _ = cv2.Rodrigues(rng.normal(size=3) * 0.6)
        t = np.array([rng.uniform(-0.5, 0.5), rng.uniform(-0.4, 0.4), rng.uniform(1.0, 5.0)])
        n = rot[:, 2] * -np.sign(rot[:, 2] @ t)
        if abs(n @ t) / np.linalg.norm(t) < 0.3:
            continue  # seen nearly edge-on
        h = K_MAT @ np.column_stack([rot[:, 0] * 0.1, rot[:, 1] * 0.1, t])
        h_inv = np.linalg.inv(h)
        cone = K_MAT.T @ (h_inv.T @ np.diag([1.0, 1.0, -1.0]) @ h_inv) @ K_MAT
        poses = _circle_poses(cone / np.abs(cone).max(), 0.1)
        assert min(np.linalg.norm(c - t) + np.linalg.norm(m - n) for c, m in poses) < 1e-9
        for c, m in poses:  # both are circles in front of the camera, facing it
            assert c[2] > 0 and m @ c < 0 and abs(np.linalg.norm(m) - 1) < 1e-12


def test_the_outline_conic_passes_through_the_models_rim():
    rng = np.random.default_rng(4)
    for _ in range(50):
        cx, cy, a, angle = rng.uniform(100, 500), rng.uniform(100, 400), rng.uniform(5, 80), rng.uniform(-3, 3)
        b = a * rng.uniform(0.4, 1.0)
        k1, k2 = rng.uniform(-0.2, 0.2, size=2)
        conic = outline_conic((cx, cy), (a, b), angle, (k1, k2))
        q = np.stack([np.cos(np.linspace(0, 2 * np.pi, 40)), np.sin(np.linspace(0, 2 * np.pi, 40))], 1)
        u0 = q / (1.0 - q @ np.array([k1, k2]))[:, None]           # the inverse of q = u0 / (1 + k.u0)
        c, s = math.cos(angle), math.sin(angle)
        p = np.array([cx, cy]) + (u0 * [a, b]) @ np.array([[c, s], [-s, c]])
        ph = np.column_stack([p, np.ones(len(p))])
        assert np.abs(np.einsum("ij,jk,ik->i", ph, conic, ph)).max() < 1e-9
        centre = np.array([cx, cy, 1.0])
        assert centre @ conic @ centre < 0   # the image of the disc's centre lies inside its rim


def test_a_disc_face_on_has_one_pose_at_the_pinhole_range():
    d = TagDetection((420.0, 240.0), 25.0, "", (), None, axes=(25.0, 25.0))
    est = estimate_pose(d, K, card_diameter=0.3)
    assert isinstance(est, PoseEstimate) and not est.ambiguous
    p0, p1 = est.poses
    # Off the optical axis a circular image is that of a disc parallel to the image plane (normal
    # -z) on the ray through (420, 240); the mirror pose faces along that ray instead, and images
    # the disc's centre 0.48 px away from where the detector found it.
    assert np.allclose(p0.normal, (0.0, 0.0, -1.0), atol=1e-9) and p0.centre_error_px < 1e-9
    assert p1.centre_error_px > 0.25
    x, _, z = p0.position
    assert abs(z - 500.0 * 0.15 / 25.0) < 1e-9 and abs(x / z - 100.0 / 500.0) < 1e-9
    assert abs(p0.tilt - math.atan(0.2)) < 1e-9


def tilted_frame(value: int, footprint: float, tilt_deg: float, tilt_axis: float, *, degraded: bool, seed: int = 0):
    scene = Scene(photo="brick", zoom=1.0, shift=(0.5, 0.5), flip=False, footprint=footprint,
                  center=(300.0, 260.0), tilt=math.radians(tilt_deg), tilt_axis=tilt_axis, roll=0.3,
                  gain=1.0, offset=0.0, noise_seed=seed)
    marker = PlanarMarker("fourier", value)
    frame = render_scene(scene, marker.intensity, marker.half_extent)
    image = degrade(frame, scene) if degraded else np.clip(np.round(frame), 0, 255).astype(np.uint8)
    k = np.array([[scene.focal_px, 0.0, FRAME_WIDTH / 2], [0.0, scene.focal_px, FRAME_HEIGHT / 2], [0.0, 0.0, 1.0]])
    return image, scene, k


@pytest.mark.parametrize(("footprint", "tilt_deg", "tilt_axis"), [(64, 45.0, 0.4), (48, 30.0, 2.0), (96, 55.0, -1.0)])
def test_a_large_tilted_tag_gets_its_pose_and_which_way_it_faces(footprint, tilt_deg, tilt_axis):
    image, scene, k = tilted_frame(141, footprint, tilt_deg, tilt_axis, degraded=True)
    (d,) = TagDetector().detect(image)
    assert d.perspective != (0.0, 0.0)
    est = estimate_pose(d, (k[0, 0], k[1, 1], k[0, 2], k[1, 2]), card_diameter=1.0)  # marker sizes
    _, t, n = _true_pose(scene)
    assert not est.ambiguous
    assert np.linalg.norm(np.array(est.best.position) - t) < 0.01 * np.linalg.norm(t)
    assert angle_between(est.best.normal, n) < 1.5
    assert angle_between(est.poses[1].normal, n) > 10.0   # the other pose is the mirror image
    assert abs(math.degrees(est.best.tilt) - tilt_deg) < 3.0  # near the image centre the tilts agree


def test_a_small_tilted_tag_has_its_position_but_an_ambiguous_facing():
    image, scene, k = tilted_frame(141, 18, 35.0, 0.4, degraded=False)
    (d,) = TagDetector().detect(image)
    assert d.perspective == (0.0, 0.0)   # under 12 px radius the detector fits an affine image
    est = estimate_pose(d, (k[0, 0], k[1, 1], k[0, 2], k[1, 2]), card_diameter=1.0)
    _, t, n = _true_pose(scene)
    assert est.ambiguous
    assert min(angle_between(p.normal, n) for p in est.poses) < 3.0
    assert max(angle_between(p.normal, n) for p in est.poses) > 20.0
    for p in est.poses:
        assert abs(p.range_m - np.linalg.norm(t)) < 0.02 * np.linalg.norm(t)


def test_the_rotation_is_right_handed_with_z_out_of_the_face():
    image, _, k = tilted_frame(9, 64, 40.0, 1.0, degraded=False)
    (d,) = TagDetector().detect(image)
    for p in estimate_pose(d, (k[0, 0], k[1, 1], k[0, 2], k[1, 2]), card_diameter=1.0).poses:
        r = p.rotation()
        assert np.allclose(r.T @ r, np.eye(3), atol=1e-12) and abs(np.linalg.det(r) - 1.0) < 1e-12
        assert np.allclose(r[:, 2], p.normal)
        # x is the camera's x axis projected onto the face: in the plane of that axis and the normal.
        assert float(r[:, 0] @ np.cross([1.0, 0.0, 0.0], p.normal)) == pytest.approx(0.0, abs=1e-12)
        assert r[0, 0] > 0


def test_markers_rendered_by_mujoco_get_their_poses():
    from hri_sim.world import TagMarker, UnderwaterWorld, WorldConfig

    markers = (TagMarker(value=77, pos=(1.3, 0.35, -3.0), yaw_deg=215.0, diameter=0.2),
               TagMarker(value=150, pos=(1.5, -0.45, -3.1), yaw_deg=150.0, tilt_deg=25.0, diameter=0.2),
               TagMarker(value=33, pos=(1.2, -0.05, -2.75), yaw_deg=180.0, tilt_deg=-40.0, diameter=0.15))
    world = UnderwaterWorld(WorldConfig(water="1C", markers=markers, diver_pose=(4.0, 0.0, -3.0, 180.0),
                                        diver_kick_hz=0.0, cards=()), seed=5)
    try:
        detections = TagDetector().detect(world.render("robot"))
        cam_pos, cam_rot = world.camera_pose()
        to_cv = np.diag([1.0, -1.0, -1.0]) @ cam_rot.T   # MuJoCo's camera (y up, -z ahead) to OpenCV's
        for i, marker in enumerate(markers):
            pos, rot = world.marker_pose(i)
            t, n = to_cv @ (pos - cam_pos), to_cv @ rot[:, 2]
            d = next(d for d in detections if d.value == marker.value)
            est = estimate_pose(d, world.camera_intrinsics(), card_diameter=marker.diameter)
            assert not est.ambiguous, marker
            # Within 1 mm at about 1 m (0.1-0.4 mm over seeds 0-2 and 5): the truth is the face the
            # camera sees (before, the face lay 2 mm in front of the marker's pos, and the poses
            # 1.7-2.4 mm off it).
            assert np.linalg.norm(np.array(est.best.position) - t) < 0.001, marker
            assert angle_between(est.best.normal, n) < 1.0, marker
    finally:
        world.close()


def test_bad_input_names_the_parameter():
    d = TagDetection((320.0, 240.0), 20.0, "", (), None, axes=(20.0, 15.0))
    with pytest.raises(ValueError, match="card_diameter"):
        estimate_pose(d, K, card_diameter=0.0)
    with pytest.raises(ValueError, match="margin_px"):
        estimate_pose(d, K, margin_px=-1.0)
    with pytest.raises(ValueError, match="intrinsics"):
        estimate_pose(d, (500.0, 500.0, 320.0))
    with pytest.raises(ValueError, match="detection must be a TagDetection"):
        estimate_pose("disc", K)
    with pytest.raises(ValueError, match=r"detection.axes must be positive.*axes=\(radius, radius\)"):
        estimate_pose(TagDetection((320.0, 240.0), 20.0, "", (), None), K)
    with pytest.raises(ValueError, match="finite"):
        estimate_pose(TagDetection((math.nan, 240.0), 20.0, "", (), None, axes=(20.0, 20.0)), K)
    # Degenerate outlines: each was a confident pose (or numpy's error) before.
    def hand(axes=(20.0, 15.0), perspective=(0.0, 0.0), center=(320.0, 240.0)):
        return TagDetection(center, axes[0], "", (), None, axes=axes, perspective=perspective)

    with pytest.raises(ValueError, match=r"detection.axes must be positive pixels, got \(20.0, -15.0\)"):
        estimate_pose(hand(axes=(20.0, -15.0)), K)   # was taken as a circle, face-on
    for axes in ((20.0, 1e-9), (1e-300, 1e-300), (5.0, 40.0)):   # a range of 3e157 m; numpy's eigen error
        with pytest.raises(ValueError, match=r"between 0.01 and 1 times semi_major"):
            estimate_pose(hand(axes=axes), K)
    for persp in ((1.0, 0.0), (5.0, 0.0), (0.8, 0.8)):   # an unbounded outline: ranges of 0.1 m
        with pytest.raises(ValueError, match="detection.perspective must have a length under 1"):
            estimate_pose(hand(perspective=persp), K)
    with pytest.raises(ValueError, match="detection.center must lie within 1e\\+06 pixels"):
        estimate_pose(hand(center=(1e9, 240.0)), K)
    with pytest.raises(ValueError, match=r"focal lengths fx and fy must be in \[1, 1e\+06\]"):
        estimate_pose(hand(), (1e200, 1e200, 320.0, 240.0))   # was an overflow blamed on the outline


def test_a_pose_reports_range_and_tilt():
    p = TagPose((0.0, 0.0, 2.0), (0.0, math.sin(0.5), -math.cos(0.5)), 0.1)
    assert p.range_m == pytest.approx(2.0) and p.tilt == pytest.approx(0.5)



@pytest.mark.parametrize("change, match", [
    ({"center": "ab"}, r"detection.center must be two finite numbers \(x, y\) in pixels, got 'ab'"),
    ({"center": (320.0,)}, r"detection.center must be two finite numbers"),
    ({"axes": None}, r"detection.axes must be two finite numbers \(semi_major, semi_minor\) in pixels, got None"),
    ({"axes": (True, True)}, r"detection.axes must be two finite numbers"),
    ({"angle": "0"}, "detection.angle must be a finite number of radians, got '0'"),
    ({"perspective": (math.nan, 0.0)}, r"detection.perspective must be two finite numbers \(k1, k2\), got \(nan, 0.0\)"),
])
def test_a_bad_field_of_the_detection_is_named_with_what_it_must_be(change, match):
    # A centre of "ab" was "detection must be a TagDetection (...), got TagDetection".
    import dataclasses

    d = TagDetection((320.0, 240.0), 20.0, "", (), None, axes=(20.0, 15.0))
    with pytest.raises(ValueError, match=match):
        estimate_pose(dataclasses.replace(d, **change), K)
    assert estimate_pose(dataclasses.replace(d, center=np.array([320.0, 240.0])), K).best.range_m > 0


def _wide_angle_frame(position, normal, *, value=77, diameter=0.2, f=300.0, size=(320, 240)):
    """A disc of ``diameter`` m at ``position`` (camera frame, m) facing along ``normal``, imaged
    through the exact homography of a pinhole camera of focal ``f`` px (8x supersampled), and the
    camera's intrinsics."""
    s, m = 256, 128
    tex = render_tag(value, s, margin=m).astype(np.float32)
    n = np.asarray(normal, float) / np.linalg.norm(normal)
    a = np.cross(n, [0.0, 1.0, 0.0])
    a /= np.linalg.norm(a)
    b = np.cross(n, a)
    half = (s + 2 * m) / 2 * diameter / s
    to_card = np.array([[diameter / s, 0.0, -half], [0.0, diameter / s, -half], [0.0, 0.0, 1.0]])
    k = np.array([[f, 0.0, size[0] / 2], [0.0, f, size[1] / 2], [0.0, 0.0, 1.0]])
    h = np.diag([8.0, 8.0, 1.0]) @ k @ np.column_stack([a, b, position]) @ to_card
    big = cv2.warpPerspective(tex, h, (size[0] * 8, size[1] * 8), flags=cv2.INTER_LINEAR, borderValue=128)
    img = cv2.resize(big, size, interpolation=cv2.INTER_AREA)
    return np.clip(np.round(img), 0, 255).astype(np.uint8), (f, f, size[0] / 2, size[1] / 2)


def test_a_small_disc_off_axis_is_ambiguous_where_the_unmeasured_centre_would_pick_the_wrong_facing():
    """Under 12 px radius the detector fits no perspective; the (0, 0) it reports is no
    measurement. A wide-angle camera's corner disc, tilted 25 degrees, then imaged its centre
    nearer the mirror pose (0.05 against 0.34 px), and the estimate chose a facing 50 degrees
    off as if it knew."""
    p = np.array([-1.215, -0.81, 2.7])
    los = -p / np.linalg.norm(p)
    axis = np.cross(los, [1.0, 1.0, 0.0])
    axis /= np.linalg.norm(axis)
    th = math.radians(25.0)  # the normal turned 25 degrees away from the line of sight
    n = los * math.cos(th) + np.cross(axis, los) * math.sin(th) + axis * np.dot(axis, los) * (1 - math.cos(th))
    img, k = _wide_angle_frame(p, n)
    (d,) = TagDetector().detect(img)
    assert d.radius < PERSPECTIVE_MIN_RADIUS_PX and d.perspective == (0.0, 0.0)
    est = estimate_pose(d, k, card_diameter=0.2)
    assert est.ambiguous
    assert min(angle_between(q.normal, n) for q in est.poses) < 3.0
    assert np.linalg.norm(np.array(est.best.position) - p) < 0.03 * np.linalg.norm(p)
    # The same detection with perspective terms given (by hand) is taken as measured.
    given = dataclasses.replace(d, perspective=(1e-3, 0.0))
    assert not estimate_pose(given, k, card_diameter=0.2, margin_px=0.0).ambiguous


def test_the_pose_knows_the_radius_from_which_the_detector_fits_perspective():
    from hri_sim.tags import decode

    assert PERSPECTIVE_MIN_RADIUS_PX == decode._PERSPECTIVE_RADIUS
