"""The 456-value observation of HOMIE-layout lower-body policies (REFERENCE section 4).

One frame (76 values), in this order:

=========  ====  ==========================================================
slice      size  content
=========  ====  ==========================================================
0:4        4     command ``[vx * 2, vy * 2, vyaw * yaw_scale, h]``
4:7        3     pelvis IMU angular velocity * 0.5 (rad/s, pelvis frame)
7:10       3     projected gravity (pelvis frame, unit)
10:37      27    ``q - q0`` for :data:`~trajbooster_g1.robot.names.HOMIE_JOINTS` (rad)
37:64      27    ``qdot * 0.05`` for the same joints (rad/s)
64:76      12    the previous step's 12 leg actions (raw network outputs)
=========  ====  ==========================================================

Six frames are stacked oldest first (``[t-5, ..., t]``), 456 values per environment.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from trajbooster_g1.robot import names
from trajbooster_g1.sim.observation import Observation

FRAME_DIM = 76
NUM_ACTIONS = 12
Q0 = names.default_pose(names.HOMIE_JOINTS)
"""Default angles of the 27 observed joints (``q0``)."""


class HomieObservation:
    """Per-environment history buffers of the HOMIE observation.

    Args:
        num_envs: Number of environments.
        history: Frames stacked (6 for HOMIE policies).
        yaw_scale: Scale of the yaw-rate command (0.5 in simulation).
        init: ``"zeros"`` (history starts empty) or ``"repeat"`` (the first frame fills the history).
    """

    def __init__(self, num_envs: int, history: int = 6, yaw_scale: float = 0.5, init: str = "zeros"):
        if init not in ("zeros", "repeat"):
            raise ValueError(f"history init must be 'zeros' or 'repeat', got {init!r}")
        self.history, self.yaw_scale, self.init = history, yaw_scale, init
        self.frames = np.zeros((num_envs, history, FRAME_DIM), np.float32)
        self.last_action = np.zeros((num_envs, NUM_ACTIONS), np.float32)
        self.fresh = np.ones(num_envs, bool)

    @property
    def dim(self) -> int:
        """Values per environment (``history * 76``)."""
        return self.history * FRAME_DIM

    def reset(self, env_ids: Sequence[int] | None = None) -> None:
        """Clear the history and last action of some (or all) environments."""
        ids = slice(None) if env_ids is None else list(env_ids)
        self.frames[ids] = 0.0
        self.last_action[ids] = 0.0
        self.fresh[ids] = True

    def frame(self, obs: Observation, command: np.ndarray) -> np.ndarray:
        """``(N, 76)`` current frame from the simulator observation and ``(N, 4)`` commands."""
        n = obs.num_envs
        f = np.empty((n, FRAME_DIM), np.float64)
        f[:, 0] = command[:, 0] * 2.0
        f[:, 1] = command[:, 1] * 2.0
        f[:, 2] = command[:, 2] * self.yaw_scale
        f[:, 3] = command[:, 3]
        f[:, 4:7] = obs.gyro * 0.5
        f[:, 7:10] = obs.projected_gravity
        f[:, 10:37] = obs.q(names.HOMIE_JOINTS) - Q0
        f[:, 37:64] = obs.qd(names.HOMIE_JOINTS) * 0.05
        f[:, 64:76] = self.last_action
        return f.astype(np.float32)

    def push(self, obs: Observation, command: np.ndarray) -> np.ndarray:
        """Append the current frame and return the ``(N, history * 76)`` float32 network input."""
        f = self.frame(obs, command)
        self.frames[:, :-1] = self.frames[:, 1:]
        self.frames[:, -1] = f
        if self.init == "repeat" and self.fresh.any():
            self.frames[self.fresh] = f[self.fresh, None, :]
        self.fresh[:] = False
        return self.frames.reshape(len(f), -1).copy()
