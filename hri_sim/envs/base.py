"""The machinery the hri_sim environments share: world lifecycle, observation modes, actions, rendering.

:class:`UnderwaterEnv` is a :class:`gymnasium.Env` over one :class:`~hri_sim.world.UnderwaterWorld`.
A task subclass says how an episode's world is drawn (:meth:`UnderwaterEnv._episode_world`) and how
a step is scored (:meth:`UnderwaterEnv._score`); this class owns timing (one action is held for
``control_period`` seconds of physics), the robot's senses (:class:`~hri_sim.envs.sensing.RobotSenses`)
and the three observation modes. Nothing touches MuJoCo or OpenGL before the first ``reset``: a
vector environment's parent process can build the env to read its spaces, and every worker creates
its own renderer in its own thread.
"""
from __future__ import annotations

from dataclasses import dataclass

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from hri_sim._checks import is_finite_real
from hri_sim.envs.sensing import SensedFrame, feature_bounds
from hri_sim.world.config import CAMERA_FOVY_RANGE_DEG, CAMERA_PX_RANGE

__all__ = ["OBS_MODES", "RENDER_MODES", "UnderwaterEnv", "Score"]

#: Observation modes: the feature vector, the camera frame, or both in a Dict.
OBS_MODES = ("features", "image", "both")
#: Render modes (``render()`` returns the chase view beside the robot's view).
RENDER_MODES = ("rgb_array",)
# Factor by which render() enlarges the small camera frames (nearest neighbour) for viewing.
_RENDER_ZOOM = 2


@dataclass(frozen=True)
class Score:
    """A step's reward terms and whether the task ended.

    Attributes
    ----------
    terms : dict of str to float
        Named reward terms (``reward_*``); the step's reward is their sum.
    terminated : bool
        The episode reached a terminal state of the task.
    info : dict
        Further entries for ``info`` (e.g. ``is_success``).
    """

    terms: dict
    terminated: bool
    info: dict


def _check_size(camera_size) -> tuple[int, int]:
    ok = False
    if isinstance(camera_size, (tuple, list, np.ndarray)):  # not a dict or a set, whose keys would be taken
        try:
            w, h = (int(v) for v in camera_size)
            ok = all(is_finite_real(v) and float(v) == int(v) for v in camera_size)
        except (TypeError, ValueError, OverflowError):
            pass  # not two numbers: ok stays False
    lo, hi = CAMERA_PX_RANGE  # the world's own range, so a scenario's camera is always one the env takes
    if not ok or not (lo <= w <= hi and lo <= h <= hi):
        raise ValueError(f"camera_size must be (width, height) in pixels, each an integer in [{lo}, {hi}], "
                         f"got {camera_size!r}")
    return w, h


def _check_positive(name: str, value, *, allow_zero: bool = False) -> float:
    if not is_finite_real(value) or value < 0 or (value == 0 and not allow_zero):
        raise ValueError(f"{name} must be a finite number {'>=' if allow_zero else '>'} 0, got {value!r}")
    return float(value)


def _check_between(name: str, value, lo: float, hi: float, unit: str) -> float:
    """A finite number in ``[lo, hi]`` (the range the world accepts, so a bad value fails when the
    env is made, not at its first reset)."""
    if not is_finite_real(value) or not lo <= value <= hi:
        raise ValueError(f"{name} must be a finite number in [{lo:g}, {hi:g}] {unit}, got {value!r}")
    return float(value)


