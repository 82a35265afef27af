"""Cameras and cards on the live model: what is rendered is what the script shows, where it is."""
from __future__ import annotations

import ctypes.util
import os
import subprocess
import sys
from pathlib import Path

import mujoco
import numpy as np
import pytest

from hri_sim.bench.sim import read_card
from hri_sim.tags import TagDetector
from hri_sim.world import CardShow, UnderwaterWorld, WorldConfig, card_ahead_config
from hri_sim.world.builder import CARD_TEXTURE_PX, CARD_WIDTH_RATIO, disc_mesh

ROOT = Path(__file__).resolve().parents[2]
SCRIPT = (CardShow(value=210, t_start=0.0, t_end=1.0),
          CardShow(value=37, t_start=1.0, t_end=2.0),
          CardShow(value=None, t_start=2.0, t_end=3.0))   # then stowed from t = 3


@pytest.fixture(scope="module")
def world():
    w = UnderwaterWorld(WorldConfig(cards=SCRIPT), seed=3)
    yield w
    w.close()


@pytest.fixture(scope="module")
def detector():
    return TagDetector()


def _advance_to(world, t):
    world.step(np.zeros(4), round((t - world.time) / world.model.opt.timestep) * world.model.opt.timestep)



def test_frames_have_the_configured_shape(world):
    for cam in ("robot", "chase"):
        for water in (True, False):
            img = world.render(cam, water=water)
            assert img.shape == (480, 640, 3) and img.dtype == np.uint8
    z = world.render_depth()
    assert z.shape == (480, 640) and z.dtype == np.float32
    small = UnderwaterWorld(WorldConfig(camera_width=96, camera_height=72))
    assert small.render().shape == (72, 96, 3)
    small.close()


def test_unknown_camera_lists_the_cameras(world):
    with pytest.raises(ValueError) as e:
        world.render("front")
    msg = str(e.value)
    for name in ("'front'", "robot", "chase", "overview"):
        assert name in msg
    with pytest.raises(ValueError, match="cameras: robot, chase"):
        world.render_depth("eye")


def test_cards_switch_on_the_live_model_and_decode(world, detector):
    world.reset()
    seen = []
    for t, want in ((0.5, 210), (1.5, 37)):
        _advance_to(world, t)
        assert world.card_value() == want
        found = [d for d in detector.detect(world.render("robot")) if d.value is not None]
        seen.append([d.value for d in found])
        assert [d.value for d in found] == [want], seen
    _advance_to(world, 2.5)                    # blank side: a grey card, no tag
    assert world.card_value() is None
    assert all(d.value is None and d.bits == "" for d in detector.detect(world.render("robot")))
    blank_px, blank_depth = world.project(world.card_position())
    z = world.render_depth()
    u, v = np.round(blank_px).astype(int)
    assert abs(z[v, u] - blank_depth) < 0.02  # the card is there
    _advance_to(world, 3.5)                    # stowed: the card is gone from view
    z = world.render_depth()
    assert z[v, u] > blank_depth + 0.05


def test_card_texture_is_upright_not_mirrored(world):
    world.reset()
    _advance_to(world, 0.5)
    n = CARD_TEXTURE_PX
    img = np.full((n, n, 3), 128, np.uint8)
    q = n // 4
    img[q - 20:q + 20, q - 20:q + 20] = (255, 0, 0)            # top left: red
    img[q - 20:q + 20, 3 * q - 20:3 * q + 20] = (0, 255, 0)    # top right: green
    img[3 * q - 20:3 * q + 20, q - 20:q + 20] = (0, 0, 255)    # bottom left: blue
    world.show_card_image(img)
    frame = world.render("robot", water=False).astype(int)
    centre, depth = world.project(world.card_position())
    # One texture quarter in pixels on screen (the card faces the camera squarely).
    card_radius_m = world.config.card_diameter / 2 * CARD_WIDTH_RATIO
    step = 0.5 * card_radius_m * world.camera_intrinsics()[0] / depth
    for (dx, dy), channel in (((-1, -1), 0), ((1, -1), 1), ((-1, 1), 2)):
        x, y = np.round(centre + step * np.array([dx, dy])).astype(int)
        px = frame[y, x]
        assert px[channel] > px[(channel + 1) % 3] + 40 and px[channel] > px[(channel + 2) % 3] + 40, \
            (dx, dy, px.tolist())
    # The scripted value comes back when the shown value next changes.
    _advance_to(world, 1.5)
    assert [d.value for d in TagDetector().detect(world.render("robot")) if d.value is not None] == [37]


