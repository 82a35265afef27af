"""What the robot knows: its camera frame, read by the tag detector and the tracker, and its own motion.

:class:`RobotSenses` is the observation side of the environments: every control step it renders
the robot's camera (after the water model), runs :class:`~hri_sim.tags.TagDetector` on the
frame and folds the detections into a :class:`~hri_sim.perception.TagTracker`; the feature vector
is built from the tracker's primary track and the robot's navigation state (depth, attitude,
body velocities). Nothing else reaches the observation: the diver's and the card's true poses and
the true card value are for rewards only. The feature layout is :data:`TAG_FEATURES` (names,
units, bounds) so the environments' spaces, docstrings and the policies share one definition.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["Feature", "TAG_FEATURES", "RobotSenses", "SensedFrame", "feature_bounds"]

#: Longest range reported, m; also the value while no card has been seen.
MAX_RANGE = 10.0
#: Longest time since the card was last seen that is reported, s.
MAX_UNSEEN = 5.0


@dataclass(frozen=True)
class Feature:
    """One entry of a feature vector: name, unit, bounds and meaning."""

    name: str
    unit: str
    low: float
    high: float
    description: str


#: Features of the tag card the robot attends to, then of the robot itself, in order.
TAG_FEATURES = (
    Feature("card_seen", "1", 0.0, 1.0, "1 if the tracker's primary track was detected within the tracker's gap time"),
    Feature("bearing", "rad", -math.pi / 2, math.pi / 2,
            "azimuth of the card in the camera, positive to the right (last known; 0 before any)"),
    Feature("elevation", "rad", -math.pi / 2, math.pi / 2, "elevation of the card, positive up (last known)"),
    Feature("range", "m", 0.0, MAX_RANGE, f"range from the disc's imaged size, clipped to {MAX_RANGE:g} (last known)"),
    Feature("radius", "1", 0.0, 1.0, "imaged disc radius over the image height (last known)"),
    Feature("bits_vouched", "1", 0.0, 1.0, "fused bits vouched for over the payload bits (last known)"),
    Feature("fused_confidence", "1", 0.0, 1.0, "least posterior probability among the fused bits; 0 with none"),
    Feature("time_unseen", "s", 0.0, MAX_UNSEEN, f"time since the card was last detected, clipped to {MAX_UNSEEN:g}"),
    Feature("depth", "m", 0.0, 200.0, "depth below the surface"),
    Feature("roll", "rad", -math.pi, math.pi, "roll"),
    Feature("pitch", "rad", -math.pi / 2, math.pi / 2, "pitch"),
    Feature("heading", "rad", -math.pi, math.pi, "compass heading (yaw), counter-clockwise from +x"),
    Feature("surge_velocity", "m/s", -5.0, 5.0, "body-frame velocity, x forward"),
    Feature("sway_velocity", "m/s", -5.0, 5.0, "body-frame velocity, y left"),
    Feature("heave_velocity", "m/s", -5.0, 5.0, "body-frame velocity, z up"),
    Feature("roll_rate", "rad/s", -10.0, 10.0, "body-frame angular velocity about x"),
    Feature("pitch_rate", "rad/s", -10.0, 10.0, "body-frame angular velocity about y"),
    Feature("yaw_rate", "rad/s", -10.0, 10.0, "body-frame angular velocity about z, positive turning left"),
)


def feature_bounds(features) -> tuple[np.ndarray, np.ndarray]:
    """``(low, high)`` float32 arrays of a feature layout."""
    return (np.array([f.low for f in features], np.float32), np.array([f.high for f in features], np.float32))


@dataclass(frozen=True)
class SensedFrame:
    """What one control step's camera frame and tracker gave.

    Attributes
    ----------
    image : (H, W, 3) uint8
        The robot's camera frame after the water model.
    features : (len(TAG_FEATURES),) float32
        The feature vector, inside the bounds of :data:`TAG_FEATURES`.
    primary : Track or None
        The tracker's primary track after this frame.
    accepted : tuple of AcceptedValue
        Values the tracker accepted in this frame.
    n_detections : int
        Detections in the frame.
    tracks : tuple of Track
        Every live track after this frame.
    robot : RobotState or None
        The robot's state at the frame's time, which the features were built from (the
        environments score the step with it rather than asking the world again).
    """

    image: np.ndarray
    features: np.ndarray
    primary: object
    accepted: tuple
    n_detections: int
    tracks: tuple = ()
    robot: object = None


class RobotSenses:
    """Camera → detector → tracker, plus navigation state, for one world.

    Parameters
    ----------
    world : UnderwaterWorld
        The world whose robot camera is read (rendered lazily, in the calling thread).
    detector : TagDetector, keyword-only
        Shared detector (stateless between frames).
    tracker_config : TrackerConfig or None, keyword-only
        Options of the tracker; ``None``: defaults.
    """

    def __init__(self, world, *, detector, tracker_config=None) -> None:
        from hri_sim.perception import TagTracker, TrackerConfig  # noqa: PLC0415

        self.world = world
        self.detector = detector
        cfg = world.config
        self.tracker = TagTracker(detector.family, card_diameter=cfg.card_diameter,
                                  intrinsics=world.camera_intrinsics("robot"),
                                  config=tracker_config if tracker_config is not None else TrackerConfig())
        self._height = float(cfg.camera_height)
        self._bits = detector.family.payload_bits
        self._last_primary = None
        self._last_seen: float | None = None

    def reset(self) -> None:
        """Forget every track (a new episode; the world's clock restarts)."""
        self.tracker.reset()
        self._last_primary = None
        self._last_seen = None

    def sense(self) -> SensedFrame:
        """Render, detect and track one frame at the world's current time."""
        world = self.world
        image = world.render("robot")
        detections = self.detector.detect(image)
        t = world.time
        frame = self.tracker.update(t, detections)
        primary = frame.primary
        if primary is not None:
            self._last_primary = primary
            if primary.detected:
                self._last_seen = t
        state = world.robot_state()
        return SensedFrame(image=image, features=self._features(t, primary, state), primary=primary,
                           accepted=frame.accepted, n_detections=len(detections), tracks=frame.tracks,
                           robot=state)

    def _features(self, t: float, primary, s) -> np.ndarray:
        f = np.zeros(len(TAG_FEATURES), np.float64)
        known = self._last_primary
        f[0] = 1.0 if primary is not None else 0.0
        if known is not None:
            f[1] = known.bearing
            f[2] = known.elevation
            f[3] = known.range_m
            f[4] = known.radius / self._height
            f[5] = known.n_vouched / self._bits
            f[6] = min(known.fused_confidence) if known.fused_confidence else 0.0
        else:
            f[3] = MAX_RANGE
        f[7] = MAX_UNSEEN if self._last_seen is None else t - self._last_seen
        f[8] = s.depth
        f[9:12] = s.rpy
        f[12:15] = s.velocity_body
        f[15:18] = s.angular_velocity_body
        low, high = _BOUNDS
        return np.clip(f, low, high).astype(np.float32)  # clipped first: a far range fits a float32


_BOUNDS = feature_bounds(TAG_FEATURES)
