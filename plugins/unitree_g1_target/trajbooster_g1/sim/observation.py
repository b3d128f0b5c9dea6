"""The batched observation of :class:`~trajbooster_g1.sim.vec_env.VecSim`."""

from __future__ import annotations

import functools
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Observation:
    """State of N environments after a control step. Frames: world = MuJoCo world (z up); pelvis = the
    pelvis body frame (the IMU frame has the same orientation).

    Attributes:
        time: ``(N,)`` simulated time since reset (s).
        base_pos: ``(N, 3)`` pelvis position in the world (m).
        base_quat: ``(N, 4)`` pelvis orientation in the world, wxyz.
        base_lin_vel: ``(N, 3)`` pelvis linear velocity in the world frame (m/s).
        base_ang_vel: ``(N, 3)`` pelvis angular velocity in the pelvis frame (rad/s).
        gyro: ``(N, 3)`` IMU gyro reading (pelvis frame, rad/s; equals ``base_ang_vel``).
        projected_gravity: ``(N, 3)`` unit gravity direction in the pelvis frame ((0, 0, -1) upright).
        joint_names: Names of the joint columns (all 43 actuated joints, :data:`ALL_JOINTS` order).
        joint_pos: ``(N, J)`` joint positions (rad).
        joint_vel: ``(N, J)`` joint velocities (rad/s).
        ee_pos: ``(N, 2, 3)`` end-effector site positions in the world (m), hand axis [left, right].
        ee_quat: ``(N, 2, 4)`` end-effector site orientations in the world, wxyz.
        foot_pos: ``(N, 2, 3)`` sole-centre sites in the world (m), [left, right].
        foot_contact: ``(N, 2)`` bool, foot touching the floor.
        foot_force: ``(N, 2)`` normal contact force on each foot (N).
        torso_contact: ``(N,)`` bool, torso or pelvis touching the floor.
        com_pos: ``(N, 3)`` whole-body centre of mass in the world (m).
        com_vel: ``(N, 3)`` centre-of-mass velocity in the world (m/s).
        joint_target: ``(N, J)`` joint position targets in force during the last step (rad, the commands
            last sent; a reset sets them to the reset pose), or None where the source does not know them.
    """

    time: np.ndarray
    base_pos: np.ndarray
    base_quat: np.ndarray
    base_lin_vel: np.ndarray
    base_ang_vel: np.ndarray
    gyro: np.ndarray
    projected_gravity: np.ndarray
    joint_names: tuple[str, ...]
    joint_pos: np.ndarray
    joint_vel: np.ndarray
    ee_pos: np.ndarray
    ee_quat: np.ndarray
    foot_pos: np.ndarray
    foot_contact: np.ndarray
    foot_force: np.ndarray
    torso_contact: np.ndarray
    com_pos: np.ndarray
    com_vel: np.ndarray
    joint_target: np.ndarray | None = None

    @property
    def num_envs(self) -> int:
        """Number of environments ``N``."""
        return int(self.time.shape[0])

    def _cols(self, names: Sequence[str]) -> np.ndarray:
        return _columns(tuple(self.joint_names), tuple(names))

    def q(self, names: Sequence[str]) -> np.ndarray:
        """``(N, len(names))`` joint positions picked by name."""
        return self.joint_pos[:, self._cols(names)]

    def qd(self, names: Sequence[str]) -> np.ndarray:
        """``(N, len(names))`` joint velocities picked by name."""
        return self.joint_vel[:, self._cols(names)]


@functools.lru_cache(maxsize=256)
def _columns(joint_names: tuple[str, ...], names: tuple[str, ...]) -> np.ndarray:
    """Column indices of ``names`` among ``joint_names`` (cached: the same few lookups repeat every step)."""
    idx = []
    for n in names:
        try:
            idx.append(joint_names.index(n))
        except ValueError:
            raise KeyError(f"joint {n!r} not observed; joints are {list(joint_names)}") from None
    out = np.array(idx, dtype=np.int64)
    out.flags.writeable = False
    return out
