"""Closed-form inverse kinematics of the sample robot's 7-joint arms.

Each arm is a spherical shoulder (hinges z, y, x), an elbow hinge about y, and a spherical wrist
(hinges z, y, x); links lie along the local x axis. The flange is the wrist origin, the gripper's TCP
sits :data:`TCP_OFFSET` m along the wrist x axis. Given a flange pose, the elbow angle follows from
the shoulder-flange distance, the elbow is placed down and outwards on its swivel circle, and the
shoulder and wrist angles are the intrinsic z-y-x Euler angles of the resulting rotations, which is
how MuJoCo composes several hinges in one body.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

UPPER_ARM = 0.32
"""Shoulder -> elbow, m."""
FOREARM = 0.30
"""Elbow -> flange, m."""
TCP_OFFSET = 0.143
"""Wrist -> gripper TCP along the wrist x axis (the approach axis), m: the real AgiBot G1 gripper's grasp
centre (:data:`trajbooster_agibot.config.GRASP_CENTRE_M`). The files report the flange with the approach on
its z axis, as the real robot does: see :data:`FLANGE_AXES`."""
FLANGE_AXES = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
"""Reported flange axes in the wrist frame (columns): flange x = wrist y (the jaws open along it), flange
y = wrist z, flange z = wrist x (the approach axis). The file's flange rotation is ``R_wrist @ FLANGE_AXES``."""
SHOULDER_Y = 0.22
"""Lateral shoulder offset from the torso centre (left +, right -), m."""


def approach_rotation(pitch: np.ndarray, yaw: np.ndarray) -> np.ndarray:
    """``(T, 3, 3)`` gripper rotations ``Rz(yaw) Ry(pitch)``: x is the approach axis, fingers open along y."""
    return Rotation.from_euler("ZY", np.stack([yaw, pitch], axis=1)).as_matrix()


def solve(shoulder: np.ndarray, flange_pos: np.ndarray, flange_rot: np.ndarray, side: int) -> np.ndarray:
    """Joint angles reaching flange poses.

    Args:
        shoulder: ``(T, 3)`` shoulder centres in the base frame, m.
        flange_pos: ``(T, 3)`` flange positions, m.
        flange_rot: ``(T, 3, 3)`` flange rotations in the base frame.
        side: 0 left, 1 right (the elbow swings outwards).

    Returns:
        ``(T, 7)`` angles, rad: shoulder z, y, x; elbow; wrist z, y, x (unwrapped over time).

    Raises:
        ValueError: a pose out of reach.
    """
    d_vec = flange_pos - shoulder
    d = np.linalg.norm(d_vec, axis=1)
    l1, l2 = UPPER_ARM, FOREARM
    if (d > l1 + l2 - 1e-3).any() or (d < abs(l1 - l2) + 1e-3).any():
        i = int(np.argmax((d > l1 + l2 - 1e-3) | (d < abs(l1 - l2) + 1e-3)))
        raise ValueError(f"flange at {flange_pos[i]} out of reach of shoulder {shoulder[i]} (d = {d[i]:.3f} m)")
    cos_e = (d**2 - l1**2 - l2**2) / (2 * l1 * l2)
    elbow = np.arccos(np.clip(cos_e, -1.0, 1.0))
    # Local (shoulder-frame) geometry: elbow at l1*x, flange at v0.
    v0 = np.stack([l1 + l2 * np.cos(elbow), np.zeros_like(elbow), -l2 * np.sin(elbow)], axis=1)
    a = v0 / np.linalg.norm(v0, axis=1, keepdims=True)
    x = np.array([1.0, 0.0, 0.0])
    b = x[None] - (a @ x)[:, None] * a
    b /= np.linalg.norm(b, axis=1, keepdims=True)
    u = d_vec / d[:, None]
    g = np.array([0.0, 0.35 if side == 0 else -0.35, -1.0])
    w = g[None] - (u @ g)[:, None] * u
    w /= np.linalg.norm(w, axis=1, keepdims=True)
    basis_l = np.stack([a, b, np.cross(a, b)], axis=2)
    basis_w = np.stack([u, w, np.cross(u, w)], axis=2)
    r_sh = basis_w @ np.transpose(basis_l, (0, 2, 1))
    r_el = Rotation.from_euler("y", elbow[:, None]).as_matrix()
    r_wr = np.transpose(r_sh @ r_el, (0, 2, 1)) @ flange_rot
    q_sh = Rotation.from_matrix(r_sh).as_euler("ZYX")
    q_wr = Rotation.from_matrix(r_wr).as_euler("ZYX")
    q = np.concatenate([q_sh, elbow[:, None], q_wr], axis=1)
    return np.unwrap(q, axis=0)
