"""Checks for :class:`~trajbooster.core.interfaces.Kinematics` components."""

from __future__ import annotations

import numpy as np

from trajbooster.core.types import JointTrajectory
from trajbooster.testing.base import check, ensure, ensure_close, ensure_identical
from trajbooster.testing.checks_ee import EXTRA_JOINT, ensure_joint_names
from trajbooster.testing.validation import QUAT_NORM_TOL

FRAMES = 5


def _poses(kin, joints: JointTrajectory) -> tuple[np.ndarray, np.ndarray]:
    out = kin.ee_poses(joints)
    ensure(isinstance(out, tuple) and len(out) == 2, "ee_poses must return (positions, quaternions)")
    pos, quat = (np.asarray(a) for a in out)
    t = joints.positions.shape[0]
    ensure(pos.shape == (t, 2, 3), f"positions are {pos.shape}, expected {(t, 2, 3)}")
    ensure(quat.shape == (t, 2, 4), f"quaternions are {quat.shape}, expected {(t, 2, 4)}")
    ensure(np.all(np.isfinite(pos)) and np.all(np.isfinite(quat)), "ee_poses returned non-finite values")
    dev = float(np.max(np.abs(np.linalg.norm(quat, axis=-1) - 1.0)))
    ensure(dev <= QUAT_NORM_TOL, f"quaternions are not unit (| |q| - 1 | up to {dev:.3g}; wxyz expected)")
    return pos, quat


def _random_config(kin, seed: int = 0) -> JointTrajectory:
    names = tuple(kin.joint_names)
    rng = np.random.default_rng(seed)
    return JointTrajectory(names, rng.uniform(-0.3, 0.3, (FRAMES, len(names))))


@check("kinematics")
def check_kinematics_joint_names(kin) -> None:
    """``joint_names`` are unique, non-empty strings."""
    ensure_joint_names(kin.joint_names)


@check("kinematics")
def check_kinematics_zero_pose(kin) -> None:
    """``ee_poses`` at all-zero joints gives finite ``(T, 2, 3)`` positions and unit ``(T, 2, 4)`` quaternions."""
    names = tuple(kin.joint_names)
    _poses(kin, JointTrajectory(names, np.zeros((FRAMES, len(names)))))


def _raw(kin, joints: JointTrajectory) -> tuple[np.ndarray, np.ndarray]:
    pos, quat = kin.ee_poses(joints)
    return np.asarray(pos), np.asarray(quat)


@check("kinematics")
def check_kinematics_deterministic(kin) -> None:
    """The same joints give identical poses twice."""
    joints = _random_config(kin)
    (p1, q1), (p2, q2) = _raw(kin, joints), _raw(kin, joints)
    ensure_identical(p1, p2, "positions of two calls")
    ensure_identical(q1, q2, "quaternions of two calls")


@check("kinematics")
def check_kinematics_by_name(kin) -> None:
    """Joints are matched by name: another column order plus an unknown joint give the same poses."""
    joints = _random_config(kin)
    names = (EXTRA_JOINT,) + tuple(reversed(joints.names))
    cols = np.concatenate([np.full((FRAMES, 1), 0.7), joints.positions[:, ::-1]], axis=1)
    (p0, q0), (p1, q1) = _raw(kin, joints), _raw(kin, joints)
    if not (np.array_equal(p0, p1) and np.array_equal(q0, q1)):
        return  # nondeterminism is check_kinematics_deterministic's finding
    p2, q2 = _raw(kin, JointTrajectory(names, cols))
    ensure_close(p2, p1, "positions from shuffled joints", atol=1e-9)
    ensure_close(q2, q1, "quaternions from shuffled joints", atol=1e-9)
