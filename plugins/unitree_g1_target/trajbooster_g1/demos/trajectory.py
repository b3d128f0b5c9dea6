"""Minimum-jerk keyframe trajectories of one wrist (position, orientation, hand closure).

Between consecutive keyframes the wrist moves on the minimum-jerk profile
``s(tau) = 10 tau^3 - 15 tau^4 + 6 tau^5`` (``tau`` in [0, 1] over the segment): positions and closure are
interpolated linearly in ``s`` and orientations by slerp in ``s``. Velocity and acceleration are zero at every
keyframe, so the whole trajectory is C2-smooth (jerk is bounded, not continuous).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from trajbooster.core.rotations import from_rotation, to_rotation


@dataclass(frozen=True)
class Key:
    """A wrist keyframe.

    Attributes:
        t: Time (s).
        pos: ``(3,)`` wrist (``*_ee`` site) position in the workspace frame (m).
        quat: ``(4,)`` wrist orientation, wxyz, workspace frame.
        closure: Hand closure in [0, 1] (0 open).
    """

    t: float
    pos: tuple[float, float, float]
    quat: tuple[float, float, float, float]
    closure: float


def min_jerk(tau: np.ndarray) -> np.ndarray:
    """Minimum-jerk progress ``s(tau)`` for ``tau`` clipped to [0, 1]."""
    tau = np.clip(tau, 0.0, 1.0)
    return tau ** 3 * (10.0 - 15.0 * tau + 6.0 * tau ** 2)


def _slerp_pair(q0: np.ndarray, q1: np.ndarray, s: np.ndarray) -> np.ndarray:
    if np.dot(q0, q1) < 0:
        q1 = -q1
    rel = (to_rotation(q0).inv() * to_rotation(q1)).as_rotvec()[0]
    r = to_rotation(q0) * Rotation.from_rotvec(np.outer(s, rel))
    return from_rotation(r)


def sample(keys: Sequence[Key], times: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Evaluate a keyframe trajectory.

    Args:
        keys: Keyframes with strictly increasing times.
        times: ``(T,)`` sample times (s); before the first / after the last key the end keys hold.

    Returns:
        ``(T, 3)`` positions (m), ``(T, 4)`` unit wxyz quaternions, ``(T,)`` closure.

    Raises:
        ValueError: fewer than one key or key times not increasing.
    """
    if not keys:
        raise ValueError("a trajectory needs at least one keyframe")
    kt = np.array([k.t for k in keys])
    if np.any(np.diff(kt) <= 0):
        raise ValueError(f"keyframe times must increase, got {kt.tolist()}")
    times = np.asarray(times, float)
    pos = np.empty((times.size, 3))
    quat = np.empty((times.size, 4))
    clo = np.empty(times.size)
    seg = np.clip(np.searchsorted(kt, times, side="right") - 1, 0, max(len(keys) - 2, 0))
    for i in np.unique(seg):
        m = seg == i
        a = keys[i]
        b = keys[min(i + 1, len(keys) - 1)]
        span = max(b.t - a.t, 1e-9)
        s = min_jerk((times[m] - a.t) / span) if b is not a else np.zeros(int(m.sum()))
        pa, pb = np.asarray(a.pos, float), np.asarray(b.pos, float)
        pos[m] = pa + s[:, None] * (pb - pa)
        quat[m] = _slerp_pair(np.asarray(a.quat, float), np.asarray(b.quat, float), s)
        clo[m] = a.closure + s * (b.closure - a.closure)
    return pos, quat, clo
