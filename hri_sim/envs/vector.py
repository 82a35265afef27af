"""Vector environments: worker processes started with ``spawn``, each with its own renderer.

An OpenGL context cannot be inherited: a process forked after it rendered (Mesa's EGL holds
threads and locks that do not survive ``fork``) hangs when it makes its own context. The
environments create nothing of MuJoCo or OpenGL before their first ``reset``, so forked workers
are safe as long as the parent has not rendered; every context hri_sim makes is recorded
(:func:`hri_sim.world.gl.note_context`: an env's reset, a world's first render through its own
API, the bench), and :func:`check_not_forked_after_render` turns the unsafe case into a clear
error instead of a hang. The ids' ``vector_entry_point`` builds an
:class:`gymnasium.vector.AsyncVectorEnv` whose workers are spawned, so ``gym.make_vec(id,
num_envs=4)`` is safe whatever the parent did; with ``vectorization_mode="async"`` pass
``vector_kwargs={"context": "spawn"}``.
"""
from __future__ import annotations

import os

from hri_sim.world import gl  # no MuJoCo: the record of the OpenGL contexts made

__all__ = ["VECTOR_OPTIONS", "make_async_spawn", "make_tag_approach_vec", "make_diver_command_vec",
           "note_render", "check_not_forked_after_render"]


def note_render() -> None:
    """Record that this process has an OpenGL context (the world's renderer does so when it is
    made: :func:`hri_sim.world.gl.note_context`)."""
    gl.note_context()


def check_not_forked_after_render() -> None:
    """Raise if this process was forked from one that had already rendered.

    Raises
    ------
    RuntimeError
        Naming the fix: start workers with ``spawn`` (``vector_kwargs={"context": "spawn"}``).
    """
    parent = gl.context_made_in()
    if parent is not None and parent != os.getpid():
        raise RuntimeError(
            f"this process (pid {os.getpid()}) was forked from pid {parent} after that process had "
            "rendered with OpenGL, and a new OpenGL context would hang here; start vector env workers "
            "with spawn: gym.make_vec(id, num_envs=N) (spawns by default) or "
            "gym.make_vec(id, num_envs=N, vectorization_mode='async', vector_kwargs={'context': 'spawn'})")


#: Arguments of :class:`gymnasium.vector.AsyncVectorEnv` that :func:`make_async_spawn` takes
#: among the env's own (Gymnasium's ``make_vec`` hands a vector entry point nothing else).
VECTOR_OPTIONS = ("autoreset_mode", "shared_memory", "copy", "daemon", "observation_mode")


def make_async_spawn(env_id: str, *, num_envs: int, max_episode_steps: int | None = None, **kwargs):
    """An AsyncVectorEnv of ``num_envs`` copies of ``env_id`` in spawned worker processes.

    ``kwargs`` are the env's arguments, but for those of :data:`VECTOR_OPTIONS`, which go to the
    AsyncVectorEnv: ``gym.make_vec(id, num_envs=4, autoreset_mode=AutoresetMode.SAME_STEP)``.
    Wrappers around each env take ``vectorization_mode="async"``, ``vector_kwargs={"context":
    "spawn"}`` and ``wrappers=[...]`` (Gymnasium refuses them for a vector entry point)."""
    import gymnasium as gym  # noqa: PLC0415

    if isinstance(num_envs, bool) or not isinstance(num_envs, int) or num_envs < 1:
        raise ValueError(f"num_envs must be an int >= 1, got {num_envs!r}")
    vector_options = {k: kwargs.pop(k) for k in VECTOR_OPTIONS if k in kwargs}

    def make_one():
        import hri_sim  # noqa: F401, PLC0415  (registers the ids in the worker)

        return gym.make(env_id, max_episode_steps=max_episode_steps, **kwargs)

    return gym.vector.AsyncVectorEnv([make_one] * num_envs, context="spawn", **vector_options)


def make_tag_approach_vec(num_envs: int = 1, **kwargs):
    """``vector_entry_point`` of ``hri_sim/TagApproach-v0``."""
    return make_async_spawn("hri_sim/TagApproach-v0", num_envs=num_envs, **kwargs)


def make_diver_command_vec(num_envs: int = 1, **kwargs):
    """``vector_entry_point`` of ``hri_sim/DiverCommand-v0``."""
    return make_async_spawn("hri_sim/DiverCommand-v0", num_envs=num_envs, **kwargs)
