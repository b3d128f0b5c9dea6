"""Pelvis counter-rotation against the upper body's angular momentum (walking only).

Fast arm motion carries angular momentum. With the pelvis held level the feet have to take it up as a moment
on the floor, which moves the centre of pressure by ``L' / (m g)``; on one narrow sole there is little room
for that, and the pelvis ends up rolling over the stance ankle (the full-range arm falls of
``benchmarks/g1_walking.py``). Instead the leg IK's pelvis roll and pitch targets turn against the
momentum, so the pelvis and legs carry the opposite momentum themselves, and leak back to level with a
time constant, which spreads the moment the floor has to supply over a longer time:

``theta' = k [-I^-1 L]_(roll, pitch) - theta / tau``

``L`` is the centroidal angular momentum of the upper-body joints' motion alone (the IK's upper body, so the
arm targets the worker reads), ``I`` the locked composite inertia of the robot about its CoM, ``k`` the gain
(``counter_rotation_gain``) and ``tau`` the leak (``counter_rotation_time``). The yaw axis is left alone: the
floor's friction takes yaw moments on one sole well (measured: a yaw term alone changed nothing, added to roll
and pitch it did worse). ``k`` = 2 measured best (falls of 60 episodes: 1 -> 14, 2 -> 6, 3 -> 11; see the
config); a gain above 1 fits the IK turning only the pelvis and the upper body on the legs, a smaller inertia
than the whole locked robot's.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from trajbooster.core.rotations import to_heading_frame


def counter_rotation_rate(momentum: np.ndarray, inertia: np.ndarray, heading: np.ndarray,
                          gain: float) -> np.ndarray:
    """``(N, 3)`` counter-rotation rate (heading-frame roll, pitch, 0; rad/s).

    Args:
        momentum: ``(N, 3)`` upper-body angular momentum about the CoM, world axes (Nms).
        inertia: ``(N, 3, 3)`` locked inertia of the robot about its CoM, world axes (kg m^2).
        heading: ``(N,)`` heading yaw (rad).
        gain: ``k`` above.
    """
    omega = -gain * np.linalg.solve(inertia, momentum[..., None])[..., 0]                 # world axes
    rate = np.zeros_like(omega)
    rate[:, :2] = to_heading_frame(omega[:, :2], heading)   # roll and pitch; yaw stays 0
    return rate


def tilted(heading_rot: np.ndarray, tilt: np.ndarray) -> np.ndarray:
    """``(N, 3, 3)`` pelvis orientation targets: the heading rotations turned by ``tilt`` ``(N, 3)`` (a rotation
    vector in the heading frame, rad)."""
    return heading_rot @ Rotation.from_rotvec(tilt).as_matrix()
