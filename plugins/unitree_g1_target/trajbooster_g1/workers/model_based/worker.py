"""The ``model_based`` G1 worker: IK balance controller tracking pelvis height with the feet planted.

Per control step and environment (all state per environment):

1. the pelvis-height reference moves towards the commanded ``h`` at most ``height_rate`` m/s, plus a small
   integral of the measured height error;
2. :class:`~trajbooster_g1.workers.model_based.leg_ik.LegIK` takes one joint-limit-aware step towards: soles
   where they stand, CoM over the centre of the two soles, pelvis at the reference height, pelvis roll and
   yaw level with the feet, pelvis pitch free (it pitches forward when the ankles reach their limit);
3. ankle pitch and roll targets get a feedback offset on the *measured* CoM position and velocity (the
   robot's own ankle gains, Kp 40, are too weak to hold the inverted pendulum by themselves);
4. a gravity / contact feed-forward torque at the IK configuration is added to the PD law;
5. when walking is enabled, the ankle targets are moved so that the predicted ankle torque stays within what
   the measured load of each foot can carry (:mod:`~trajbooster_g1.workers.model_based.ankle_cap`,
   ``ankle_margin``; standing with both feet down never needed it, and the committed demos stay reproducible).

While walking the IK's upper body is the low-passed upper-body joint *targets* (``upper_body_input``), the
feed-forward is the inverse dynamics of the IK motion including that upper body (``upper_body_dynamics``),
and the CoM acceleration it asks for cancels the ZMP shift of the motion's angular-momentum rate
(``momentum_gain``), and the IK's pelvis counter-rotates against the upper body's own angular momentum
(:mod:`~trajbooster_g1.workers.model_based.counter_rotation`, ``counter_rotation_gain``); standing, the IK
takes the measured upper body and the feed-forward is static.

Without the ``"walk"`` / ``"turn"`` capabilities the command limits of vx, vy and vyaw are ``(0, 0)``, so a
velocity command is refused by :meth:`WorkerBase.check_command` with a message naming the field.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import ClassVar

import numpy as np

from trajbooster.core.rotations import matrix_to_rotvec, quat_to_matrix, to_heading_frame, xyzw_to_wxyz
from trajbooster_g1.robot import names
from trajbooster_g1.sim.observation import Observation
from trajbooster_g1.workers.base import CommandError, CommandLimits, WorkerBase, WorkerNeeds, WorkerOutput
from trajbooster_g1.workers.calibration import load_calibration
from trajbooster_g1.workers.model_based.ankle_cap import cap_ankle_targets
from trajbooster_g1.workers.model_based.config import ModelBasedConfig
from trajbooster_g1.workers.model_based.counter_rotation import counter_rotation_rate, tilted
from trajbooster_g1.workers.model_based.gait import GaitParams
from trajbooster_g1.workers.model_based.leg_ik import LegIK, rot_z, yaw_of
from trajbooster_g1.workers.model_based.preview import GRAVITY, momentum_acceleration
from trajbooster_g1.workers.model_based.walking import Locomotion, clip_zmp

_ANKLE_PITCH = [names.LEG_JOINTS.index(f"{s}_ankle_pitch_joint") for s in names.SIDES]
_ANKLE_ROLL = [names.LEG_JOINTS.index(f"{s}_ankle_roll_joint") for s in names.SIDES]
_HIP = [[names.LEG_JOINTS.index(f"{s}_hip_{a}_joint") for a in ("pitch", "roll", "yaw")] for s in names.SIDES]
_LEG_KP = np.array([names.pd_gains(j)[0] for j in names.LEG_JOINTS])
_LEG_KD = np.array([names.pd_gains(j)[1] for j in names.LEG_JOINTS])
"""The robot's leg damping gains (Nm s/rad), for the velocity feed-forward."""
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
        if c.walking and not c.min_walk_height <= c.max_walk_height:
            raise ValueError(f"model_based: min_walk_height {c.min_walk_height} must not exceed max_walk_height "
                             f"{c.max_walk_height}")
        self._weights = np.ones(18)
        self._weights[:12] = 10.0
        self._weights[16] = c.pitch_weight
        if c.walking:
            self.capabilities = frozenset({"squat", "walk", "turn"})
        self.gait_params = GaitParams(single_support=c.single_support, double_support=c.double_support,
                                      swing_height=c.swing_height, max_adjust=c.max_adjust,
                                      swing_margin=c.swing_margin, min_width=c.min_width)
        self._num_envs = 0
        self._calibration = None
        self.loco: Locomotion | None = None
        self._obs_cols: dict[tuple[str, ...], tuple[np.ndarray, np.ndarray]] = {}
        self._q_idx: dict[tuple[str, ...], np.ndarray] = {}

    @property
    def command_limits(self) -> CommandLimits:
        """Height in ``[min_height, max_height]``; velocities ``+-max_v*`` when walking, else 0; the dead band of
        the calibration file, when one is set."""
        c = self.config
        if self._calibration is None:
            self._calibration = load_calibration(c.calibration) if c.calibration is not None else False
        band = self._calibration.dead_band if self._calibration else (0.0, 0.0, 0.0)
        if not c.walking:
            return CommandLimits(height=(c.min_height, c.max_height))
        return CommandLimits(vx=(-c.max_vx, c.max_vx), vy=(-c.max_vy, c.max_vy), vyaw=(-c.max_vyaw, c.max_vyaw),
                             height=(c.min_height, c.max_height), walk_height=c.min_walk_height, dead_band=band)

    @classmethod
    def declared_needs(cls, config: ModelBasedConfig) -> WorkerNeeds:
        """Any control period, no held joints (it balances whatever the waist does); the calibrated height
        offset when a calibration file is set."""
        if config.calibration is None:
            return WorkerNeeds()
        return WorkerNeeds(height_offset=load_calibration(config.calibration).height_offset)

    @classmethod
    def check_config(cls, config: ModelBasedConfig) -> list[tuple[str, str]]:
        if config.calibration is not None:
            try:
                load_calibration(config.calibration)
            except ValueError as exc:
                return [("calibration", str(exc))]
        return []

    def check_command(self, command: np.ndarray, num_envs: int | None = None) -> np.ndarray:
        """The base checks, and (walking) no velocity command below ``min_walk_height``."""
        command = super().check_command(command, num_envs)
        if self.config.walking:
            low = np.any(command[:, :3] != 0.0, axis=1) & (command[:, 3] < self.config.min_walk_height)
            if low.any():
                env = int(np.flatnonzero(low)[0])
                raise CommandError(
                    f"worker command of env {env}: walking (vx, vy, vyaw = {command[env, :3].tolist()}) needs "
                    f"height >= min_walk_height {self.config.min_walk_height}, got height={command[env, 3]:.4g}")
        return command

    def stepping(self, num_envs: int) -> np.ndarray:
        """Environments whose gait is active (walking, or finishing its last steps)."""
        if self.loco is None or self._num_envs != num_envs:
            return np.zeros(num_envs, bool)
        return self.loco.walking.copy()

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
            self.floor[i] = self.stance_pos[i, 0, 2]
            self._since_reset[i] = 0.0
            self.walk_cmd[i] = 0.0
            # a restart mid-step must not keep the gait's foot loads (one foot carrying all: it fell at ~1 s)
            self.support[i] = 0.5
            self.com_vel_ref[i] = 0.0
            self.counter_rot[i] = 0.0
            if self.config.walking:
                feet = np.column_stack([pos[:, :2], [yaw_of(r) for r in self.stance_rot[i]]])
                self.loco.reset_env(i, feet, self.com_ref[i])
        for _ in range(self.config.ik_iterations_reset):
            self._ik_step(ids)
        for i in ids:
            ik.reset_motion(i)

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
        self.floor = np.zeros(n)
        self._since_reset = np.zeros(n)
        self.walk_cmd = np.zeros((n, 3))
        self.com_vel_ref = np.zeros((n, 2))
        self.counter_rot = np.zeros((n, 3))   # pelvis tilt of the counter-rotation, heading frame (rad)
        self.loco = Locomotion(n, self.gait_params) if self.config.walking else None

    def _q_index(self, joint_names: tuple[str, ...]) -> np.ndarray:
        """IK ``q`` indices of observed joints (cached per joint tuple, looked up every step)."""
        if joint_names not in self._q_idx:
            self._q_idx[joint_names] = self.ik.q_index(joint_names)
        return self._q_idx[joint_names]

    def _columns(self, obs: Observation) -> tuple[np.ndarray, np.ndarray]:
        """Observation columns and IK ``q`` indices of every observed joint that is not a leg joint."""
        key = obs.joint_names
        if key not in self._obs_cols:
            upper = tuple(n for n in key if n not in names.LEG_JOINTS)
            self._obs_cols[key] = (np.array([key.index(n) for n in upper]), self.ik.q_index(upper))
        return self._obs_cols[key]

    # control ---------------------------------------------------------------------------------------
    def _ik_step(self, ids: np.ndarray) -> None:
        pelvis_z = self.floor + self.h_ref + self.h_int
        pelvis_rot = rot_z(self.heading)
        if self.loco is not None and self.config.counter_rotation_gain > 0:
            pelvis_rot = tilted(pelvis_rot, self.counter_rot)
        self.ik.step(self.stance_pos, self.stance_rot, self.com_ref, pelvis_z, pelvis_rot, envs=ids)

    def _act(self, obs: Observation, command: np.ndarray, dt: float) -> WorkerOutput:
        n = obs.num_envs
        if n != self._num_envs:
            raise RuntimeError(f"model_based worker was reset for {self._num_envs} environments, got {n}; "
                               "call reset(num_envs, obs=obs) first")
        c, ik = self.config, self.ik
        ids = np.arange(n)
        obs_idx, ik_idx = self._columns(obs)
        # Walking envs low-pass the upper body (targets or measured): the feed-forward differentiates the IK motion.
        mix = np.where(self.loco.walking, c.upper_body_filter, 1.0)[:, None] if self.loco is not None else 1.0
        upper = obs.joint_pos[:, obs_idx]
        if self.loco is not None and c.upper_body_input == "target" and self.loco.walking.any():
            if obs.joint_target is None:
                raise ValueError("model_based worker: upper_body_input 'target' needs observations with "
                                 "joint_target; this observation has none")
            upper = np.where(self.loco.walking[:, None], obs.joint_target[:, obs_idx], upper)
        ik.q[:, ik_idx] += mix * (upper - ik.q[:, ik_idx])
        step = c.height_rate * dt
        h_cmd = command[:, 3]
        if self.loco is not None:
            # Stopping steps (gait still running, velocity command zero) keep the walking height: a squat
            # command waits until the last step has ended (squatting on one foot fell in 5 of 32 static
            # retargeting episodes; lowering only to min_walk_height while stopping from 0.2 m/s fell too).
            moving = np.any(command[:, :3] != 0.0, axis=1)
            stopping = self.loco.walking & ~moving
            h_cmd = np.where(stopping, np.maximum(h_cmd, self.h_ref), h_cmd)
            # ... and no step is taken above max_walk_height (nearly straight knees: see the config)
            h_cmd = np.where(self.loco.walking | moving, np.minimum(h_cmd, c.max_walk_height), h_cmd)
        self.h_ref += np.clip(h_cmd - self.h_ref, -step, step)
        h_err = self.h_ref - (obs.base_pos[:, 2] - self.floor)
        self.h_int = np.clip(self.h_int + c.height_ki * h_err * dt, -_MAX_HEIGHT_INTEGRAL, _MAX_HEIGHT_INTEGRAL)
        support_mid = self.stance_pos[:, :, :2].mean(axis=1)
        com_step = c.com_rate * dt
        self.com_ref += np.clip(support_mid - self.com_ref, -com_step, com_step)
        self.com_vel_ref[:] = 0.0
        if self.loco is not None:
            self._obs, self._dt = obs, dt
            self._walk(command)
            if c.counter_rotation_gain > 0:
                self._counter_rotate(dt)
        self._ik_step(ids)
        q_leg = ik.q[:, ik.leg_q].copy()
        # Measured CoM relative to the measured supporting feet (robust to foot slip).
        slip = self._slip(obs)
        if self.loco is not None:
            ik.track_motion(dt, upper_body=c.upper_body_dynamics)
        acc = self._dcm_acceleration(obs, slip) if self.loco is not None and self.loco.walking.any() else None
        if self.loco is None:
            tau = ik.feedforward(self.support) if c.feedforward else None
        else:
            if acc is not None:   # the IK motion already carries the planned CoM acceleration
                acc = acc - self.loco.lip[:, :, 2] * self.loco.walking[:, None]
            tau = self._tracking_feedforward(ik.feedforward(self.support, com_acc=acc, dynamic=self.loco.walking))

        # Ankle feedback on the measured CoM, in the heading frame of the stance.
        ex, ey = to_heading_frame(obs.com_pos[:, :2] - self.com_ref - slip, self.heading).T
        vx, vy = to_heading_frame(obs.com_vel[:, :2] - self.com_vel_ref, self.heading).T
        gain = np.where(self.support.min(axis=1) < 1e-3, c.single_support_gain, 1.0)
        kd = c.com_kd
        if self.loco is not None and c.walk_com_kd is not None:
            kd = np.where(self.loco.walking, c.walk_com_kd, c.com_kd)
        d_pitch = np.clip(gain * (c.com_kp * ex + kd * vx), -_MAX_FEEDBACK, _MAX_FEEDBACK)
        d_roll = np.clip(-gain * c.roll_scale * (c.com_kp * ey + kd * vy), -_MAX_FEEDBACK, _MAX_FEEDBACK)
        on = self.support > 1e-3
        q_leg[:, _ANKLE_PITCH] += d_pitch[:, None] * on
        q_leg[:, _ANKLE_ROLL] += d_roll[:, None] * on
        if self.loco is not None and self.loco.walking.any() and c.attitude_feedback:
            q_leg += self._attitude_correction(obs, on)
        if c.ankle_margin is not None and self.loco is not None:
            q_leg = cap_ankle_targets(q_leg, tau, obs.q(names.LEG_JOINTS), obs.qd(names.LEG_JOINTS),
                                      obs.foot_force, _LEG_KP, _LEG_KD, margin=c.ankle_margin)
        return WorkerOutput(q_target=q_leg, tau_ff=tau)


    def _slip(self, obs: Observation) -> np.ndarray:
        """``(N, 2)`` offset of the measured supporting feet from the planned ones (world, m)."""
        share = self.support / self.support.sum(axis=1, keepdims=True)
        return np.einsum("ns,nsk->nk", share, obs.foot_pos[:, :, :2] - self.stance_pos[:, :, :2])

    def _dcm_acceleration(self, obs: Observation, slip: np.ndarray) -> np.ndarray:
        """``(N, 2)`` CoM acceleration for the feed-forward of walking envs (0 for standing ones).

        The desired ZMP is the planned one moved by ``dcm_gain`` times the error of the measured divergent
        component of motion ``xi = c + c' / omega``, kept inside the support; the acceleration is what the
        pendulum at the planned CoM needs for that ZMP.
        """
        loco = self.loco
        omega = np.sqrt(GRAVITY / np.maximum(loco.com_height, 0.1))[:, None]
        xi_err = (obs.com_pos[:, :2] - slip - self.com_ref) + (obs.com_vel[:, :2] - self.com_vel_ref) / omega
        p_des = clip_zmp(loco.zmp() + self.config.dcm_gain * xi_err, self._feet_xyyaw(), self.support)
        acc = omega ** 2 * (self.com_ref - p_des)
        acc[~loco.walking] = 0.0
        if self.config.momentum_gain > 0:   # the IK motion's angular momentum moves the ZMP too
            w = np.flatnonzero(loco.walking)
            acc[w] += self.config.momentum_gain * momentum_acceleration(
                self.ik.angular_momentum_rate(w), self.ik.mass, loco.com_height[w])
        return acc

    def _counter_rotate(self, dt: float) -> None:
        """Advance the pelvis counter-rotation (:attr:`counter_rot`) of every environment by one period."""
        c, w = self.config, np.flatnonzero(self.loco.walking)
        rate = np.zeros_like(self.counter_rot)
        if len(w):
            momentum, inertia = self.ik.upper_body_momentum(w)
            rate[w] = counter_rotation_rate(momentum, inertia, self.heading[w], c.counter_rotation_gain)
        self.counter_rot += dt * (rate - self.counter_rot / c.counter_rotation_time)
        np.clip(self.counter_rot, -c.max_counter_rotation, c.max_counter_rotation, out=self.counter_rot)

    def _attitude_correction(self, obs: Observation, on: np.ndarray) -> np.ndarray:
        """``(N, 12)`` hip offsets of walking envs for the measured pelvis attitude error (rad).

        With the pelvis rotated by ``e`` (roll, pitch, yaw in the heading frame) from the IK pelvis, a
        supporting hip turns by ``attitude_gain * e`` to turn the pelvis back and a swing hip by
        ``attitude_swing_gain * e``.
        """
        out = np.zeros((obs.num_envs, 12))
        gain = np.where(on, self.config.attitude_gain, self.config.attitude_swing_gain)          # (N, 2)
        w = np.flatnonzero(self.loco.walking)
        if not len(w):
            return out
        r_meas = quat_to_matrix(obs.base_quat[w])
        r_ik = quat_to_matrix(xyzw_to_wxyz(self.ik.q[w, 3:7]))    # Pinocchio's base quaternion is xyzw
        world = matrix_to_rotvec(r_meas @ np.swapaxes(r_ik, -1, -2))                             # (k, 3)
        e = np.einsum("kji,kj->ki", rot_z(self.heading[w]), world)[:, [1, 0, 2]]                 # heading frame
        for s in range(2):
            out[w[:, None], _HIP[s]] = gain[w, s, None] * e
        return out

    def _tracking_feedforward(self, tau: np.ndarray) -> np.ndarray:
        """Add, for walking envs, the PD law's missing velocity term ``kd qd*`` (``qd*`` the IK joint speed)."""
        w = self.loco.walking
        tau[w] += _LEG_KD * self.ik.v[np.ix_(w, self.ik.leg_v)]
        return tau

    def _feet_xyyaw(self) -> np.ndarray:
        yaw = np.arctan2(self.stance_rot[:, :, 1, 0], self.stance_rot[:, :, 0, 0])
        return np.concatenate([self.stance_pos[:, :, :2], yaw[..., None]], axis=2)

    def _walk(self, command: np.ndarray) -> None:
        """Advance the gaits; walking environments take feet, support, heading and CoM reference from them."""
        loco, ik = self.loco, self.ik
        q_idx = self._q_index(self._obs.joint_names)

        def measure(i: int, side: int) -> np.ndarray:
            o = self._obs
            return ik.measured_sole(i, o.base_pos[i], o.base_quat[i], o.joint_pos[i], q_idx, side)

        com_meas = np.stack([self._obs.com_pos[:, :2] - self._slip(self._obs), self._obs.com_vel[:, :2]], axis=1)
        self._since_reset += self._dt
        target = command[:, :3] * (self._since_reset >= self.config.settle_time)[:, None]
        rate = np.array(self.config.command_rate) * self._dt
        self.walk_cmd += np.clip(target - self.walk_cmd, -rate, rate)
        walk_cmd = np.where(np.abs(self.walk_cmd) < 1e-3, 0.0, self.walk_cmd)
        walk_cmd[np.all(target == 0.0, axis=1) & np.all(np.abs(self.walk_cmd) < 0.02, axis=1)] = 0.0
        moved = loco.step(walk_cmd, self.com_ref, ik.com[:, 2] - self.floor, measure, com_meas,
                          self.config.capture_gain, self.config.capture_horizon)
        for i, rot, shift in moved:
            ik.transform_base(i, rot, shift)
            self.com_vel_ref[i] = rot @ self.com_vel_ref[i]
        w = loco.walking
        if not w.any():
            return
        feet, lift, support = loco.feet()
        self.stance_pos[w, :, :2] = feet[w, :, :2]
        self.stance_pos[w, :, 2] = self.floor[w, None] + lift[w]
        self.stance_rot[w] = rot_z(feet[w, :, 2])
        yaw = feet[w, :, 2]
        self.heading[w] = np.arctan2(np.sin(yaw).sum(axis=1), np.cos(yaw).sum(axis=1))   # mean of the two yaws
        self.support[w] = support[w]
        self.com_ref[w] = loco.lip[w, :, 0]
        self.com_vel_ref[w] = loco.lip[w, :, 1]


def _mean_angle(a: float, b: float) -> float:
    return float(np.arctan2(np.sin(a) + np.sin(b), np.cos(a) + np.cos(b)))
