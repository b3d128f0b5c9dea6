"""The ``model_based`` G1 worker: IK balance controller tracking pelvis height with the feet planted.

Per control step and environment (all state per environment):

1. the pelvis-height reference moves towards the commanded ``h`` at most ``height_rate`` m/s, plus a small
   integral of the measured height error;
2. :class:`~trajbooster_g1.workers.model_based.leg_ik.LegIK` takes one joint-limit-aware step towards: soles
   where they stand, CoM over the centre of the two soles, pelvis at the reference height, pelvis roll and
   yaw level with the feet, pelvis pitch free (it pitches forward when the ankles reach their limit);
3. ankle pitch and roll targets get a feedback offset on the *measured* CoM position and velocity (the
   robot's own ankle gains, Kp 40, are too weak to hold the inverted pendulum by themselves);
4. a gravity / contact feed-forward torque at the IK configuration is added to the PD law.

Without the ``"walk"`` / ``"turn"`` capabilities the command limits of vx, vy and vyaw are ``(0, 0)``, so a
velocity command is refused by :meth:`WorkerBase.check_command` with a message naming the field.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import ClassVar

import numpy as np

from trajbooster_g1.robot import names
from trajbooster_g1.sim.observation import Observation
from trajbooster_g1.workers.base import CommandLimits, WorkerBase, WorkerOutput
from trajbooster_g1.workers.model_based.config import ModelBasedConfig
from trajbooster_g1.workers.model_based.leg_ik import LegIK, rot_z, yaw_of

_ANKLE_PITCH = [names.LEG_JOINTS.index(f"{s}_ankle_pitch_joint") for s in names.SIDES]
_ANKLE_ROLL = [names.LEG_JOINTS.index(f"{s}_ankle_roll_joint") for s in names.SIDES]
_MAX_FEEDBACK = 0.35
"""Largest ankle feedback offset (rad)."""
_MAX_HEIGHT_INTEGRAL = 0.03
"""Largest height correction of the integral term (m)."""


class ModelBasedWorker(WorkerBase):
    """Model-based balance and squat controller for the G1 (see module docstring).

    Args:
        config: Its :class:`ModelBasedConfig`.
    """

    capabilities: ClassVar[frozenset[str]] = frozenset({"squat"})

    def __init__(self, config: ModelBasedConfig | None = None):
        super().__init__(config or ModelBasedConfig())
        c = self.config
        if c.min_height >= c.max_height:
            raise ValueError(f"model_based: min_height {c.min_height} must be below max_height {c.max_height}")
        self._weights = np.ones(18)
        self._weights[:12] = 10.0
        self._weights[16] = c.pitch_weight
        self._num_envs = 0
        self._obs_cols: dict[tuple[str, ...], tuple[np.ndarray, np.ndarray]] = {}

    @property
    def command_limits(self) -> CommandLimits:
        """Stands and squats: vx = vy = vyaw = 0, height in ``[min_height, max_height]``."""
        return CommandLimits(height=(self.config.min_height, self.config.max_height))

    # state -----------------------------------------------------------------------------------------
    def reset(self, num_envs: int, env_ids: Sequence[int] | None = None,
              obs: Observation | None = None) -> None:
        """Start (or restart) environments from the observed state (the nominal stance when ``obs`` is None)."""
        if num_envs != self._num_envs:
            self._allocate(num_envs)
            env_ids = None
        ids = np.arange(num_envs) if env_ids is None else np.asarray(env_ids, dtype=int)
        ik = self.ik
        for i in ids:
            if obs is not None:
                ik.set_state(i, obs.base_pos[i], obs.base_quat[i], obs.joint_pos[i], ik.q_index(obs.joint_names))
            else:
                ik.q[i] = ik.q0
            pos, rot = ik.sole_poses(i)
            floor = pos[:, 2].min()
            if obs is None:
                ik.q[i, 2] -= floor
                pos[:, 2] -= floor
            for s in range(2):
                yaw = yaw_of(rot[s])
                self.stance_rot[i, s] = rot_z(yaw)
            self.stance_pos[i] = pos
            self.stance_pos[i, :, 2] = pos[:, 2].min()
            self.heading[i] = _mean_angle(yaw_of(self.stance_rot[i, 0]), yaw_of(self.stance_rot[i, 1]))
            self.h_ref[i] = ik.q[i, 2] - self.stance_pos[i, 0, 2]
            self.h_int[i] = 0.0
            self.com_ref[i] = ik.com_of(i)[:2]
        for _ in range(self.config.ik_iterations_reset):
            self._ik_step(ids)

    def _allocate(self, n: int) -> None:
        self._num_envs = n
        self.ik = LegIK(n, self._weights, damping=self.config.ik_damping)
        self.stance_pos = np.zeros((n, 2, 3))
        self.stance_rot = np.tile(np.eye(3), (n, 2, 1, 1))
        self.heading = np.zeros(n)
        self.h_ref = np.full(n, self.config.max_height)
        self.h_int = np.zeros(n)
        self.com_ref = np.zeros((n, 2))
        self.support = np.full((n, 2), 0.5)

    def _columns(self, obs: Observation) -> tuple[np.ndarray, np.ndarray]:
        """Observation columns and IK ``q`` indices of every observed joint that is not a leg joint."""
        key = obs.joint_names
        if key not in self._obs_cols:
            upper = tuple(n for n in key if n not in names.LEG_JOINTS)
            self._obs_cols[key] = (np.array([key.index(n) for n in upper]), self.ik.q_index(upper))
        return self._obs_cols[key]

    # control ---------------------------------------------------------------------------------------
    def _ik_step(self, ids: np.ndarray) -> None:
        pelvis_z = self.stance_pos[:, :, 2].mean(axis=1) + self.h_ref + self.h_int
        pelvis_rot = np.stack([rot_z(y) for y in self.heading])
        self.ik.step(self.stance_pos, self.stance_rot, self.com_ref, pelvis_z, pelvis_rot, envs=ids)

    def _act(self, obs: Observation, command: np.ndarray, dt: float) -> WorkerOutput:
        n = obs.num_envs
        if n != self._num_envs:
            raise RuntimeError(f"model_based worker was reset for {self._num_envs} environments, got {n}; "
                               "call reset(num_envs, obs=obs) first")
        c, ik = self.config, self.ik
        ids = np.arange(n)
        obs_idx, ik_idx = self._columns(obs)
        ik.q[:, ik_idx] = obs.joint_pos[:, obs_idx]
        step = c.height_rate * dt
        self.h_ref += np.clip(command[:, 3] - self.h_ref, -step, step)
        floor = self.stance_pos[:, :, 2].mean(axis=1)
        h_err = self.h_ref - (obs.base_pos[:, 2] - floor)
        self.h_int = np.clip(self.h_int + c.height_ki * h_err * dt, -_MAX_HEIGHT_INTEGRAL, _MAX_HEIGHT_INTEGRAL)
        support_mid = self.stance_pos[:, :, :2].mean(axis=1)
        com_step = c.com_rate * dt
        self.com_ref += np.clip(support_mid - self.com_ref, -com_step, com_step)
        self._ik_step(ids)
        q_leg = ik.q[:, ik.leg_q].copy()
        tau = ik.feedforward(self.support) if c.feedforward else None

        # Ankle feedback on the measured CoM relative to the measured feet (robust to foot slip), in the
        # heading frame of the stance.
        slip = (obs.foot_pos[:, :, :2] - self.stance_pos[:, :, :2]).mean(axis=1)
        cy, sy = np.cos(self.heading), np.sin(self.heading)
        ex, ey = _to_heading(obs.com_pos[:, :2] - self.com_ref - slip, cy, sy)
        vx, vy = _to_heading(obs.com_vel[:, :2], cy, sy)
        d_pitch = np.clip(c.com_kp * ex + c.com_kd * vx, -_MAX_FEEDBACK, _MAX_FEEDBACK)
        d_roll = np.clip(-c.roll_scale * (c.com_kp * ey + c.com_kd * vy), -_MAX_FEEDBACK, _MAX_FEEDBACK)
        q_leg[:, _ANKLE_PITCH] += d_pitch[:, None]
        q_leg[:, _ANKLE_ROLL] += d_roll[:, None]
        return WorkerOutput(q_target=q_leg, tau_ff=tau)


def _to_heading(xy: np.ndarray, c: np.ndarray, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """World ``(N, 2)`` vectors expressed in the heading frames with yaw cos ``c`` / sin ``s``."""
    return c * xy[:, 0] + s * xy[:, 1], -s * xy[:, 0] + c * xy[:, 1]


def _mean_angle(a: float, b: float) -> float:
    return float(np.arctan2(np.sin(a) + np.sin(b), np.cos(a) + np.cos(b)))
