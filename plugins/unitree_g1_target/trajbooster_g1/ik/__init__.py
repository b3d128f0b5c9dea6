"""Arm policy: closed-loop inverse kinematics of both wrists relative to the pelvis (kind ``"g1.arm_ik"``)."""

from trajbooster_g1.ik.arm_ik import ArmIKBase, DlsArmIK, DlsArmIKConfig, IKResult
from trajbooster_g1.ik.solver import BatchedArmSolver

__all__ = ["ArmIKBase", "BatchedArmSolver", "DlsArmIK", "DlsArmIKConfig", "IKResult"]
