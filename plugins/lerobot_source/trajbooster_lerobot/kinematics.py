"""Forward kinematics of an arm's end-effector frame from named joint positions (Pinocchio)."""

from __future__ import annotations

import functools
from pathlib import Path

import numpy as np

from trajbooster.core.robot_descriptions import urdf_path
from trajbooster_lerobot.config import FkPose


def urdf_of(pose: FkPose) -> Path:
    """The URDF file a pose config names (example-robot-data robot or a user's file).

    Raises:
        ValueError: unknown robot, file or missing user URDF.
    """
    return urdf_path(pose.urdf, pose.robot, pose.urdf_file)


@functools.cache
def _model(path: str):
    import pinocchio as pin

    return pin.buildModelFromUrdf(path)


class ArmKinematics:
    """Pose of one URDF frame in the URDF root frame as a function of named joints.

    Args:
        urdf: The URDF file (only its kinematic tree is read; meshes are not loaded).
        ee_frame: Link or frame name.
        joints: URDF joint names that will be given, in column order; the others stay at 0.

    Raises:
        ValueError: unknown frame or joint (the message lists the valid names), or a joint with more than one
            coordinate.
    """

    def __init__(self, urdf: Path, ee_frame: str, joints: tuple[str, ...]):
        model = _model(str(urdf))
        self.model = model
        if not model.existFrame(ee_frame):
            frames = sorted({f.name for f in model.frames})
            raise ValueError(f"{urdf.name}: no frame {ee_frame!r}; frames are {frames}")
        self.frame_id = model.getFrameId(ee_frame)
        names = list(model.names)[1:]
        self.q_index, self.unbounded = [], []
        for j in joints:
            if j not in names:
                raise ValueError(f"{urdf.name}: no joint {j!r}; joints are {names}")
            jm = model.joints[model.getJointId(j)]
            if jm.nv != 1 or jm.nq not in (1, 2):
                raise ValueError(f"{urdf.name}: joint {j!r} has {jm.nv} degrees of freedom; only 1-DoF joints "
                                 "are mapped")
            self.q_index.append(jm.idx_q)
            self.unbounded.append(jm.nq == 2)  # a continuous joint: Pinocchio stores (cos, sin) of its angle
        self.q_index = np.asarray(self.q_index, dtype=np.int64)
        self.unbounded = np.asarray(self.unbounded, dtype=bool)

    def poses(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(T, J)`` joint positions (rad or m, in the order given; continuous joints as an angle too) ->
        ``(T, 3)`` positions and ``(T, 3, 3)`` rotation matrices of the end-effector frame in the URDF root frame."""
        import pinocchio as pin

        data = self.model.createData()
        full = np.tile(pin.neutral(self.model), (q.shape[0], 1))  # unlisted joints at 0 rad
        b, u = ~self.unbounded, self.unbounded
        full[:, self.q_index[b]] = q[:, b]
        full[:, self.q_index[u]] = np.cos(q[:, u])
        full[:, self.q_index[u] + 1] = np.sin(q[:, u])
        pos = np.empty((q.shape[0], 3))
        rot = np.empty((q.shape[0], 3, 3))
        for t in range(q.shape[0]):
            pin.framesForwardKinematics(self.model, data, full[t])
            m = data.oMf[self.frame_id]
            pos[t], rot[t] = m.translation, m.rotation
        return pos, rot
