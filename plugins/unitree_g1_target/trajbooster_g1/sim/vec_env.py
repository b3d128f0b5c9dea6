"""N independent G1 environments sharing one read-only MjModel, each with its own MjData and RNG.

Timing: physics at ``1 / model.timestep`` (default 200 Hz), control at ``1 / control_dt`` (default 50 Hz);
each :meth:`VecSim.step` runs ``control_dt / timestep`` physics steps with fixed actuator inputs.

Actuation: every joint is driven by the model's PD actuator ``clip(kp (ctrl - q) - kd qd, +-effort)``.
:meth:`VecSim.set_targets` takes joint position targets ``q*`` and optional feed-forward torques ``tau``
and writes ``ctrl = q* + tau / kp``, so the applied force is ``clip(kp (q* - q) - kd qd + tau, +-effort)``:
the PD-torque-plus-feed-forward law clipped to effort limits, evaluated inside every physics step.
"""

from __future__ import annotations

from collections.abc import Sequence

import mujoco
import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from trajbooster_g1.robot import names
from trajbooster_g1.robot.mj_model import MjModelOptions, compiled_model
from trajbooster_g1.sim.observation import Observation


class SimConfig(BaseModel):
    """Settings of the vectorised simulation.

    Attributes:
        model: MuJoCo model options (contact geometry, armature, effort limits, physics time step).
        control_dt: Control period (s); must be a whole multiple of ``model.timestep``.
        fall_height: A pelvis below this height (m) counts as a fall.
        fall_gravity_xy: ``|projected gravity_xy|`` above this counts as a fall (0.8 ~ 53 deg tilt).
        init_joint_noise: Standard deviation (rad) of per-env noise added to the standing pose on reset.
    """

    model_config = ConfigDict(extra="forbid", frozen=True)

    model: MjModelOptions = Field(default_factory=MjModelOptions)
    control_dt: float = Field(0.02, gt=0.0)
    fall_height: float = Field(0.2, ge=0.0)
    fall_gravity_xy: float = Field(0.8, gt=0.0, le=1.0)
    init_joint_noise: float = Field(0.0, ge=0.0)

    @property
    def substeps(self) -> int:
        """Physics steps per control step."""
        n = self.control_dt / self.model.timestep
        if abs(n - round(n)) > 1e-6 or round(n) < 1:
            raise ValueError(f"control_dt {self.control_dt} is not a multiple of timestep {self.model.timestep}")
        return int(round(n))