def test_intrinsics_depth_and_the_detected_disc_agree(world, detector):
    world.reset()
    _advance_to(world, 0.5)
    (u, v), depth = world.project(world.card_position())
    det = [d for d in detector.detect(world.render("robot")) if d.value == 210]
    assert len(det) == 1
    d = det[0]
    assert np.hypot(d.center[0] - u, d.center[1] - v) < 1.0
    fx = world.camera_intrinsics()[0]
    assert abs(d.radius - fx * world.config.card_diameter / 2 / depth) < 0.03 * d.radius
    z = world.render_depth()
    assert abs(z[int(v), int(u)] - depth) < 0.01
    assert np.isinf(z[0, 0])                 # open water above the horizon


def test_light_shows_in_the_chase_camera(world):
    world.reset()
    lamp = world.model.geom("robot/lamp").id
    world.render("chase", water=False)
    (u, v), _ = world.project(world.data.geom_xpos[lamp], "chase")
    u, v = int(round(u)), int(round(v))
    off = world.render("chase", water=False)[v - 2:v + 3, u - 2:u + 3].astype(float).mean()
    world.set_light(True)
    assert world.light_on
    on = world.render("chase", water=False)[v - 2:v + 3, u - 2:u + 3].astype(float).mean()
    world.set_light(False)
    assert on > off + 40


def test_same_seed_same_frames(world):
    other = UnderwaterWorld(WorldConfig(cards=SCRIPT), seed=3)
    world.reset(seed=3)
    first = world.render("robot")
    np.testing.assert_array_equal(first, other.render("robot"))
    world.reset()                       # the noise runs on: a new episode, new noise
    assert not np.array_equal(world.render("robot"), first)
    world.reset(seed=4)
    assert not np.array_equal(world.render("robot"), first)
    world.reset(seed=3)
    np.testing.assert_array_equal(world.render("robot"), first)
    other.close()


def test_spectator_cameras_see_the_water_and_leave_the_robot_frames_alone():
    from hri_sim.water import water_preset

    cfg = WorldConfig(cards=SCRIPT, camera_width=160, camera_height=120)
    plain, viewed = UnderwaterWorld(cfg, seed=7), UnderwaterWorld(cfg, seed=7)
    try:
        for _ in range(3):
            chase = viewed.render("chase")
            viewed.render("overview")
            np.testing.assert_array_equal(plain.render("robot"), viewed.render("robot"))
        np.testing.assert_array_equal(viewed.render("chase"), chase)   # noise-free: no draws
        # Under water: open water shows the water's veiling light, not the renderer's black.
        open_water = np.isinf(viewed.render_depth("chase"))
        assert open_water.mean() > 0.05
        b_inf = np.asarray(water_preset(cfg.water).b_inf) * 255
        assert np.abs(chase[open_water] - b_inf).max() <= 1.0
        assert viewed.render("chase", water=False)[open_water].max() < 10
    finally:
        plain.close()
        viewed.close()


def test_shadows_and_reflections_off_by_default(world):
    world.render()
    flags = world._camera.scene.flags
    assert not flags[mujoco.mjtRndFlag.mjRND_SHADOW] and not flags[mujoco.mjtRndFlag.mjRND_REFLECTION]


def test_every_model_element_is_named(world):
    m = world.model
    for kind, count in ((mujoco.mjtObj.mjOBJ_BODY, m.nbody), (mujoco.mjtObj.mjOBJ_GEOM, m.ngeom),
                        (mujoco.mjtObj.mjOBJ_SITE, m.nsite), (mujoco.mjtObj.mjOBJ_JOINT, m.njnt),
                        (mujoco.mjtObj.mjOBJ_CAMERA, m.ncam), (mujoco.mjtObj.mjOBJ_LIGHT, m.nlight),
                        (mujoco.mjtObj.mjOBJ_ACTUATOR, m.nu), (mujoco.mjtObj.mjOBJ_MATERIAL, m.nmat),
                        (mujoco.mjtObj.mjOBJ_TEXTURE, m.ntex)):
        start = 1 if kind == mujoco.mjtObj.mjOBJ_BODY else 0   # body 0 is the world
        names = [mujoco.mj_id2name(m, kind, i) for i in range(start, count)]
        assert all(names), (kind, names)


