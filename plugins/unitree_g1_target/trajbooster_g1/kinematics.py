"""Kinematics component ``g1``: wrist poses from arm joint states, robot standing at nominal height.

Frame: the target workspace frame, origin on the floor below the pelvis, x forward, z up; the pelvis stands
upright at :data:`~trajbooster_g1.robot.names.NOMINAL_PELVIS_HEIGHT` with the legs in the default pose.
"""

from __future__ import annotations

from typing import Literal

import numpy as np
from pydantic import Field

from trajbooster.core.config import ComponentConfig
from trajbooster.core.interfaces import Kinematics
from trajbooster.core.rotations import matrix_to_quat
from trajbooster.core.types import JointTrajectory
from trajbooster_g1.robot import names
from trajbooster_g1.robot.pin_model import G1Pinocchio


class G1KinematicsConfig(ComponentConfig):
    """G1 wrist forward kinematics."""

    type: Literal["g1"] = "g1"
    pelvis_height: float = Field(names.NOMINAL_PELVIS_HEIGHT, gt=0.0, description="standing pelvis height (m)")
    use_waist: bool = Field(False, description="read waist joints from the trajectory (else held at 0)")


class G1Kinematics(Kinematics):
    """End-effector (wrist_yaw_link + 0.05 m) poses of the G1 from its 14 arm joints (+ waist)."""

    def __init__(self, config: G1KinematicsConfig):
        super().__init__(config)
        self.robot = G1Pinocchio()
        self._names = names.ARM_JOINTS + (names.WAIST_JOINTS if config.use_waist else ())
        self._iq = self.robot.q_index(self._names)

    @property
    def joint_names(self) -> tuple[str, ...]:
        return self._names

    def ee_poses(self, joints: JointTrajectory) -> tuple[np.ndarray, np.ndarray]:
        qs = joints.select(self._names)
        if not np.all(np.isfinite(qs)):
            raise ValueError("joint positions hold NaN or inf")
        q = self.robot.make_q(base_pos=(0.0, 0.0, self.config.pelvis_height))
        pos = np.empty((len(qs), 2, 3))
        quat = np.empty((len(qs), 2, 4))
        for t, row in enumerate(qs):
            q[self._iq] = row
            p, r = self.robot.ee_poses(q)
            pos[t], quat[t] = p, matrix_to_quat(r)
        return pos, quat