class VecSim:
    """``num_envs`` G1 environments.

    Args:
        num_envs: Number of environments ``N``.
        config: Simulation settings.

    Attributes:
        model: The shared, read-only MjModel.
        datas: One MjData per environment.
        joint_names: Actuated joints in column order of targets and observations (:data:`names.ALL_JOINTS`).
        kp, kd: ``(J,)`` PD gains per joint, read from the model.
    """

    def __init__(self, num_envs: int, config: SimConfig | None = None):
        if num_envs < 1:
            raise ValueError(f"num_envs must be >= 1, got {num_envs}")
        self.config = config or SimConfig()
        self.substeps = self.config.substeps
        self.model = compiled_model(self.config.model)
        self.datas = [mujoco.MjData(self.model) for _ in range(num_envs)]
        m = self.model
        self.joint_names = names.ALL_JOINTS
        self._qadr = np.array([m.joint(n).qposadr[0] for n in self.joint_names])
        self._vadr = np.array([m.joint(n).dofadr[0] for n in self.joint_names])
        act = [m.actuator(i).name for i in range(m.nu)]
        if tuple(act) != self.joint_names:
            raise RuntimeError("actuator order does not match ALL_JOINTS; rebuild the model")
        self.kp = m.actuator_gainprm[:, 0].copy()
        self.kd = -m.actuator_biasprm[:, 2].copy()
        self.effort = m.actuator_forcerange[:, 1].copy()
        self.lower = m.jnt_range[[m.joint(n).id for n in self.joint_names], 0].copy()
        self.upper = m.jnt_range[[m.joint(n).id for n in self.joint_names], 1].copy()
        self.default_q = names.default_pose(self.joint_names)
        self._pelvis = m.body(names.PELVIS_BODY).id
        self.fixed_base = self.config.model.fixed_base
        self._imu = m.site(names.IMU_SITE).id
        self._ee = [m.site(s).id for s in names.EE_SITES]
        self._feet_sites = [m.site(f"{s}_foot").id for s in names.SIDES]
        self._gyro_adr = m.sensor_adr[m.sensor("imu_gyro").id]
        foot_bodies = [m.body(b).id for b in names.FOOT_BODIES]
        self._geom_foot = np.full(m.ngeom, -1)
        for side, b in enumerate(foot_bodies):
            self._geom_foot[m.geom_bodyid == b] = side
        torso = {m.body(names.TORSO_BODY).id, self._pelvis}
        self._geom_torso = np.isin(m.geom_bodyid, list(torso))
        self._floor = m.geom("floor").id
        n = num_envs
        self.q_target = np.tile(self.default_q, (n, 1))
        self.tau_ff = np.zeros((n, len(self.joint_names)))
        self.rngs = [np.random.default_rng(i) for i in range(n)]
        self.standing_height = self._standing_height()
        self.reset()

    @property
    def num_envs(self) -> int:
        """Number of environments."""
        return len(self.datas)

    @property
    def dt(self) -> float:
        """Control period (s)."""
        return self.substeps * self.model.opt.timestep

    def joint_index(self, joint_names: Sequence[str]) -> np.ndarray:
        """Column indices of ``joint_names`` in :attr:`joint_names`."""
        out = []
        for j in joint_names:
            try:
                out.append(self.joint_names.index(j))
            except ValueError:
                raise KeyError(f"joint {j!r} not in the G1 sim; joints are {list(self.joint_names)}") from None
        return np.array(out, dtype=np.int64)

    def _standing_height(self) -> float:
        d = mujoco.MjData(self.model)
        d.qpos[self._qadr] = self.default_q
        mujoco.mj_kinematics(self.model, d)
        base_z = d.xpos[self._pelvis][2] if self.fixed_base else 0.0
        return float(base_z - min(d.site_xpos[s][2] for s in self._feet_sites))

    # state ---------------------------------------------------------------------------------------
    def reset(self, seeds: Sequence[int] | None = None, env_ids: Sequence[int] | None = None,
              joints: dict[str, float] | None = None) -> Observation:
        """Put environments back in the default standing pose, feet on the floor, at rest.

        Args:
            seeds: One seed per reset environment (re-seeds its RNG); None keeps the current RNGs.
            env_ids: Environments to reset; all when None.
            joints: Joint values by name that replace the default pose.

        Returns:
            The observation of all environments.
        """
        ids = list(range(self.num_envs)) if env_ids is None else list(env_ids)
        if seeds is not None:
            if len(seeds) != len(ids):
                raise ValueError(f"got {len(seeds)} seeds for {len(ids)} environments")
            for i, s in zip(ids, seeds, strict=True):
                self.rngs[i] = np.random.default_rng(int(s))
        q0 = self.default_q.copy()
        if joints:
            q0[self.joint_index(list(joints))] = list(joints.values())
        for i in ids:
            d = self.datas[i]
            mujoco.mj_resetData(self.model, d)
            q = q0.copy()
            if self.config.init_joint_noise > 0:
                q += self.rngs[i].normal(0.0, self.config.init_joint_noise, q.shape)
                q = np.clip(q, self.lower, self.upper)
            d.qpos[self._qadr] = q
            if not self.fixed_base:
                d.qpos[:3] = [0.0, 0.0, 0.0]
                d.qpos[3:7] = [1.0, 0.0, 0.0, 0.0]
                mujoco.mj_kinematics(self.model, d)
                d.qpos[2] = -min(d.site_xpos[s][2] for s in self._feet_sites)
            self.q_target[i] = q
            self.tau_ff[i] = 0.0
            mujoco.mj_forward(self.model, d)
        return self.observe()

    def set_targets(self, q_target: np.ndarray, joint_names: Sequence[str] | None = None,
                    tau_ff: np.ndarray | None = None, env_ids: Sequence[int] | None = None) -> None:
        """Set PD position targets (and feed-forward torques) for the next steps.

        Args:
            q_target: ``(n, K)`` joint position targets (rad) for ``n`` environments.
            joint_names: The ``K`` joints; all of :attr:`joint_names` when None. Others keep their targets.
            tau_ff: ``(n, K)`` feed-forward torques (Nm) for the same joints; None sets them to zero.
            env_ids: The ``n`` environments; all when None.
        """
        ids = np.arange(self.num_envs) if env_ids is None else np.asarray(env_ids)
        cols = np.arange(len(self.joint_names)) if joint_names is None else self.joint_index(joint_names)
        q_target = np.asarray(q_target, dtype=float)
        if q_target.shape != (len(ids), len(cols)):
            raise ValueError(f"q_target must be {(len(ids), len(cols))}, got {q_target.shape}")
        if not np.all(np.isfinite(q_target)):
            raise ValueError("q_target holds NaN or inf")
        self.q_target[np.ix_(ids, cols)] = q_target
        if tau_ff is None:
            self.tau_ff[np.ix_(ids, cols)] = 0.0
        else:
            tau_ff = np.asarray(tau_ff, dtype=float)
            if tau_ff.shape != q_target.shape:
                raise ValueError(f"tau_ff must be {q_target.shape}, got {tau_ff.shape}")
            self.tau_ff[np.ix_(ids, cols)] = tau_ff

    def step(self) -> Observation:
        """Advance every environment by one control period and return the new observation."""
        ctrl = self.q_target + self.tau_ff / self.kp
        for i, d in enumerate(self.datas):
            d.ctrl[:] = ctrl[i]
            mujoco.mj_step(self.model, d, nstep=self.substeps)
        return self.observe()

    def push(self, env_ids: Sequence[int], delta_vel: np.ndarray) -> None:
        """Add ``(n, 3)`` world-frame linear velocity (m/s) to the pelvis of the given environments."""
        if self.fixed_base:
            raise RuntimeError("push() needs a free-floating base (model.fixed_base is True)")
        delta_vel = np.asarray(delta_vel, dtype=float).reshape(len(env_ids), 3)
        for i, dv in zip(env_ids, delta_vel, strict=True):
            self.datas[i].qvel[:3] += dv

    # observation ---------------------------------------------------------------------------------
    def observe(self) -> Observation:
        """Batched observation of all environments (see :class:`Observation`)."""
        n, j = self.num_envs, len(self.joint_names)
        out = {k: np.zeros(s) for k, s in (
            ("time", (n,)), ("base_pos", (n, 3)), ("base_quat", (n, 4)), ("base_lin_vel", (n, 3)),
            ("base_ang_vel", (n, 3)), ("gyro", (n, 3)), ("projected_gravity", (n, 3)),
            ("joint_pos", (n, j)), ("joint_vel", (n, j)), ("ee_pos", (n, 2, 3)), ("ee_quat", (n, 2, 4)),
            ("foot_pos", (n, 2, 3)), ("foot_force", (n, 2)), ("com_pos", (n, 3)), ("com_vel", (n, 3)))}
        foot_contact = np.zeros((n, 2), bool)
        torso_contact = np.zeros(n, bool)
        force6 = np.zeros(6)
        for i, d in enumerate(self.datas):
            out["time"][i] = d.time
            if self.fixed_base:
                out["base_pos"][i] = d.xpos[self._pelvis]
                out["base_quat"][i] = d.xquat[self._pelvis]
            else:
                out["base_pos"][i] = d.qpos[:3]
                out["base_quat"][i] = d.qpos[3:7]
                out["base_lin_vel"][i] = d.qvel[:3]
                out["base_ang_vel"][i] = d.qvel[3:6]  # free joint angular velocity is in the body frame
            out["gyro"][i] = d.sensordata[self._gyro_adr:self._gyro_adr + 3]
            rot = d.xmat[self._pelvis].reshape(3, 3)
            out["projected_gravity"][i] = -rot[2]  # R^T @ (0, 0, -1)
            out["joint_pos"][i] = d.qpos[self._qadr]
            out["joint_vel"][i] = d.qvel[self._vadr]
            for h, s in enumerate(self._ee):
                out["ee_pos"][i, h] = d.site_xpos[s]
                mujoco.mju_mat2Quat(out["ee_quat"][i, h], d.site_xmat[s])
            for h, s in enumerate(self._feet_sites):
                out["foot_pos"][i, h] = d.site_xpos[s]
            out["com_pos"][i] = d.subtree_com[1]
            out["com_vel"][i] = _com_velocity(self.model, d)
            for c in range(d.ncon):
                g1, g2 = d.contact.geom[c]
                other = g2 if g1 == self._floor else g1 if g2 == self._floor else -1
                if other < 0:
                    continue
                side = self._geom_foot[other]
                if side >= 0:
                    foot_contact[i, side] = True
                    mujoco.mj_contactForce(self.model, d, c, force6)
                    out["foot_force"][i, side] += abs(force6[0])
                elif self._geom_torso[other]:
                    torso_contact[i] = True
        return Observation(joint_names=self.joint_names, foot_contact=foot_contact,
                           torso_contact=torso_contact, **out)

    def fallen(self, obs: Observation | None = None) -> tuple[np.ndarray, list[str | None]]:
        """Fall detection: pelvis below ``fall_height``, ``|gravity_xy| > fall_gravity_xy`` or torso contact.

        Returns:
            ``(N,)`` bool and, per environment, the reason (None when standing).
        """
        obs = obs if obs is not None else self.observe()
        low = obs.base_pos[:, 2] < self.config.fall_height
        tilt = np.linalg.norm(obs.projected_gravity[:, :2], axis=1) > self.config.fall_gravity_xy
        reasons: list[str | None] = []
        for i in range(obs.num_envs):
            if obs.torso_contact[i]:
                reasons.append("torso contact")
            elif tilt[i]:
                reasons.append(f"tilted: |gravity_xy| > {self.config.fall_gravity_xy}")
            elif low[i]:
                reasons.append(f"pelvis below {self.config.fall_height} m")
            else:
                reasons.append(None)
        return low | tilt | obs.torso_contact, reasons


def _com_velocity(model: mujoco.MjModel, d: mujoco.MjData) -> np.ndarray:
    """Whole-body CoM velocity (world, m/s) from the root subtree's linear momentum."""
    # subtree_linvel of body 1 (pelvis, root of the robot) is computed by mj_subtreeVel.
    mujoco.mj_subtreeVel(model, d)
    return d.subtree_linvel[1].copy()
