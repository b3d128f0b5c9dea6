"""Joint names, default pose and PD gains of the Unitree G1 (29 DoF) with Dex-3 hands.

Names are the URDF's. Every joint vector in this plugin travels with names from here; never rely on a
parser's joint order.
"""

from __future__ import annotations

import re

import numpy as np

SIDES = ("left", "right")

_LEG = ("hip_pitch", "hip_roll", "hip_yaw", "knee", "ankle_pitch", "ankle_roll")
_ARM = ("shoulder_pitch", "shoulder_roll", "shoulder_yaw", "elbow", "wrist_roll", "wrist_pitch", "wrist_yaw")
_HAND = ("thumb_0", "thumb_1", "thumb_2", "index_0", "index_1", "middle_0", "middle_1")

LEFT_LEG = tuple(f"left_{j}_joint" for j in _LEG)
RIGHT_LEG = tuple(f"right_{j}_joint" for j in _LEG)
LEG_JOINTS = LEFT_LEG + RIGHT_LEG
"""The 12 leg joints, Unitree motor order (left leg 0-5, right leg 6-11)."""

WAIST_JOINTS = ("waist_yaw_joint", "waist_roll_joint", "waist_pitch_joint")
"""Waist joints, motor order 12-14."""

LEFT_ARM = tuple(f"left_{j}_joint" for j in _ARM)
RIGHT_ARM = tuple(f"right_{j}_joint" for j in _ARM)
ARM_JOINTS = LEFT_ARM + RIGHT_ARM
"""The 14 arm joints, motor order 15-28 (left arm then right arm)."""

BODY_JOINTS = LEG_JOINTS + WAIST_JOINTS + ARM_JOINTS
"""The 29 body DoF in Unitree motor index order."""

LEFT_HAND = tuple(f"left_hand_{j}_joint" for j in _HAND)
RIGHT_HAND = tuple(f"right_hand_{j}_joint" for j in _HAND)
HAND_JOINTS = LEFT_HAND + RIGHT_HAND
"""The 14 Dex-3 joints: per hand thumb_0, thumb_1, thumb_2, index_0, index_1, middle_0, middle_1."""

ALL_JOINTS = BODY_JOINTS + HAND_JOINTS
"""All 43 actuated joints: body in motor order, then hands."""

HOMIE_JOINTS = LEG_JOINTS + ("waist_yaw_joint",) + LEFT_ARM + RIGHT_ARM
"""The 27-DoF order of HOMIE-style worker observations (waist roll/pitch locked)."""

EE_BODIES = ("left_wrist_yaw_link", "right_wrist_yaw_link")
"""Bodies the end-effector frames hang on (per-hand axis order)."""
EE_OFFSET = np.array([0.05, 0.0, 0.0])
"""End-effector frame offset from the wrist_yaw_link origin, in that link's frame (m)."""
EE_SITES = ("left_ee", "right_ee")
"""MuJoCo site / Pinocchio frame names of the end effectors."""

IMU_SITE = "imu"
IMU_OFFSET = np.array([0.04525, 0.0, -0.08339])
"""IMU position in the pelvis frame (m); the IMU has no rotation relative to the pelvis."""

FOOT_BODIES = ("left_ankle_roll_link", "right_ankle_roll_link")
TORSO_BODY = "torso_link"
PELVIS_BODY = "pelvis"

DEFAULT_ANGLES = {
    "left_hip_pitch_joint": -0.1, "right_hip_pitch_joint": -0.1,
    "left_knee_joint": 0.3, "right_knee_joint": 0.3,
    "left_ankle_pitch_joint": -0.2, "right_ankle_pitch_joint": -0.2,
}
"""Default standing angles (rad); joints not listed are 0."""

NOMINAL_PELVIS_HEIGHT = 0.7842
"""Pelvis height above the floor (m) in the default standing pose with the soles (z = -0.035 in the
ankle_roll_link frame) on the floor; a test checks it against the kinematics."""

# (regex on the joint name, kp [Nm/rad], kd [Nm s/rad]); first match wins.
_GAINS = (
    (r"_hip_", 150.0, 2.0),
    (r"_knee_", 300.0, 4.0),
    (r"_ankle_", 40.0, 2.0),
    (r"^waist_", 300.0, 5.0),
    (r"_(shoulder|elbow)_", 80.0, 3.0),
    (r"_wrist_", 40.0, 1.5),
    (r"_hand_", 1.5, 0.2),
)


def default_angle(name: str) -> float:
    """Default standing angle of joint ``name`` (rad)."""
    return DEFAULT_ANGLES.get(name, 0.0)


def default_pose(names: tuple[str, ...] | list[str]) -> np.ndarray:
    """``(len(names),)`` default standing angles for ``names``."""
    return np.array([default_angle(n) for n in names])


def pd_gains(name: str) -> tuple[float, float]:
    """``(kp, kd)`` of the real robot / reference sim for joint ``name``.

    Raises:
        KeyError: no gain rule matches the name.
    """
    for pattern, kp, kd in _GAINS:
        if re.search(pattern, name):
            return kp, kd
    raise KeyError(f"no PD gains known for joint {name!r}")


def side_of(name: str) -> int:
    """Per-hand axis index (0 left, 1 right) of a left_/right_ joint name."""
    if name.startswith("left_"):
        return 0
    if name.startswith("right_"):
        return 1
    raise ValueError(f"joint {name!r} has no side")
