"""Resets reuse the episode's world (UnderwaterWorld.start_episode): an episode after others is the
episode a new environment gives for that seed, step for step."""
import gymnasium as gym
import numpy as np
import pytest

import hri_sim  # noqa: F401  (registers the ids)


@pytest.mark.parametrize("env_id, kwargs", [("hri_sim/TagApproach-v0", {"camera_size": (96, 72)}),
                                            ("hri_sim/DiverCommand-v0", {"camera_size": (96, 72)})])
def test_an_episode_after_others_is_a_new_envs_episode(env_id, kwargs):
    used, new = gym.make(env_id, **kwargs), gym.make(env_id, **kwargs)
    try:
        used.reset(seed=1)
        for _ in range(5):
            used.step(used.action_space.sample())
        world = used.unwrapped.world
        obs_a, info_a = used.reset(seed=7)
        assert used.unwrapped.world is world  # the same world, started again
        obs_b, info_b = new.reset(seed=7)
        assert np.array_equal(obs_a, obs_b) and info_a == info_b
        rng = np.random.default_rng(3)
        for _ in range(30):
            a = rng.uniform(-1, 1, 4).astype(np.float32)
            got_a, got_b = used.step(a), new.step(a)
            assert np.array_equal(got_a[0], got_b[0]) and got_a[1:] == got_b[1:]
            if got_a[2] or got_a[3]:
                break
    finally:
        used.close()
        new.close()
