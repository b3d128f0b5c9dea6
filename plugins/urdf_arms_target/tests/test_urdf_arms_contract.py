"""The ``urdf_arms`` retarget model (every preset), its kinematics and the ``parallel_gripper`` mapper pass the
contract kit."""

from __future__ import annotations

from trajbooster.testing import parametrize_with_checks
from trajbooster_urdf_arms.config import ParallelGripperConfig, UrdfArmsConfig, UrdfArmsKinematicsConfig
from trajbooster_urdf_arms.gripper import ParallelGripper
from trajbooster_urdf_arms.kinematics import UrdfArmsKinematics
from trajbooster_urdf_arms.model import UrdfArmsRetarget


@parametrize_with_checks([lambda: UrdfArmsRetarget(UrdfArmsConfig(robot="baxter")),
                          lambda: UrdfArmsRetarget(UrdfArmsConfig(robot="panda_pair")),
                          lambda: UrdfArmsRetarget(UrdfArmsConfig(robot="talos")),
                          lambda: ParallelGripper(ParallelGripperConfig(robot="baxter")),
                          lambda: ParallelGripper(ParallelGripperConfig(robot="panda_pair")),
                          lambda: UrdfArmsKinematics(UrdfArmsKinematicsConfig(robot="baxter")),
                          lambda: UrdfArmsKinematics(UrdfArmsKinematicsConfig(robot="panda_pair"))])
def test_contract(component, check):
    check(component)
