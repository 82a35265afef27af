"""Several worlds rendering in one thread: each frame comes from its own world's GL context."""
from __future__ import annotations

import mujoco
import numpy as np

from hri_sim.world import TagMarker, UnderwaterWorld, WorldConfig


def test_interleaved_worlds_render_their_own_scenes():
    # Different textures (b has a marker in view) and buffer sizes: a frame drawn with the
    # other world's context would show it.
    a = UnderwaterWorld(WorldConfig(camera_width=48, camera_height=32), seed=1)
    b = UnderwaterWorld(WorldConfig(camera_width=96, camera_height=80, robot_pose=(0.0, 0.0, -3.0, 0.0),
                                    markers=(TagMarker(value=77, pos=(1.5, 0.0, -3.0)),)), seed=2)
    try:
        alone_a = [a.render("robot", water=False), a.render("chase", water=False)]
        alone_b = [b.render("robot", water=False), b.render("chase", water=False)]
        # Another renderer made current in between (as any MuJoCo user may do) is noticed too.
        other = mujoco.Renderer(a.model, 32, 32)
        other.update_scene(a.data)
        other.render()
        for _ in range(2):
            np.testing.assert_array_equal(a.render("robot", water=False), alone_a[0])
            np.testing.assert_array_equal(b.render("robot", water=False), alone_b[0])
            other.render()
            np.testing.assert_array_equal(a.render("chase", water=False), alone_a[1])
            np.testing.assert_array_equal(b.render("chase", water=False), alone_b[1])
        other.close()
    finally:
        a.close()
        b.close()
