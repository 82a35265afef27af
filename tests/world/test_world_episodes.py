"""A built world starts a new episode in place (UnderwaterWorld.start_episode) exactly as a new
world of that configuration would: same state and same frames, bit for bit."""
from __future__ import annotations

import numpy as np
import pytest

from hri_sim.world import CardShow, TagMarker, UnderwaterWorld, WorldConfig

BASE = dict(camera_width=96, camera_height=72, water="1C",
            markers=(TagMarker(value=68, pos=(2.0, -0.8, -3.0)),))
FIRST = WorldConfig(**BASE, robot_pose=(0.0, 0.0, -3.0, 0.0), diver_pose=(3.0, 0.2, -3.1, 185.0),
                    cards=(CardShow(value=17, t_start=0.0, t_end=1e6),))
SECOND = WorldConfig(**BASE, robot_pose=(0.5, -0.3, -2.5, 20.0), diver_pose=(2.2, -0.4, -2.9, 170.0),
                     diver_kick_hz=0.8, cards=(CardShow(value=200, t_start=0.3, t_end=1e6),))


def test_an_episode_started_in_place_is_a_new_world_bit_for_bit():
    fresh = UnderwaterWorld(SECOND, seed=11)
    reused = UnderwaterWorld(FIRST, seed=5)
    try:
        # The first episode leaves its traces: a moved robot, a light, an image on the card.
        reused.step(np.array([1.0, 0.0, 0.0, 0.3]), 0.5)
        reused.set_light(True)
        reused.show_card_image(np.zeros((256, 256), np.uint8))
        reused.render()
        assert reused.start_episode(SECOND, seed=11) and reused.config == SECOND
        rng = np.random.default_rng(0)
        for _ in range(25):
            for cam in ("robot", "chase"):
                assert np.array_equal(fresh.render(cam), reused.render(cam))
            assert np.array_equal(fresh.data.qpos, reused.data.qpos)
            assert np.array_equal(fresh.data.qvel, reused.data.qvel)
            a = rng.uniform(-1.0, 1.0, 4)
            fresh.step(a, 0.1)
            reused.step(a, 0.1)
    finally:
        fresh.close()
        reused.close()


@pytest.mark.parametrize("change", [dict(water="I"), dict(camera_width=128), dict(card_diameter=0.25),
                                    dict(markers=()), dict(noise_sigma=1.0)])
def test_a_change_beyond_the_episode_fields_asks_for_a_new_world(change):
    world = UnderwaterWorld(FIRST, seed=0)
    try:
        before = world.data.qpos.copy()
        world.step(np.array([0.5, 0.0, 0.0, 0.0]), 0.2)
        moved = world.data.qpos.copy()
        assert not world.start_episode(WorldConfig(**{**BASE, **change}), seed=0)
        assert world.config == FIRST and np.array_equal(world.data.qpos, moved)
        assert not np.array_equal(moved, before)
    finally:
        world.close()


def test_start_episode_wants_a_world_config():
    world = UnderwaterWorld(FIRST)
    try:
        with pytest.raises(ValueError, match="config must be a WorldConfig"):
            world.start_episode({"robot_pose": (0, 0, -3, 0)})
    finally:
        world.close()
