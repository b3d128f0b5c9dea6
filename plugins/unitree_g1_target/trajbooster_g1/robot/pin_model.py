"""Pinocchio model of the G1 with a free-flyer base and the two end-effector frames.

Configuration layout (Pinocchio): ``q = [x, y, z, qx, qy, qz, qw, joints...]`` (quaternion **xyzw**,
Pinocchio's convention) with joints in the model's own order; use :class:`G1Pinocchio` helpers to go
from named joint values (and wxyz base quaternions) to ``q``.
"""

from __future__ import annotations

import functools
from collections.abc import Mapping, Sequence

import numpy as np
import pinocchio as pin

from trajbooster_g1.robot import assets, names


class G1Pinocchio:
    """A Pinocchio model + data pair with name-based helpers.

    One instance holds one ``pin.Data``; create one per thread / environment (the model is shared
    through :func:`pinocchio_model`).

    Attributes:
        model: The ``pin.Model`` (free-flyer root; frames ``left_ee``/``right_ee`` added).
        data: A ``pin.Data`` owned by this instance.
        ee_frame_ids: Frame ids of ``(left_ee, right_ee)``.
    """

    def __init__(self, model: pin.Model | None = None):
        self.model = model if model is not None else pinocchio_model()
        self.data = self.model.createData()
        self.ee_frame_ids = tuple(self.model.getFrameId(n) for n in names.EE_SITES)
        self._idx_q = {self.model.names[j]: self.model.joints[j].idx_q for j in range(2, self.model.njoints)}
        self._idx_v = {self.model.names[j]: self.model.joints[j].idx_v for j in range(2, self.model.njoints)}

    @property
    def joint_names(self) -> tuple[str, ...]:
        """Actuated joint names in Pinocchio order (free flyer excluded)."""
        return tuple(self.model.names[2:])

    def q_index(self, joint_names: Sequence[str]) -> np.ndarray:
        """Indices into ``q`` of the named joints."""
        try:
            return np.array([self._idx_q[n] for n in joint_names], dtype=np.int64)
        except KeyError as exc:
            raise KeyError(f"joint {exc.args[0]!r} not in the G1 model; joints are {self.joint_names}") from None

    def v_index(self, joint_names: Sequence[str]) -> np.ndarray:
        """Indices into ``v`` (tangent space) of the named joints."""
        try:
            return np.array([self._idx_v[n] for n in joint_names], dtype=np.int64)
        except KeyError as exc:
            raise KeyError(f"joint {exc.args[0]!r} not in the G1 model; joints are {self.joint_names}") from None

    def make_q(self, joints: Mapping[str, float] | None = None, base_pos: Sequence[float] = (0, 0, 0),
               base_quat_wxyz: Sequence[float] = (1, 0, 0, 0), default: bool = True) -> np.ndarray:
        """Build ``q``.

        Args:
            joints: Joint values by name (rad); others take the default standing pose (or 0).
            base_pos: Pelvis position in the world (m).
            base_quat_wxyz: Pelvis orientation in the world, wxyz.
            default: Start from the default standing angles instead of zeros.
        """
        q = pin.neutral(self.model)
        q[:3] = base_pos
        w, x, y, z = base_quat_wxyz
        q[3:7] = [x, y, z, w]
        if default:
            for n, a in names.DEFAULT_ANGLES.items():
                q[self._idx_q[n]] = a
        for n, a in (joints or {}).items():
            q[self.q_index([n])[0]] = a
        return q

    def forward(self, q: np.ndarray) -> None:
        """Forward kinematics and frame placements for ``q`` (updates :attr:`data`)."""
        pin.framesForwardKinematics(self.model, self.data, q)

    def ee_poses(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """End-effector poses in the world frame.

        Returns:
            ``(2, 3)`` positions (m) and ``(2, 3, 3)`` rotation matrices, hand axis [left, right].
        """
        self.forward(q)
        pos = np.stack([self.data.oMf[f].translation for f in self.ee_frame_ids])
        rot = np.stack([self.data.oMf[f].rotation for f in self.ee_frame_ids])
        return pos, rot

    def frame_pose(self, name: str) -> pin.SE3:
        """World placement of frame ``name`` after :meth:`forward`."""
        fid = self.model.getFrameId(name)
        if fid >= self.model.nframes:
            raise KeyError(f"no frame {name!r} in the G1 model")
        return self.data.oMf[fid]


def point_jacobians(joint_jac: np.ndarray, points: np.ndarray, supports: np.ndarray) -> np.ndarray:
    """Local-world-aligned Jacobians of points, for many configurations at once.

    Pinocchio forms these one configuration and frame per call (``getFrameJacobian``), which at the batch sizes
    of the controllers costs more in Python overhead than the kinematics; from the world joint Jacobians of
    ``computeJointJacobians`` (``data.J``, the velocity of the body point at the world origin) the Jacobian of
    a point ``p`` is ``J_lin + J_ang x p = J_lin - [p]x J_ang`` over the joints that move it.

    Args:
        joint_jac: ``(k, 6, c)`` world joint Jacobian columns (linear rows first) of ``k`` configurations.
        points: ``(k, p, 3)`` world positions of ``p`` points per configuration (m).
        supports: ``(p, c)`` bool, the columns that move each point (the others are zeroed).

    Returns:
        ``(k, p, 6, c)`` Jacobians, linear rows first.
    """
    ang = joint_jac[:, None, 3:] * supports[None, :, None, :]
    x, y, z = points[..., 0], points[..., 1], points[..., 2]
    zero = np.zeros_like(x)
    skew = np.stack([zero, -z, y, z, zero, -x, -y, x, zero], axis=-1).reshape(points.shape + (3,))
    lin = joint_jac[:, None, :3] * supports[None, :, None, :] - skew @ ang
    return np.concatenate([lin, ang], axis=2)


@functools.cache
def pinocchio_model() -> pin.Model:
    """The G1 Pinocchio model (cached per process): free flyer on the pelvis, ``left_ee``/``right_ee``
    frames at ``wrist_yaw_link`` + :data:`~trajbooster_g1.robot.names.EE_OFFSET`, and an ``imu`` frame.
    """
    model = pin.buildModelFromUrdf(str(assets.urdf_path()), pin.JointModelFreeFlyer())
    for site, body in zip(names.EE_SITES, names.EE_BODIES, strict=True):
        _add_frame(model, site, body, pin.SE3(np.eye(3), names.EE_OFFSET))
    _add_frame(model, names.IMU_SITE, names.PELVIS_BODY, pin.SE3(np.eye(3), names.IMU_OFFSET))
    return model


def _add_frame(model: pin.Model, name: str, body: str, offset: pin.SE3) -> None:
    bid = model.getFrameId(body)
    if bid >= model.nframes:
        raise KeyError(f"body {body!r} not in the G1 URDF")
    bf = model.frames[bid]
    model.addFrame(pin.Frame(name, bf.parentJoint, bid, bf.placement * offset, pin.FrameType.OP_FRAME))
