"""Frustum culling in the offscreen camera: what it leaves out of the scene is never in the image."""
from __future__ import annotations

import numpy as np
import pytest

from hri_sim.world import TagMarker, UnderwaterWorld, WorldConfig
from hri_sim.world.camera import OffscreenCamera


@pytest.fixture(scope="module")
def world():
    # A marker behind the robot and one beside the diver: both leave and enter the views as it turns.
    markers = (TagMarker(value=12, pos=(-2.0, 0.5, -3.0), yaw_deg=0.0),
               TagMarker(value=99, pos=(3.0, -1.5, -3.0), yaw_deg=180.0))
    w = UnderwaterWorld(WorldConfig(camera_width=64, camera_height=48, markers=markers), seed=0)
    yield w
    w.close()


def test_culled_frames_equal_unculled_frames(world):
    model, data = world.model, world.view_data  # the state the world renders, synced below
    culled = OffscreenCamera(model, 64, 48)
    full = OffscreenCamera(model, 64, 48, cull=False)
    groups = (model.geom_group.copy(), model.site_group.copy())
    cams = [world.camera_id(c) for c in ("robot", "chase", "overview")]
    left_out = {c: 0 for c in cams}
    try:
        for _ in range(8):
            world.step([0.0, 0.0, 0.0, 0.8], 0.5)   # turn on the spot
            world._sync()
            for cid in cams:
                rgb_a, z_a = (a.copy() for a in culled.capture(data, cid, depth=True))
                n_culled = culled.scene.ngeom
                rgb_b, z_b = full.capture(data, cid, depth=True)
                left_out[cid] += full.scene.ngeom - n_culled
                np.testing.assert_array_equal(rgb_a, rgb_b)
                np.testing.assert_array_equal(z_a, z_b)
                # The model is as it was: culling only hides objects for one scene update.
                np.testing.assert_array_equal(model.geom_group, groups[0])
                np.testing.assert_array_equal(model.site_group, groups[1])
    finally:
        culled.close()
        full.close()
    # The robot's own hull, lamp, mast and thrusters are behind its camera in every frame.
    assert left_out[cams[0]] >= 8 * 10
    assert left_out[cams[1]] > 0


def test_no_culling_with_shadows():
    world = UnderwaterWorld(WorldConfig(camera_width=32, camera_height=24), seed=0)
    try:
        cam = OffscreenCamera(world.model, 32, 24, shadows=True)
        plain = OffscreenCamera(world.model, 32, 24, cull=False)
        cid = world.camera_id("robot")
        cam.capture(world.data, cid, depth=False)
        plain.capture(world.data, cid, depth=False)
        assert cam.scene.ngeom == plain.scene.ngeom  # objects out of view may cast shadows into it
        cam.close()
        plain.close()
    finally:
        world.close()


def test_bad_camera_id_is_named(world):
    cam = OffscreenCamera(world.model, 32, 24)
    try:
        with pytest.raises(ValueError, match="camera id 99"):
            cam.capture(world.data, 99, depth=False)
    finally:
        cam.close()
