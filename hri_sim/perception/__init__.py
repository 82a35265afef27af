"""Perception: per-frame tag detections to tracks, fused bits and accepted tag values.

>>> from hri_sim.perception import TagTracker, TrackerConfig, Track, AcceptedValue, range_bearing
>>> tracker = TagTracker(intrinsics=(500.0, 500.0, 320.0, 240.0))
>>> frame = tracker.update(0.0, [])
>>> frame.tracks, frame.accepted, frame.primary
((), (), None)

Stages: :mod:`~hri_sim.perception.geometry` (range and bearing of a card from its image),
:mod:`~hri_sim.perception.pose` (a card's 3-D position and facing from its imaged disc),
:mod:`~hri_sim.perception.fusion` (bit evidence across frames) and
:mod:`~hri_sim.perception.tracker` (association, Kalman filter, acceptance).
"""
from hri_sim.perception.fusion import BitFusion, FusionConfig, frame_evidence
from hri_sim.perception.geometry import RangeBearing, intrinsics_from_fovy, range_bearing
from hri_sim.perception.pose import PoseEstimate, TagPose, estimate_pose
from hri_sim.perception.tracker import AcceptedValue, TagTracker, Track, TrackerConfig, TrackerFrame

__all__ = [
    "AcceptedValue", "BitFusion", "FusionConfig", "PoseEstimate", "RangeBearing", "TagPose", "TagTracker",
    "Track", "TrackerConfig", "TrackerFrame", "estimate_pose", "frame_evidence", "intrinsics_from_fovy",
    "range_bearing",
]
