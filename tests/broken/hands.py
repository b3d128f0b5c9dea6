"""A linear open/close hand mapper, a toy two-arm forward kinematics, and broken variants of both."""

from __future__ import annotations

from typing import Literal

import numpy as np
from scipy.spatial.transform import Rotation

from trajbooster.core.config import ComponentConfig
from trajbooster.core.interfaces import EndEffectorMapper, Kinematics
from trajbooster.core.rotations import from_rotation
from trajbooster.core.types import JointTrajectory

from . import Broken

HAND = ("thumb", "index")


class LinearHandConfig(ComponentConfig):
    type: Literal["linear_hand"] = "linear_hand"
    closed_left: tuple[float, float] = (1.2, -0.9)
    closed_right: tuple[float, float] = (-1.2, 0.9)


class LinearHand(EndEffectorMapper):
    """Joints interpolate linearly from open (all zero) to a closed preset; inverse projects onto the segment."""

    @property
    def joint_names(self):
        return tuple(f"{side}_hand_{j}_joint" for side in ("left", "right") for j in HAND)

    def _closed(self) -> np.ndarray:
        return np.array([self.config.closed_left, self.config.closed_right], dtype=np.float64)  # (2, 2)

    def map(self, closure):
        c = np.asarray(closure, dtype=np.float64)
        if c.ndim != 2 or c.shape[1] != 2:
            raise ValueError(f"closure must be (T, 2), got {c.shape}")
        if not np.all(np.isfinite(c)) or c.min() < 0 or c.max() > 1:
            raise ValueError("closure must be finite and within [0, 1]")
        q = c[:, :, None] * self._closed()[None]  # (T, 2, 2)
        return JointTrajectory(self.joint_names, q.reshape(len(c), -1))

    def inverse(self, joints):
        q = joints.select(self.joint_names).reshape(-1, 2, len(HAND))
        d = self._closed()
        c = np.einsum("thj,hj->th", q, d) / np.sum(d * d, axis=1)[None]
        return np.clip(c, 0.0, 1.0)


class DuplicateNames(LinearHand):
    """Lists the left thumb twice (and both columns carry the thumb angle) instead of thumb and index."""

    @property
    def joint_names(self):
        return ("left_hand_thumb_joint", "left_hand_thumb_joint", "right_hand_thumb_joint", "right_hand_index_joint")

    def map(self, closure):
        q = super().map(closure).positions.copy()
        q[:, 1] = q[:, 0]
        return JointTrajectory(self.joint_names, q)

    def inverse(self, joints):
        q = joints.select(["left_hand_thumb_joint", "right_hand_thumb_joint"])
        return np.clip(q / self._closed()[:, 0][None], 0.0, 1.0)


class ReorderedMapOutput(LinearHand):
    def map(self, closure):
        out = super().map(closure)
        return JointTrajectory(out.names[::-1], out.positions[:, ::-1])


class InverseOff(LinearHand):
    def inverse(self, joints):
        return super().inverse(joints) * 0.9


class InverseByPosition(LinearHand):
    def inverse(self, joints):
        q = joints.positions[:, : len(self.joint_names)].reshape(-1, 2, len(HAND))
        d = self._closed()
        return np.clip(np.einsum("thj,hj->th", q, d) / np.sum(d * d, axis=1)[None], 0.0, 1.0)


class ClipsBadClosure(LinearHand):
    def map(self, closure):
        c = np.asarray(closure, dtype=np.float64)
        if c.ndim != 2 or c.shape[1] != 2:
            raise ValueError(f"closure must be (T, 2), got {c.shape}")
        return super().map(np.clip(np.nan_to_num(c), 0.0, 1.0))


class TinyTravel(LinearHand):
    def _closed(self):
        return super()._closed() * 1e-3


class SwappedHands(LinearHand):
    """The left closure drives the right hand's joints and the other way round (inverse swapped back)."""

    def map(self, closure):
        c = np.asarray(closure, dtype=np.float64)
        return super().map(c[:, ::-1] if c.ndim == 2 else c)

    def inverse(self, joints):
        return super().inverse(joints)[:, ::-1]


def _hcfg() -> LinearHandConfig:
    return LinearHandConfig()


def REFERENCE() -> LinearHand:
    return LinearHand(_hcfg())


BROKEN = [
    Broken("check_ee_joint_names", "duplicate joint names", lambda: DuplicateNames(_hcfg())),
    Broken("check_ee_map_shape", "map columns in another order", lambda: ReorderedMapOutput(_hcfg())),
    Broken("check_ee_inverse_round_trip", "inverse off by 10 %", lambda: InverseOff(_hcfg())),
    Broken("check_ee_inverse_by_name", "inverse reads columns by position", lambda: InverseByPosition(_hcfg())),
    Broken("check_ee_bad_closure", "bad closures clipped silently", lambda: ClipsBadClosure(_hcfg())),
    Broken("check_ee_open_closed_differ", "closed preset 1 mrad from open", lambda: TinyTravel(_hcfg())),
    Broken("check_ee_hand_identity", "left and right hands swapped", lambda: SwappedHands(_hcfg())),
]