class UnderwaterEnv(gym.Env):
    """Base of the hri_sim environments (see :class:`~hri_sim.envs.TagApproachEnv`).

    Parameters
    ----------
    features : tuple of Feature
        The task's feature layout.
    obs_mode : {"features", "image", "both"}
    render_mode : {"rgb_array"} or None
    camera_size : (int, int)
        Robot camera resolution (width, height), pixels.
    camera_fovy_deg : float
        Vertical field of view of the robot camera, degrees.
    control_period : float
        Seconds of physics per step (a multiple of the world's physics step).
    """

    metadata = {"render_modes": list(RENDER_MODES), "render_fps": 10}

    def __init__(self, *, features, obs_mode: str, render_mode: str | None, camera_size, camera_fovy_deg: float,
                 control_period: float) -> None:
        if obs_mode not in OBS_MODES:
            raise ValueError(f"obs_mode must be one of {', '.join(OBS_MODES)}, got {obs_mode!r}")
        if render_mode is not None and render_mode not in RENDER_MODES:
            raise ValueError(f"render_mode must be None or one of {', '.join(RENDER_MODES)}, got {render_mode!r}")
        self.camera_size = _check_size(camera_size)
        self.camera_fovy_deg = _check_between("camera_fovy_deg", camera_fovy_deg, *CAMERA_FOVY_RANGE_DEG, "degrees")
        self.control_period = _check_positive("control_period", control_period)
        self.obs_mode = obs_mode
        self.render_mode = render_mode
        # The steps' own rate, unrounded: a 2 s period is 0.5 fps, and rounding it gave 0 (refused
        # by RecordVideo and check_env).
        self.metadata = dict(self.metadata, render_fps=1.0 / self.control_period)
        self.features = tuple(features)
        low, high = feature_bounds(self.features)
        feature_space = spaces.Box(low, high, dtype=np.float32)
        w, h = self.camera_size
        image_space = spaces.Box(0, 255, (h, w, 3), dtype=np.uint8)
        self.observation_space = {"features": feature_space, "image": image_space,
                                  "both": spaces.Dict({"features": feature_space, "image": image_space})}[obs_mode]
        self.action_space = spaces.Box(-1.0, 1.0, (4,), dtype=np.float32)
        self.world = None
        self.senses = None
        self._detector = None
        self._frame: SensedFrame | None = None
        self._terminated = False
        self._truncated_here = False

    # ------------------------------------------------------------------ task hooks
    def _episode_world(self, rng: np.random.Generator):
        """The WorldConfig of a new episode (drawn with ``rng``) and the episode's task state."""
        raise NotImplementedError

    def _score(self, frame: SensedFrame, action: np.ndarray) -> Score:
        """Reward terms and termination after a step (ground truth allowed here)."""
        raise NotImplementedError

    def _task_features(self, frame: SensedFrame) -> np.ndarray:
        """The feature vector of the observation (default: the senses' features)."""
        return frame.features

    def _truncated(self) -> bool:
        """Whether the episode is cut off after this step by a limit of the task itself (default:
        never; the registration's ``max_episode_steps`` is the limit)."""
        return False

    # ------------------------------------------------------------------ gymnasium API
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        if options is not None and not isinstance(options, dict):
            raise ValueError(f"options must be a dict or None, got {type(options).__name__}")
        if options:  # none is taken: the episode's start comes from the seed and the env's arguments
            raise ValueError(f"options: this environment takes no reset options (its arguments set the "
                             f"episodes), got {', '.join(map(repr, options))}")
        from hri_sim.envs.sensing import RobotSenses  # noqa: PLC0415
        from hri_sim.envs.vector import check_not_forked_after_render  # noqa: PLC0415
        from hri_sim.world import UnderwaterWorld  # noqa: PLC0415  (MuJoCo loads on first reset)

        check_not_forked_after_render()

        config = self._episode_world(self.np_random)
        # The camera noise of the episode comes from the env's generator: same seed, same frames.
        world_seed = int(self.np_random.integers(2 ** 31 - 1))
        # A new episode reuses the world (its compiled model and renderer) where only the start
        # poses and the cards change, as they do between episodes here; it is then exactly the
        # world a new build would give (UnderwaterWorld.start_episode), in a few milliseconds
        # instead of a few hundred.
        if self.world is None or not self.world.start_episode(config, seed=world_seed):
            if self.world is not None:
                self.world.close()
            self.world = UnderwaterWorld(config, seed=world_seed)
            # Multisampling costs about as much as the rest of a small frame on a software
            # rasteriser and is not needed by the detector, which fits its model to the raw pixels.
            self.world.model.vis.quality.offsamples = 0
        if self._detector is None:
            from hri_sim.tags import TagDetector  # noqa: PLC0415

            # The world's camera model never compresses its frames: no JPEG lattice to look for.
            self._detector = TagDetector(jpeg_guard=False)
        self.senses = RobotSenses(self.world, detector=self._detector)
        self._frame = self.senses.sense()
        self._terminated = False
        self._truncated_here = False
        self._after_reset(self._frame)
        # The same keys as a step's info (a vector env's info then needs no masks for them).
        return self._observation(self._frame), {**self._info(self._frame), **self._start_info(self._frame)}

    def _after_reset(self, frame: SensedFrame) -> None:
        """Initialise the task's state from the first frame."""

    def _start_info(self, frame: SensedFrame) -> dict:
        """The task's entries of ``info`` at a reset: what a step reports, before any step (every
        reward term 0, no outcome)."""
        return {}

    def _distances(self, position: np.ndarray) -> tuple[float, float]:
        """``(to the diver's torso, to the card)`` from ``position``, m: ground truth, for the
        rewards and ``info`` only."""
        return (float(np.linalg.norm(self.world.diver_position() - position)),
                float(np.linalg.norm(self.world.card_position() - position)))

    def step(self, action):
        if self.world is None:
            raise RuntimeError("call reset() before step()")
        if self._terminated or self._truncated_here:
            # Gymnasium leaves a step after the end undefined; here it would go on paying the
            # final reward terms (or, truncated where the env's own episode ends, step past it),
            # so it is refused instead.
            ended = "has terminated" if self._terminated else "was truncated where it ends"
            raise RuntimeError(f"the episode {ended}; call reset() before step()")
        # Real numbers only, each checked as itself: NumPy would parse strings, drop an imaginary
        # part and take booleans as 0 and 1 (beside floats too).
        a = None
        if isinstance(action, np.ndarray) and action.dtype.kind in "iuf":
            a = action.astype(np.float64)
        elif isinstance(action, (list, tuple)) or (isinstance(action, np.ndarray) and action.dtype == object):
            items = list(action)  # a nested list or a 2-D array gives rows, which are not numbers
            if all(is_finite_real(v) for v in items):
                a = np.array([float(v) for v in items], np.float64)
        if a is None or a.shape != (4,) or not np.all(np.isfinite(a)):
            raise ValueError(f"action must be 4 finite numbers [surge, sway, heave, yaw], got {action!r}")
        # Out-of-range efforts are saturated, as a thruster would (learners' samples overshoot).
        a = np.clip(a, -1.0, 1.0)
        self.world.step(a, self.control_period)
        self._frame = self.senses.sense()
        score = self._score(self._frame, a)
        reward = float(sum(score.terms.values()))
        info = self._info(self._frame)
        info.update(score.terms)
        info.update(score.info)
        self._terminated = bool(score.terminated)
        self._truncated_here = bool(self._truncated())
        return self._observation(self._frame), reward, self._terminated, self._truncated_here, info

    def render(self):
        if self.render_mode is None:
            gym.logger.warn("render() called without a render_mode; make the env with render_mode='rgb_array'")
            return None
        if self.world is None:
            raise RuntimeError("call reset() before render()")
        chase = self.world.render("chase")
        view = np.hstack([chase, self._frame.image])
        return np.repeat(np.repeat(view, _RENDER_ZOOM, axis=0), _RENDER_ZOOM, axis=1)

    def __getstate__(self) -> dict:
        # Before reset an env is its arguments, and pickles (a vector env's workers are made from
        # them); after it, its world holds a MuJoCo model and an OpenGL context bound to the
        # thread that made it, which neither pickle nor copy.deepcopy can take.
        if self.world is not None:
            raise TypeError(f"a {type(self).__name__} cannot be pickled or copied after reset(): its world "
                            "holds a MuJoCo renderer bound to the thread that made it; pickle or copy the env "
                            "before its first reset, or make another with gymnasium.make")
        return self.__dict__.copy()

    def close(self) -> None:
        if self.world is not None:
            self.world.close()
            self.world = None
        super().close()

    # ------------------------------------------------------------------ observation
    def _observation(self, frame: SensedFrame):
        # The image a copy: the env keeps its frame for render(), which an observation edited in
        # place (a wrapper normalising it, say) must not change.
        if self.obs_mode == "features":
            return self._task_features(frame)
        if self.obs_mode == "image":
            return frame.image.copy()
        return {"features": self._task_features(frame), "image": frame.image.copy()}

    def _info(self, frame: SensedFrame) -> dict:
        p = frame.primary
        # The time as a decimal of the physics step's precision (240 steps of 0.1 s are 24.0 s,
        # not the 23.99999999999951 MuJoCo's sum of steps holds), as the scenario runner logs it.
        return {"time": round(self.world.time, 9), "n_detections": frame.n_detections,
                "fused_bits": "" if p is None else p.fused_bits}
