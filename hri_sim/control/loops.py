"""Closed loops on the robot's own sensors: heading, depth and body-frame speed to thruster efforts.

The robot's navigation sensors (depth gauge, IMU attitude and gyro, a DVL-like body velocity) are
:class:`hri_sim.world.RobotState`; the efforts are the world's ``[surge, sway, heave, yaw]``
command, each in [-1, 1]. Speed loops use a feed-forward from the robot's quadratic drag (thrust
∝ speed², so effort = (u / u_max)²) plus a proportional correction; heading is a PD loop on the
wrapped yaw error with the gyro as the derivative; depth is a cascade: the depth error asks for a
vertical speed (limited, so long transits do not overshoot), which a speed loop of the same kind
holds, with an integral near the set depth that absorbs a robot not neutrally buoyant. Every gain is multiplied by the language's ``gains``
parameter (1 = the tuned loops).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from hri_sim._checks import check_number

__all__ = ["LoopGains", "Setpoint", "InnerLoops", "wrap_angle"]


def wrap_angle(a: float) -> float:
    """``a`` (rad) wrapped into ``[-pi, pi)``."""
    return (a + math.pi) % (2 * math.pi) - math.pi


@dataclass(frozen=True)
class LoopGains:
    """Gains of the inner loops (tuned on the world's robot: 0.62 m/s top surge, 1.9 rad/s yaw).

    Attributes
    ----------
    yaw_kp : float
        Yaw effort per radian of heading error.
    yaw_kd : float
        Yaw effort per rad/s of yaw rate (damping).
    depth_kp : float
        Vertical speed asked per metre of depth error, 1/s.
    heave_speed : float
        Largest vertical speed asked for, m/s.
    depth_ki : float
        Heave effort per metre-second of integrated depth error (integrated within 0.3 m only).
    depth_i_limit : float
        Largest heave effort the integral may hold.
    heave_kp : float
        Heave effort per m/s of vertical speed error, on top of the feed-forward.
    max_heave_speed : float
        Vertical speed the robot reaches at full heave effort, m/s.
    speed_kp : float
        Surge/sway effort per m/s of speed error, on top of the feed-forward.
    max_speed : float
        Speed the robot reaches at full effort on one axis, m/s (the feed-forward's scale).
    """

    yaw_kp: float = 0.6
    yaw_kd: float = 0.25
    depth_kp: float = 0.6
    heave_speed: float = 0.3
    heave_kp: float = 3.0
    depth_ki: float = 0.1
    depth_i_limit: float = 0.3
    max_heave_speed: float = 0.41
    speed_kp: float = 1.5
    max_speed: float = 0.6

    def __post_init__(self) -> None:
        for name in ("yaw_kp", "yaw_kd", "depth_kp", "heave_speed", "heave_kp", "depth_ki", "depth_i_limit",
                     "max_heave_speed", "speed_kp", "max_speed"):
            # Stored as floats, as ControllerConfig stores its numbers (NumPy scalars are taken).
            object.__setattr__(self, name, check_number(name, getattr(self, name), inclusive=True,
                                                        owner="LoopGains: "))
        for name in ("max_speed", "max_heave_speed", "heave_speed"):
            if getattr(self, name) <= 0:
                raise ValueError(f"LoopGains: {name} must be > 0 m/s, got {getattr(self, name)!r}")
        for name in ("yaw_kp", "depth_kp"):
            if getattr(self, name) <= 0:  # at 0 no turn or depth change could ever end
                raise ValueError(f"LoopGains: {name} must be > 0 (the loop's gain; at 0 the robot never turns or "
                                 f"changes depth), got {getattr(self, name)!r}")


@dataclass(frozen=True)
class Setpoint:
    """What the inner loops hold: world yaw (rad), depth (m, positive down), body speeds (m/s)."""

    yaw: float
    depth: float
    surge: float = 0.0
    sway: float = 0.0


class InnerLoops:
    """Heading, depth and speed loops; one instance per episode (the depth integral is state).

    Parameters
    ----------
    gains : LoopGains, keyword-only
    """

    def __init__(self, *, gains: LoopGains = LoopGains()) -> None:
        if not isinstance(gains, LoopGains):
            raise ValueError(f"gains must be a LoopGains, got {type(gains).__name__}")
        self.gains = gains
        self._depth_i = 0.0

    def reset(self) -> None:
        """Forget the depth integral."""
        self._depth_i = 0.0

    def efforts(self, state, setpoint: Setpoint, dt: float, *, scale: float = 1.0) -> np.ndarray:
        """Efforts ``(4,)`` ``[surge, sway, heave, yaw]`` in [-1, 1] that drive ``state`` to ``setpoint``.

        Parameters
        ----------
        state : RobotState
            Proprioception: ``rpy``, ``velocity_body``, ``angular_velocity_body``, ``depth``.
        setpoint : Setpoint
        dt : float
            Control period, s (for the integral).
        scale : float, keyword-only
            The ``gains`` parameter: a factor on every feedback gain (not on the feed-forward).
        """
        g = self.gains
        yaw_err = wrap_angle(setpoint.yaw - float(state.rpy[2]))
        r = float(state.angular_velocity_body[2])
        yaw = scale * (g.yaw_kp * yaw_err - g.yaw_kd * r)

        # Positive heave is up: too deep (depth > setpoint) asks to rise.
        depth_err = float(state.depth) - setpoint.depth
        w_up = float(state.velocity_body[2])
        w_ref = float(np.clip(scale * g.depth_kp * depth_err, -g.heave_speed, g.heave_speed))
        if abs(depth_err) < 0.3:
            self._depth_i = float(np.clip(self._depth_i + scale * g.depth_ki * depth_err * dt,
                                          -g.depth_i_limit, g.depth_i_limit))
        heave = self._feed_forward(w_ref, g.max_heave_speed) + scale * g.heave_kp * (w_ref - w_up) + self._depth_i

        u, v = float(state.velocity_body[0]), float(state.velocity_body[1])
        surge = self._feed_forward(setpoint.surge, g.max_speed) + scale * g.speed_kp * (setpoint.surge - u)
        sway = self._feed_forward(setpoint.sway, g.max_speed) + scale * g.speed_kp * (setpoint.sway - v)
        return np.clip(np.array([surge, sway, heave, yaw]), -1.0, 1.0)

    @staticmethod
    def _feed_forward(speed: float, top: float) -> float:
        # Quadratic drag: thrust, hence effort, grows with the square of the speed.
        x = speed / top
        return math.copysign(min(x * x, 1.0), x)
