"""Kinematics ``urdf_arms``: hand poses of a two-arm URDF robot from named joints (for workspace statistics of a
dataset of that robot, e.g. ``agibot_to_target``'s ``target_dataset``)."""

from __future__ import annotations

import numpy as np

from trajbooster.core.interfaces import Kinematics
from trajbooster.core.rotations import matrix_to_quat
from trajbooster.core.types import JointTrajectory
from trajbooster_urdf_arms.config import UrdfArmsConfig, UrdfArmsKinematicsConfig
from trajbooster_urdf_arms.model import build_arms


def _arms_config(config: UrdfArmsKinematicsConfig) -> UrdfArmsConfig:
    return UrdfArmsConfig(robot=config.robot, left=config.left, right=config.right, self_collision=False)


class UrdfArmsKinematics(Kinematics):
    """Forward kinematics of both hand frames in ``target_workspace`` (each arm's ``base`` placement); joints by
    their exported names (``joint_prefix`` + URDF name), joints not given at the start posture."""

    def __init__(self, config: UrdfArmsKinematicsConfig):
        super().__init__(config)
        self.arms = build_arms(_arms_config(config))

    @classmethod
    def check_config(cls, config: UrdfArmsKinematicsConfig) -> list[tuple[str, str]]:
        try:
            build_arms(_arms_config(config))
        except (ValueError, FileNotFoundError) as exc:
            return [("robot", str(exc))]
        return []

    @property
    def joint_names(self) -> tuple[str, ...]:
        return self.arms[0].names + self.arms[1].names

    def ee_poses(self, joints: JointTrajectory) -> tuple[np.ndarray, np.ndarray]:
        t = joints.positions.shape[0]
        pos, quat = np.empty((t, 2, 3)), np.empty((t, 2, 4))
        for h, arm in enumerate(self.arms):
            q = joints.select(arm.names)
            data = arm.model.createData()
            full = arm.q0.copy()
            rot = np.empty((t, 3, 3))
            for i in range(t):
                full[arm.iq] = q[i]
                pos[i, h], rot[i] = arm.fk(full, data)
            quat[:, h] = matrix_to_quat(rot)
        return pos, quat
