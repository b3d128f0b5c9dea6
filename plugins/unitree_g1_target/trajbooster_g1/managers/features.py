"""Observation features of the learned manager (one vector per environment and manager step).

All poses are expressed in the pelvis *heading* frame (yaw of the pelvis; x forward on the floor, z up):
positions as heading-frame offsets from the pelvis in x, y and the absolute height z above the floor;
orientations as the first two columns of the rotation matrix (6 numbers, continuous).

Layout of one feature vector (``D = 18 (1 + F) + 18 + 10 + 4 H``):

* wrist targets now and ``future_s`` ahead (``1 + F`` times x 2 hands x (3 + 6));
* achieved wrist poses now (2 x 9);
* body: pelvis height, projected gravity (3), pelvis velocity in the heading frame (3), angular velocity (3);
* the last ``H`` commands ``[vx, vy, vyaw, h]`` (oldest first).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from trajbooster.core.rotations import quat_to_matrix, to_heading_frame
from trajbooster_g1.managers.base import heading
from trajbooster_g1.retarget.reference import Reference
from trajbooster_g1.sim.observation import Observation


def feature_dim(num_future: int, history: int) -> int:
    """Length of a feature vector."""
    return 18 * (1 + num_future) + 18 + 10 + 4 * history


def pose_features(pos: np.ndarray, quat: np.ndarray, base_pos: np.ndarray, yaw: np.ndarray) -> np.ndarray:
    """``(N, 2, 3)``, ``(N, 2, 4)`` world wrist poses -> ``(N, 18)`` heading-frame features."""
    xy = to_heading_frame(pos[..., :2] - base_pos[:, None, :2], yaw[:, None])
    rot = quat_to_matrix(quat)  # (N, 2, 3, 3) world
    c, s = np.cos(yaw)[:, None, None, None], np.sin(yaw)[:, None, None, None]
    rz_t = np.concatenate([np.concatenate([c, s, 0 * c], -1), np.concatenate([-s, c, 0 * c], -1),
                           np.concatenate([0 * c, 0 * c, 1 + 0 * c], -1)], -2)  # R_z(yaw)^T
    local = rz_t @ rot
    six = np.concatenate([local[..., :, 0], local[..., :, 1]], -1)  # (N, 2, 6)
    return np.concatenate([xy, pos[..., 2:3], six], -1).reshape(pos.shape[0], 18)


def manager_features(obs: Observation, refs: Sequence[Reference], step: np.ndarray, future_steps: Sequence[int],
                     history: np.ndarray) -> np.ndarray:
    """``(N, D)`` features.

    Args:
        obs: Batched observation.
        refs: One reference per environment.
        step: ``(N,)`` current control step of each environment.
        future_steps: Look-ahead offsets in control steps.
        history: ``(N, H, 4)`` last commands, oldest first.
    """
    n = obs.num_envs
    yaw = heading(obs.base_quat)
    parts = []
    for off in (0, *future_steps):
        pos = np.empty((n, 2, 3))
        quat = np.empty((n, 2, 4))
        for i, r in enumerate(refs):
            pos[i], quat[i] = r.at(int(step[i]) + off)
        parts.append(pose_features(pos, quat, obs.base_pos, yaw))
    parts.append(pose_features(obs.ee_pos, obs.ee_quat, obs.base_pos, yaw))
    vel = to_heading_frame(obs.base_lin_vel[:, :2], yaw)
    parts.append(np.concatenate([obs.base_pos[:, 2:3], obs.projected_gravity, vel, obs.base_lin_vel[:, 2:3],
                                 obs.base_ang_vel], 1))
    parts.append(history.reshape(n, -1))
    return np.concatenate(parts, 1)