# Kinematics ----------------------------------------------------------------------------------------------

ARM = ("shoulder_pitch", "shoulder_yaw", "elbow")


class ToyArmsConfig(ComponentConfig):
    type: Literal["toy_arms"] = "toy_arms"
    upper_arm: float = 0.25
    forearm: float = 0.25
    shoulder_height: float = 1.1


class ToyArms(Kinematics):
    """Two 3-joint arms (pitch, yaw at the shoulder, pitch at the elbow) hanging from shoulders 0.3 m apart."""

    @property
    def joint_names(self):
        return tuple(f"{side}_{j}_joint" for side in ("left", "right") for j in ARM)

    def _angles(self, joints: JointTrajectory) -> np.ndarray:
        cols = [joints.positions[:, joints.names.index(n)] if n in joints.names
                else np.zeros(len(joints.positions)) for n in self.joint_names]
        return np.stack(cols, axis=1).reshape(-1, 2, len(ARM))

    def ee_poses(self, joints):
        a = self._angles(joints)
        c = self.config
        t = a.shape[0]
        pos, quat = np.empty((t, 2, 3)), np.empty((t, 2, 4))
        for h, y in enumerate((0.15, -0.15)):
            shoulder = Rotation.from_euler("YZ", a[:, h, :2])
            elbow = shoulder * Rotation.from_euler("Y", a[:, h, 2:3])
            down = np.array([0.0, 0.0, -1.0])
            pos[:, h] = (np.array([0.0, y, c.shoulder_height]) + shoulder.apply(down * c.upper_arm)
                         + elbow.apply(down * c.forearm))
            quat[:, h] = from_rotation(elbow)
        return pos, quat


class EmptyArmName(ToyArms):
    @property
    def joint_names(self):
        return super().joint_names[:5] + ("",)


class UnnormalisedKinQuat(ToyArms):
    def ee_poses(self, joints):
        pos, quat = super().ee_poses(joints)
        return pos, quat * 2.0


class NoisyKinematics(ToyArms):
    def ee_poses(self, joints):
        pos, quat = super().ee_poses(joints)
        return pos + np.random.default_rng().normal(0, 1e-7, pos.shape), quat


class KinematicsByPosition(ToyArms):
    def _angles(self, joints):
        return joints.positions[:, : len(self.joint_names)].reshape(-1, 2, len(ARM))


class SwappedArms(ToyArms):
    def ee_poses(self, joints):
        pos, quat = super().ee_poses(joints)
        return pos[:, ::-1].copy(), quat[:, ::-1].copy()


class IgnoresJoints(ToyArms):
    """Constant poses: the arms at zero whatever the joints say."""

    def ee_poses(self, joints):
        return super().ee_poses(JointTrajectory(joints.names, np.zeros_like(joints.positions)))


class XyzwKinematics(ToyArms):
    def ee_poses(self, joints):
        pos, quat = super().ee_poses(joints)
        return pos, np.concatenate([quat[..., 1:], quat[..., :1]], axis=-1)


class ShoulderOrientation(ToyArms):
    """Reports the shoulder's orientation for the wrist (the elbow turn is left out)."""

    def ee_poses(self, joints):
        pos, _ = super().ee_poses(joints)
        a = self._angles(joints)
        quat = np.stack([from_rotation(Rotation.from_euler("YZ", a[:, h, :2])) for h in range(2)], axis=1)
        return pos, quat


def _kcfg() -> ToyArmsConfig:
    return ToyArmsConfig()


def KIN_REFERENCE() -> ToyArms:
    return ToyArms(_kcfg())


KIN_BROKEN = [
    Broken("check_kinematics_joint_names", "an empty joint name", lambda: EmptyArmName(_kcfg())),
    Broken("check_kinematics_zero_pose", "non-unit quaternions", lambda: UnnormalisedKinQuat(_kcfg())),
    Broken("check_kinematics_deterministic", "noise on every call", lambda: NoisyKinematics(_kcfg())),
    Broken("check_kinematics_by_name", "joints read by position", lambda: KinematicsByPosition(_kcfg())),
    Broken("check_kinematics_hand_identity", "left and right arms swapped", lambda: SwappedArms(_kcfg())),
    Broken("check_kinematics_hand_identity", "poses ignore the joints", lambda: IgnoresJoints(_kcfg())),
    Broken("check_kinematics_rigid_motion", "xyzw quaternions", lambda: XyzwKinematics(_kcfg())),
    Broken("check_kinematics_rigid_motion", "orientation of another link", lambda: ShoulderOrientation(_kcfg())),
]