@pytest.mark.skipif(ctypes.util.find_library("OSMesa") is not None, reason="OSMesa is installed here")
def test_missing_gl_backend_is_one_clear_error(tmp_path):
    env = dict(os.environ, MUJOCO_GL="osmesa", PYOPENGL_PLATFORM="osmesa")
    argv = ["render", str(ROOT / "envs" / "preview.toml"), "-o", str(tmp_path / "f.png")]
    code = f"import sys; from hri_sim.cli import main; sys.exit(main({argv!r}))"
    r = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=120)
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "libosmesa6" in lines[0] and "libegl1 libopengl0 libgl1-mesa-dri" in lines[0]


def test_the_card_mesh_is_a_closed_prism_with_outward_faces():
    mesh = disc_mesh(12)
    v = np.reshape(mesh["vertex"], (-1, 3))
    n = np.reshape(mesh["normal"], (-1, 3))
    f = np.reshape(mesh["face"], (-1, 3))
    st = np.reshape(mesh["texcoord"], (-1, 2))
    assert len(v) == len(n) == len(st) == 4 * 12 + 2 and len(f) == 4 * 12
    assert np.allclose(np.hypot(v[1:-1, 0], v[1:-1, 1]), 1.0) and (np.abs(v[:, 2]) == 1.0).all()
    assert np.allclose(np.linalg.norm(n, axis=1), 1.0)
    # Each triangle winds counter-clockwise seen from outside: its normal agrees with its vertices'.
    tri = np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]])
    assert (np.einsum("ij,ij->i", tri, n[f].mean(axis=1)) > 0).all()
    # Every edge is shared by exactly two triangles (no hole), and the texture spans the caps.
    # Triangles sharing an edge across a cap's rim and the side have vertices of their own there
    # (sharp edges), so the closed surface is checked on positions, not indices.
    pos = {tuple(p): k for k, p in enumerate(np.round(v, 9).tolist())}
    ids = np.array([[pos[tuple(p)] for p in np.round(v[t], 9).tolist()] for t in f])
    edges = np.sort(np.concatenate([ids[:, [0, 1]], ids[:, [1, 2]], ids[:, [2, 0]]]), axis=1)
    _, counts = np.unique(edges, axis=0, return_counts=True)
    assert (counts == 2).all()
    assert np.allclose(st, (v[:, :2] + 1) / 2)
    with pytest.raises(ValueError, match="segments must be an integer >= 3, got 2"):
        disc_mesh(2)


def test_the_card_stays_round_however_coarse_the_built_in_shapes(detector):
    """The face and back are meshes: MuJoCo's tessellation of its own shapes (here 3 slices,
    which make a cylinder a triangular prism) leaves the card's pixels exactly as they were."""
    frames = {}
    for slices, stacks in ((12, 6), (3, 2)):
        w = UnderwaterWorld(card_ahead_config(1.0, value=210, water="I"), seed=0)
        w.model.vis.quality.numslices, w.model.vis.quality.numstacks = slices, stacks
        frames[slices] = w.render("robot", water=False)
        (u, v), depth = w.project(w.card_position())
        fx = w.camera_intrinsics()[0]
        radius_px = fx * w.config.card_diameter / 2 * CARD_WIDTH_RATIO / depth
        d = read_card(w, detector)
        assert d is not None and d.value == 210, slices
        w.close()
    yy, xx = np.mgrid[:frames[3].shape[0], :frames[3].shape[1]]
    inside = np.hypot(xx + 0.5 - u, yy + 0.5 - v) < 0.97 * radius_px
    assert inside.sum() > 1000
    assert np.array_equal(frames[3][inside], frames[12][inside])


def test_the_seabed_fades_into_the_water_with_no_horizon():
    """In the clearest water a level view shows the seabed fading into the veiling light: no row
    of the frame differs from the next by more than 2 grey levels (a seabed 40 m across ended in
    a step of 18 in blue)."""
    w = UnderwaterWorld(WorldConfig(water="I", robot_pose=(0.0, 0.0, -3.0, 90.0),
                                    diver_pose=(0.0, -4.0, -3.0, 90.0), noise_sigma=0.0, shot_noise=0.0))
    try:
        img = w.render().astype(float)
        depth = w.render_depth()
    finally:
        w.close()
    rows = img.mean(axis=1)
    assert np.abs(np.diff(rows, axis=0)).max() < 2.0
    # The seabed is there, far beyond the old edge: up to a degree below the level horizon at the
    # middle row (7 m below the camera, 400 m out: 1.0 degrees, 8 px at this field of view).
    h = img.shape[0]
    floor = depth[h // 2 + 10:, :]
    assert np.isfinite(floor).all() and floor.max() > 200.0
