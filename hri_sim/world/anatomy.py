"""The diver's body as ``assets/diver.xml`` builds it, read from the file without MuJoCo.

The script (:mod:`hri_sim.world.diver`) poses the arms and legs with these lengths, and the
configuration (:mod:`hri_sim.world.config`) checks with them what the arm can reach and where
the body lies, so that a scenario file is validated anywhere. All positions are in the torso's
frame (x forward, y left, z up, origin at the torso's centre), metres.
"""
from __future__ import annotations

import functools
import math
import xml.etree.ElementTree as ET
from importlib import resources

import numpy as np

__all__ = ["ARM_REACH", "FOREARM", "GRIP_Y", "GRIP_Z", "HEAD_CENTRE", "HEAD_RADIUS", "HEAD_TOP", "KICK_HIP_DEG",
           "KICK_KNEE_DEG", "SHOULDER_L", "SHOULDER_R", "TORSO_AXIS", "TORSO_RADIUS", "UPPER_ARM",
           "card_body_clearance", "card_frame", "grip_point", "kick_angles", "lowest_point", "rot_x", "rot_y",
           "rot_z"]


def _floats(text: str) -> np.ndarray:
    return np.array([float(v) for v in text.split()])


def _read():
    root = ET.fromstring(resources.files("hri_sim.assets").joinpath("diver.xml").read_text(encoding="utf-8"))

    def body(name):
        return root.find(f".//body[@name='{name}']")

    def geom(name):
        return root.find(f".//geom[@name='{name}']")

    torso = _floats(geom("torso").get("fromto"))
    shin = body("shin_r")
    fin = geom("fin_r")
    return {
        "shoulder_r": _floats(body("upper_arm_r").get("pos")),
        "shoulder_l": _floats(body("upper_arm_l").get("pos")),
        "upper_arm": float(np.linalg.norm(_floats(body("forearm_r").get("pos")))),
        "forearm": float(np.linalg.norm(_floats(body("hand_r").get("pos")))),
        "torso_axis": (torso[:3], torso[3:]),
        "torso_radius": float(geom("torso").get("size").split()[0]),
        "head_centre": _floats(body("head").get("pos")),
        "head_radius": float(geom("head").get("size").split()[0]),
        "hip": _floats(body("thigh_r").get("pos")),
        "thigh": float(np.linalg.norm(_floats(shin.get("pos")))),
        "fin_pos": _floats(fin.get("pos")),
        "fin_half": _floats(fin.get("size")),
    }


_GEOMETRY = _read()
#: Right and left shoulder joints (the upper arms' origins).
SHOULDER_R = _GEOMETRY["shoulder_r"]
SHOULDER_L = _GEOMETRY["shoulder_l"]
#: Shoulder to elbow and elbow to wrist, m.
UPPER_ARM = _GEOMETRY["upper_arm"]
FOREARM = _GEOMETRY["forearm"]
#: Farthest the wrist gets from the shoulder (the arm straight), m.
ARM_REACH = UPPER_ARM + FOREARM
#: The torso capsule: the end points of its axis and its radius.
TORSO_AXIS = _GEOMETRY["torso_axis"]
TORSO_RADIUS = _GEOMETRY["torso_radius"]
#: The head sphere, and the top of the head above the torso's centre, m.
HEAD_CENTRE = _GEOMETRY["head_centre"]
HEAD_RADIUS = _GEOMETRY["head_radius"]
HEAD_TOP = float(HEAD_CENTRE[2] + HEAD_RADIUS)

#: The flutter kick: hip swing amplitude, degrees, and the knee's mean bend and amplitude, degrees.
KICK_HIP_DEG = 18.0
KICK_KNEE_DEG = (12.0, 10.0)


def kick_angles(w: float) -> tuple[float, float, float, float]:
    """Hip and knee angles (rad) of the right and left legs at kick phase ``w`` (rad):
    ``(hip_r, knee_r, hip_l, knee_l)``."""
    hip = math.radians(KICK_HIP_DEG) * math.sin(w)
    mean, amp = (math.radians(a) for a in KICK_KNEE_DEG)
    return hip, mean + amp * math.sin(w - 0.8), -hip, mean + amp * math.sin(w + math.pi - 0.8)


