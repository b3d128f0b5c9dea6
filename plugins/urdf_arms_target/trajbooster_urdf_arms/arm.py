"""One arm as a Pinocchio model: its moving joints, limits, hand frame and placement in ``target_workspace``."""

from __future__ import annotations

import functools
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

from trajbooster.core.robot_descriptions import urdf_path
from trajbooster.core.rotations import quat_to_matrix
from trajbooster_urdf_arms.config import ArmConfig


def urdf_of(arm: ArmConfig) -> Path:
    """The URDF an arm names (example-robot-data robot or a user's file).

    Raises:
        ValueError: unknown robot or file (the message lists the choices), or a missing user URDF.
    """
    return urdf_path(arm.urdf, arm.robot, arm.urdf_file)


@functools.cache
def _model(path: str) -> pin.Model:
    return pin.buildModelFromUrdf(path)


def chain(model: pin.Model, frame: str) -> list[str]:
    """Joint names from the root to the joint carrying ``frame``, root first."""
    j = model.frames[model.getFrameId(frame)].parentJoint
    out = []
    while j > 0:
        out.append(model.names[j])
        j = model.parents[j]
    return out[::-1]


@dataclass
class ArmModel:
    """The kinematics of one arm (fixed base; joints not moved by this arm stay at the start posture).

    Attributes:
        name: ``"left"`` or ``"right"``.
        model: The Pinocchio model of the arm's URDF.
        frame_id: Pinocchio id of the hand frame.
        joints: URDF names of the moving joints (IK order).
        names: Their exported names (``joint_prefix`` + URDF name).
        iq: Their indices in the configuration vector. iv: in the velocity vector.
        lower, upper: ``(n,)`` position limits (rad or m).
        q0: ``(nq,)`` start configuration (posture, clipped to the limits).
        base_rot: ``(3, 3)``, base_pos: ``(3,)`` pose of the URDF root in ``target_workspace``.
        gripper: Exported gripper joint names -> (open, closed).
    """

    name: str
    model: pin.Model
    frame_id: int
    joints: tuple[str, ...]
    names: tuple[str, ...]
    iq: np.ndarray
    iv: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    q0: np.ndarray
    base_rot: np.ndarray
    base_pos: np.ndarray
    gripper: dict[str, tuple[float, float]]

    def fk(self, q_full: np.ndarray, data: pin.Data) -> tuple[np.ndarray, np.ndarray]:
        """Hand position ``(3,)`` and rotation ``(3, 3)`` in ``target_workspace`` at configuration ``q_full``."""
        pin.framesForwardKinematics(self.model, data, q_full)
        m = data.oMf[self.frame_id]
        return self.base_rot @ m.translation + self.base_pos, self.base_rot @ m.rotation

    def jacobian(self, data: pin.Data) -> np.ndarray:
        """``(6, n)`` hand Jacobian (linear, angular; target_workspace axes) over the moving joints, after
        :meth:`fk` at the same configuration."""
        pin.computeJointJacobians(self.model, data)
        j = pin.getFrameJacobian(self.model, data, self.frame_id, pin.LOCAL_WORLD_ALIGNED)[:, self.iv]
        return np.concatenate([self.base_rot @ j[:3], self.base_rot @ j[3:]])


def build_arm(side: str, arm: ArmConfig, other: ArmConfig) -> ArmModel:
    """The :class:`ArmModel` of ``arm`` (``other`` is the opposite arm: joints on both chains are not moved).

    Raises:
        ValueError: unknown URDF, frame or joint (the message lists the valid names), a moving joint with more
            than one coordinate, or gripper / posture names the URDF lacks.
    """
    path = urdf_of(arm)
    model = _model(str(path))
    frames = {f.name for f in model.frames}
    if arm.ee_frame not in frames:
        raise ValueError(f"{side} arm: {path.name} has no frame {arm.ee_frame!r}; frames are {sorted(frames)}")
    all_joints = list(model.names)[1:]
    if arm.joints is not None:
        joints = list(arm.joints)
    else:
        shared = set()
        if urdf_of(other) == path and other.joint_prefix == arm.joint_prefix and other.ee_frame in frames:
            shared = set(chain(model, other.ee_frame))
        joints = [j for j in chain(model, arm.ee_frame) if j not in shared]
    for j in joints + list(arm.gripper) + list(arm.posture):
        if j not in all_joints:
            raise ValueError(f"{side} arm: {path.name} has no joint {j!r}; joints are {all_joints}")
    if not joints:
        raise ValueError(f"{side} arm: no joint moves {arm.ee_frame!r} (give joints)")
    ids = [model.getJointId(j) for j in joints]
    for j, i in zip(joints, ids, strict=True):
        if model.joints[i].nq != 1 or model.joints[i].nv != 1:
            raise ValueError(f"{side} arm: joint {j!r} has {model.joints[i].nq} coordinates; the IK moves 1-DoF "
                             "revolute or prismatic joints only")
    iq = np.array([model.joints[i].idx_q for i in ids])
    iv = np.array([model.joints[i].idx_v for i in ids])
    lower, upper = model.lowerPositionLimit.copy(), model.upperPositionLimit.copy()
    q0 = pin.neutral(model)
    for j, v in arm.posture.items():
        q0[model.joints[model.getJointId(j)].idx_q] = v
    finite = np.isfinite(lower) & np.isfinite(upper) & (lower < upper)
    q0 = np.where(finite, np.clip(q0, lower, upper), q0)
    return ArmModel(side, model, model.getFrameId(arm.ee_frame), tuple(joints),
                    tuple(arm.joint_prefix + j for j in joints), iq, iv,
                    np.where(finite[iq], lower[iq], -np.inf), np.where(finite[iq], upper[iq], np.inf), q0,
                    quat_to_matrix(np.asarray(arm.base.rotation, float)), np.asarray(arm.base.position, float),
                    {arm.joint_prefix + j: tuple(v) for j, v in arm.gripper.items()})
