"""Per-environment frame histories of a layout's observation (:class:`~.layout.ObservationLayout`)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from trajbooster.core.rotations import quat_to_matrix
from trajbooster_g1.sim.observation import Observation
from trajbooster_g1.workers.layout import ObservationLayout


class FrameHistory:
    """The stacked observation of ``num_envs`` environments for one layout.

    Attributes:
        frames: ``(N, history, frame_dim)`` float32, oldest first.
        last_action: ``(N, len(action_joints))`` float32, the previous raw network outputs.
        fresh: ``(N,)`` environments reset since their last frame.
    """

    def __init__(self, layout: ObservationLayout, num_envs: int):
        self.layout = layout
        self.q0 = layout.q0(layout.joints)
        self.frames = np.zeros((num_envs, layout.history, layout.frame_dim), np.float32)
        self.last_action = np.zeros((num_envs, len(layout.action_joints)), np.float32)
        self.fresh = np.ones(num_envs, bool)
        self.t0 = np.zeros(num_envs)  # sim time at each env's reset, for the phase term
        self._t0_pending = np.ones(num_envs, bool)

    @property
    def num_envs(self) -> int:
        """Number of environments."""
        return self.frames.shape[0]

    def reset(self, env_ids: Sequence[int] | None = None) -> None:
        """Clear the history and last action of some (or all) environments."""
        ids = slice(None) if env_ids is None else list(env_ids)
        self.frames[ids] = 0.0
        self.last_action[ids] = 0.0
        self.fresh[ids] = True
        self._t0_pending[ids] = True

    def frame(self, obs: Observation, command: np.ndarray) -> np.ndarray:
        """``(N, frame_dim)`` current frame from the simulator observation and ``(N, 4)`` commands."""
        lay = self.layout
        if self._t0_pending.any():
            self.t0[self._t0_pending] = obs.time[self._t0_pending]
            self._t0_pending[:] = False
        parts = []
        for term in lay.terms:
            s = np.asarray(term.scale, float)
            if term.name == "command":
                v = command[:, :3]
            elif term.name == "height":
                v = command[:, 3:4]
            elif term.name == "orientation_cmd":
                v = np.zeros((obs.num_envs, 3))
            elif term.name == "ang_vel":
                v = obs.gyro
            elif term.name == "lin_vel":  # world velocity into the pelvis frame
                v = np.einsum("nji,nj->ni", quat_to_matrix(obs.base_quat), obs.base_lin_vel)
            elif term.name == "gravity":
                v = obs.projected_gravity
            elif term.name == "joint_pos":
                v = obs.q(lay.joints) - self.q0
            elif term.name == "joint_vel":
                v = obs.qd(lay.joints)
            elif term.name == "last_action":
                v = self.last_action.astype(np.float64)
            else:  # phase
                ph = 2 * np.pi * (obs.time - self.t0) / lay.gait_period
                v = np.column_stack([np.sin(ph), np.cos(ph)])
            parts.append(v * s)
        return np.concatenate(parts, axis=1).astype(np.float32)

    def push(self, obs: Observation, command: np.ndarray) -> np.ndarray:
        """Append the current frame and return the ``(N, history * frame_dim)`` float32 network input."""
        f = self.frame(obs, command)
        self.frames[:, :-1] = self.frames[:, 1:]
        self.frames[:, -1] = f
        if self.layout.history_init == "repeat" and self.fresh.any():
            self.frames[self.fresh] = f[self.fresh, None, :]
        self.fresh[:] = False
        return self.frames.reshape(len(f), -1).copy()