def _fin_low(hip: float, knee: float) -> float:
    """Lowest z of a leg's fin (its box's lowest corner) with the hip and knee at these angles.
    Both hinges turn about the torso's y axis, so the leg moves in the x-z plane; a rotation by
    ``a`` about y takes (x, z) to (x cos a + z sin a, -x sin a + z cos a)."""
    _, _, hz = _GEOMETRY["hip"]
    px, _, pz = _GEOMETRY["fin_pos"]
    ex, _, ez = _GEOMETRY["fin_half"]
    low = math.inf
    for cx in (px - ex, px + ex):
        for cz in (pz - ez, pz + ez):
            # corner in the thigh frame: the knee's rotation, then the shin's offset down the thigh
            kz = -cx * math.sin(knee) + cz * math.cos(knee) - _GEOMETRY["thigh"]
            kx = cx * math.cos(knee) + cz * math.sin(knee)
            low = min(low, hz - kx * math.sin(hip) + kz * math.cos(hip))
    return low


def lowest_point(kick_hz: float) -> float:
    """Lowest z the diver's body reaches (the fins), m, relative to the torso's centre: over the
    whole kick cycle when the diver kicks (``kick_hz > 0``), in the still pose otherwise."""
    return _lowest_point(kick_hz > 0)


@functools.cache
def _lowest_point(kicking: bool) -> float:
    # Found once each way: the sweep over the kick cycle takes milliseconds, and every world's
    # configuration (every environment's reset) asks it for the diver and each show.
    phases = np.linspace(0.0, 2 * math.pi, 361) if kicking else (0.0,)
    low = math.inf
    for w in phases:
        hip_r, knee_r, hip_l, knee_l = kick_angles(float(w))
        low = min(low, _fin_low(hip_r, knee_r), _fin_low(hip_l, knee_l))
    return low


# ---------------------------------------------------------------------------- the held card
def rot_z(yaw: float) -> np.ndarray:
    """Rotation matrix about z by ``yaw`` radians."""
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def rot_x(a: float) -> np.ndarray:
    """Rotation matrix about x by ``a`` radians."""
    c, s = math.cos(a), math.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def rot_y(a: float) -> np.ndarray:
    """Rotation matrix about y by ``a`` radians."""
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


# Where the right wrist sits behind the card, card frame (x right, y up, z out of the face): low
# on the back by this share of the card's half-width, this far (m) behind the face, so that the
# hand lies flat against the card's back (7 mm behind the face), hidden behind it. With the
# default offset the glove's nearest surface is 11 mm behind the face (21 mm at 0.11 m).
GRIP_Y = -0.45
GRIP_Z = -0.10


def card_frame(turn_deg: float, tilt_deg: float) -> np.ndarray:
    """The held card's frame in the torso's frame (columns: card x right, y up, z face normal):
    face normal along the torso's +x, up along +z, turned by ``turn_deg`` about the torso's z and
    tipped by ``tilt_deg`` about the card's own x (top edge away from the viewer)."""
    base = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])  # columns: y_d, z_d, x_d
    return rot_z(math.radians(turn_deg)) @ base @ rot_x(-math.radians(tilt_deg))


def grip_point(offset, turn_deg: float, tilt_deg: float, card_half_width: float) -> np.ndarray:
    """Where the right wrist holds a card whose face centre is at ``offset`` (torso frame), m."""
    r = card_frame(turn_deg, tilt_deg)
    return np.asarray(offset, float) + r @ np.array([0.0, GRIP_Y * card_half_width, GRIP_Z])


def _disc_distance(p: np.ndarray, centre: np.ndarray, normal: np.ndarray, radius: float) -> float:
    """Distance from the point ``p`` to the flat disc of ``radius`` at ``centre`` facing ``normal``."""
    d = p - centre
    h = float(d @ normal)
    in_plane = d - h * normal
    r = float(np.linalg.norm(in_plane))
    return math.hypot(h, max(r - radius, 0.0))


def card_body_clearance(offset, turn_deg: float, tilt_deg: float, card_half_width: float) -> float:
    """Least distance, m, from a held card's disc to the torso's and the head's surfaces (negative:
    the card cuts into the body)."""
    centre = np.asarray(offset, float)
    normal = card_frame(turn_deg, tilt_deg)[:, 2]
    a, b = TORSO_AXIS
    torso = min(_disc_distance(a + s * (b - a), centre, normal, card_half_width)
                for s in np.linspace(0.0, 1.0, 85)) - TORSO_RADIUS
    head = _disc_distance(HEAD_CENTRE, centre, normal, card_half_width) - HEAD_RADIUS
    return min(torso, head)
