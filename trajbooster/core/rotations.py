"""Quaternion helpers in the framework's ``(w, x, y, z)`` convention, and the planar heading frame.

Thin wrappers over :class:`scipy.spatial.transform.Rotation` (which uses ``(x, y, z, w)``): the
conversion lives here so no other module has to remember it.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation


def xyzw_to_wxyz(q: np.ndarray) -> np.ndarray:
    """Reorder ``(..., 4)`` quaternions from ``(x, y, z, w)`` to ``(w, x, y, z)``."""
    q = np.asarray(q)
    return np.concatenate([q[..., 3:4], q[..., :3]], axis=-1)


def wxyz_to_xyzw(q: np.ndarray) -> np.ndarray:
    """Reorder ``(..., 4)`` quaternions from ``(w, x, y, z)`` to ``(x, y, z, w)``."""
    q = np.asarray(q)
    return np.concatenate([q[..., 1:4], q[..., 0:1]], axis=-1)


def to_rotation(q_wxyz: np.ndarray) -> Rotation:
    """A scipy ``Rotation`` from ``(..., 4)`` wxyz quaternions (flattened to a stack)."""
    return Rotation.from_quat(wxyz_to_xyzw(np.asarray(q_wxyz, dtype=float).reshape(-1, 4)))


def from_rotation(r: Rotation) -> np.ndarray:
    """``(N, 4)`` wxyz quaternions with non-negative w (canonical sign)."""
    q = xyzw_to_wxyz(np.atleast_2d(r.as_quat()))
    return q * np.where(q[:, :1] < 0, -1.0, 1.0)


def quat_to_matrix(q_wxyz: np.ndarray) -> np.ndarray:
    """``(..., 4)`` wxyz -> ``(..., 3, 3)`` rotation matrices."""
    q = np.asarray(q_wxyz, dtype=float)
    return to_rotation(q).as_matrix().reshape(q.shape[:-1] + (3, 3))


def matrix_to_quat(m: np.ndarray) -> np.ndarray:
    """``(..., 3, 3)`` -> ``(..., 4)`` wxyz with non-negative w."""
    m = np.asarray(m, dtype=float)
    return from_rotation(Rotation.from_matrix(m.reshape(-1, 3, 3))).reshape(m.shape[:-2] + (4,))


def matrix_to_rotvec(rot: np.ndarray) -> np.ndarray:
    """Rotation vectors (axis * angle, the matrix logarithm) of ``(..., 3, 3)`` rotation matrices.

    Written out for speed in control loops: scipy's ``Rotation.from_matrix`` costs ~40 us per call on a
    small batch (it orthonormalises first). Angle and axis come from the trace and the skew part; the rare
    rows near a half turn, where the skew part vanishes, go through scipy.
    """
    w = 0.5 * np.stack([rot[..., 2, 1] - rot[..., 1, 2], rot[..., 0, 2] - rot[..., 2, 0],
                        rot[..., 1, 0] - rot[..., 0, 1]], axis=-1)
    cos = 0.5 * (rot[..., 0, 0] + rot[..., 1, 1] + rot[..., 2, 2] - 1.0)
    sin = np.linalg.norm(w, axis=-1)
    angle = np.arctan2(sin, cos)
    scale = np.where(sin > 1e-9, angle / np.maximum(sin, 1e-300), 1.0)  # small angles: log R ~ vee(R - R^T)/2
    out = w * scale[..., None]
    near_pi = (cos < 0) & (sin < 1e-3)
    if near_pi.any():
        out[near_pi] = Rotation.from_matrix(rot[near_pi]).as_rotvec()
    return out


def quat_multiply(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product ``a * b`` of ``(..., 4)`` wxyz quaternions."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    aw, ax, ay, az = a[..., 0], a[..., 1], a[..., 2], a[..., 3]
    bw, bx, by, bz = b[..., 0], b[..., 1], b[..., 2], b[..., 3]
    out = np.empty(np.broadcast_shapes(a.shape, b.shape))   # the components broadcast by themselves
    out[..., 0] = aw * bw - ax * bx - ay * by - az * bz
    out[..., 1] = aw * bx + ax * bw + ay * bz - az * by
    out[..., 2] = aw * by - ax * bz + ay * bw + az * bx
    out[..., 3] = aw * bz + ax * by - ay * bx + az * bw
    return out


def quat_angle_error(q: np.ndarray, q_ref: np.ndarray) -> np.ndarray:
    """Rotation angle between quaternions, ``2 * acos(|<q, q_ref>|)`` in radians, shape ``(...)``."""
    dot = np.abs(np.sum(np.asarray(q, float) * np.asarray(q_ref, float), axis=-1))
    return 2.0 * np.arccos(np.clip(dot, 0.0, 1.0))


def slerp(times: np.ndarray, quats_wxyz: np.ndarray, new_times: np.ndarray) -> np.ndarray:
    """Spherical-linear resampling of a ``(T, 4)`` wxyz track at ``new_times`` (clamped to the range).

    The same interpolation as :class:`scipy.spatial.transform.Slerp` (the shortest rotation between
    neighbouring samples, at constant angular rate), written out on quaternions: scipy's version composes
    rotation objects twice per call and cost ~2 ms for a track of a thousand samples, several times the rest
    of resampling an episode. Output: ``(M, 4)`` unit wxyz with non-negative w.
    """
    t = np.asarray(times, float)
    q = np.asarray(quats_wxyz, float).reshape(-1, 4)
    if t.ndim != 1 or len(t) < 2 or len(q) != len(t):
        raise ValueError(f"slerp needs at least 2 times and one quaternion per time, got {t.shape} times and "
                         f"{np.shape(quats_wxyz)} quaternions")
    if not np.all(np.diff(t) > 0):
        raise ValueError("slerp times must be strictly increasing")
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    x = np.clip(np.asarray(new_times, float).reshape(-1), t[0], t[-1])
    i = np.clip(np.searchsorted(t, x, side="right") - 1, 0, len(t) - 2)
    u = ((x - t[i]) / (t[i + 1] - t[i]))[:, None]
    a, b = q[i], q[i + 1]
    dot = np.einsum("ij,ij->i", a, b)[:, None]
    b = np.where(dot < 0, -b, b)                      # q and -q are one rotation: take the shorter way
    theta = np.arccos(np.clip(np.abs(dot), 0.0, 1.0))
    sin = np.sin(theta)
    near = sin < 1e-9                                  # (nearly) equal neighbours: the chord is the arc
    safe = np.where(near, 1.0, sin)
    out = (np.where(near, 1.0 - u, np.sin((1.0 - u) * theta) / safe) * a
           + np.where(near, u, np.sin(u * theta) / safe) * b)
    out /= np.linalg.norm(out, axis=-1, keepdims=True)
    return out * np.where(out[:, :1] < 0, -1.0, 1.0)


def normalize(q: np.ndarray) -> np.ndarray:
    """Unit-normalise ``(..., 4)`` quaternions."""
    q = np.asarray(q, float)
    return q / np.linalg.norm(q, axis=-1, keepdims=True)


def to_heading_frame(vec_xy: np.ndarray, yaw: np.ndarray) -> np.ndarray:
    """Rotate world ``(..., 2)`` vectors into the heading frame of ``(...)`` yaw angles (rad)."""
    c, s = np.cos(yaw), np.sin(yaw)
    x, y = vec_xy[..., 0], vec_xy[..., 1]
    return np.stack([c * x + s * y, -s * x + c * y], -1)
