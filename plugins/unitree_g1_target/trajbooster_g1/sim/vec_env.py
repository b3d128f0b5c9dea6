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
        model: A compiled model to use instead of the one ``config.model`` builds: the G1 with extra bodies
            after it (a task scene: supports, objects), its joints named as :data:`names.ALL_JOINTS`, the
            pelvis free joint first in ``qpos``. Extra bodies are left to the caller on reset.

    Attributes:
        model: The shared, read-only MjModel.
        datas: One MjData per environment.
        joint_names: Actuated joints in column order of targets and observations (:data:`names.ALL_JOINTS`).
        kp, kd: ``(J,)`` PD gains per joint, read from the model.
    """

    def __init__(self, num_envs: int, config: SimConfig | None = None, model: mujoco.MjModel | None = None):
        if num_envs < 1:
            raise ValueError(f"num_envs must be >= 1, got {num_envs}")
        self.config = config or SimConfig()
        self.substeps = self.config.substeps
        self.model = compiled_model(self.config.model) if model is None else model
        self.datas = [mujoco.MjData(self.model) for _ in range(num_envs)]
        self._field_views: dict[str, list[np.ndarray]] | None = None
        m = self.model
        self.joint_names = names.ALL_JOINTS
        self._column = {n: i for i, n in enumerate(self.joint_names)}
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
        self._ee = np.array([m.site(s).id for s in names.EE_SITES])
        self._feet_sites = np.array([m.site(f"{s}_foot").id for s in names.SIDES])
        self._gyro_adr = m.sensor_adr[m.sensor("imu_gyro").id]
        self._ee_quat_adr = np.array([m.sensor_adr[m.sensor(f"{s}_quat").id] for s in names.EE_SITES])
        self._com_vel_adr = m.sensor_adr[m.sensor("com_vel").id]
        self._pyramidal = m.opt.cone == mujoco.mjtCone.mjCONE_PYRAMIDAL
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
        try:
            return np.array([self._column[j] for j in joint_names], dtype=np.int64)
        except KeyError as exc:
            raise KeyError(f"joint {exc.args[0]!r} not in the G1 sim; joints are {list(self.joint_names)}") from None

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
        rows = slice(None) if env_ids is None else np.asarray(env_ids)
        cols = slice(None) if joint_names is None else self.joint_index(joint_names)
        n = self.num_envs if env_ids is None else len(rows)
        k = len(self.joint_names) if joint_names is None else len(cols)
        at = np.ix_(rows, cols) if env_ids is not None and joint_names is not None else (rows, cols)
        q_target = np.asarray(q_target, dtype=float)
        if q_target.shape != (n, k):
            raise ValueError(f"q_target must be {(n, k)}, got {q_target.shape}")
        if not np.all(np.isfinite(q_target)):
            raise ValueError("q_target holds NaN or inf")
        self.q_target[at] = q_target
        if tau_ff is None:
            self.tau_ff[at] = 0.0
        else:
            tau_ff = np.asarray(tau_ff, dtype=float)
            if tau_ff.shape != q_target.shape:
                raise ValueError(f"tau_ff must be {q_target.shape}, got {tau_ff.shape}")
            self.tau_ff[at] = tau_ff

    def step(self, skip: np.ndarray | None = None) -> Observation:
        """Advance every environment by one control period and return the new observation.

        Args:
            skip: ``(N,)`` bool, environments left as they are (e.g. finished episodes waiting for their batch):
                their physics is not stepped and their observation repeats.
        """
        ctrl = self.q_target + self.tau_ff / self.kp
        views = self._views()["ctrl"]
        for i, d in enumerate(self.datas):
            if skip is not None and skip[i]:
                continue
            views[i][:] = ctrl[i]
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
        n = self.num_envs
        # Fields are gathered with one np.stack over per-environment views of the MjData buffers (they
        # never move): per-environment element reads from Python cost ~1 us each and dominated this method.
        # The views themselves are made once (each attribute access builds a new array object).
        v = self._views()
        qpos, qvel = np.stack(v["qpos"]), np.stack(v["qvel"])
        xmat = np.stack(v["xmat"])
        site_xpos = np.stack(v["site_xpos"])
        sensors = np.stack(v["sensordata"])
        out = {"time": np.array([d.time for d in self.datas]),
               "gyro": sensors[:, self._gyro_adr:self._gyro_adr + 3],
               "projected_gravity": -xmat[:, 6:9],  # R^T @ (0, 0, -1)
               "joint_pos": qpos[:, self._qadr], "joint_vel": qvel[:, self._vadr],
               "ee_pos": site_xpos[:, self._ee], "foot_pos": site_xpos[:, self._feet_sites],
               "ee_quat": sensors[:, self._ee_quat_adr[:, None] + np.arange(4)],
               "com_pos": np.stack(v["com"]),
               "com_vel": sensors[:, self._com_vel_adr:self._com_vel_adr + 3],
               "joint_target": self.q_target.copy()}
        if self.fixed_base:
            out["base_pos"] = np.stack(v["base_pos"])
            out["base_quat"] = np.stack(v["base_quat"])
            out["base_lin_vel"], out["base_ang_vel"] = np.zeros((n, 3)), np.zeros((n, 3))
        else:
            out["base_pos"], out["base_quat"] = qpos[:, :3], qpos[:, 3:7]
            out["base_lin_vel"] = qvel[:, :3]
            out["base_ang_vel"] = qvel[:, 3:6]  # free joint angular velocity is in the body frame
        out["foot_contact"], out["foot_force"], out["torso_contact"] = self._contacts()
        return Observation(joint_names=self.joint_names, **out)

    def bias_forces(self) -> np.ndarray:
        """``(N, nv)`` MuJoCo bias forces ``qfrc_bias`` (gravity, Coriolis, centrifugal; N, N m) of every
        environment, by DoF address."""
        return np.stack(self._views()["qfrc_bias"])

    def _views(self) -> dict[str, list[np.ndarray]]:
        """Per-environment views of the MjData fields read or written every step (built on first use)."""
        if self._field_views is None:
            p = self._pelvis
            self._field_views = {
                "qpos": [d.qpos for d in self.datas], "qvel": [d.qvel for d in self.datas],
                "xmat": [d.xmat[p] for d in self.datas], "site_xpos": [d.site_xpos for d in self.datas],
                "sensordata": [d.sensordata for d in self.datas], "com": [d.subtree_com[1] for d in self.datas],
                "base_pos": [d.xpos[p] for d in self.datas], "base_quat": [d.xquat[p] for d in self.datas],
                "ctrl": [d.ctrl for d in self.datas], "qfrc_bias": [d.qfrc_bias for d in self.datas]}
        return self._field_views

    def _contacts(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Floor contacts of every environment: ``(N, 2)`` foot contact flags, ``(N, 2)`` foot normal forces
        (N) and ``(N,)`` torso contact flags.

        The contact lists of all environments are concatenated and classified in one pass; normal forces come
        from the constraint forces as ``mj_contactForce`` computes them (one Python call per contact, 8+ per
        environment and step, cost more than the rest of the observation): a pyramidal cone spans the normal
        with ``2 (dim - 1)`` edges, each carrying one unit of normal force per unit of edge force, so the normal
        force is the sum of the edge forces; an elliptic cone (and a frictionless contact) holds it in its first
        row. Contacts without constraint rows (``efc_address < 0``) carry nothing.
        """
        n = self.num_envs
        pairs, adr, dim, forces, counts, rows = [], [], [], [], [], []
        for d in self.datas:
            ncon = d.ncon
            counts.append(ncon)
            efc = d.efc_force
            # only environments with contacts add their constraint rows (joint limits have rows too)
            rows.append(len(efc) if ncon else 0)
            if not ncon:
                continue
            con = d.contact
            pairs.append(con.geom[:ncon])
            adr.append(con.efc_address[:ncon])
            dim.append(con.dim[:ncon])
            forces.append(efc)
        foot_contact, foot_force, torso_contact = np.zeros((n, 2), bool), np.zeros((n, 2)), np.zeros(n, bool)
        if not pairs:
            return foot_contact, foot_force, torso_contact
        pairs, adr, dim = np.concatenate(pairs), np.concatenate(adr), np.concatenate(dim)
        env = np.repeat(np.arange(n), counts)
        offset = np.repeat(np.cumsum(rows) - rows, counts)  # each environment's first row in the concatenation
        adr = np.where(adr >= 0, adr + offset, -1)
        other = np.where(pairs[:, 0] == self._floor, pairs[:, 1], np.where(pairs[:, 1] == self._floor, pairs[:, 0], -1))
        on_floor = other >= 0
        torso_contact[env[on_floor & self._geom_torso[other]]] = True
        side = np.where(on_floor, self._geom_foot[other], -1)
        feet = side >= 0
        env, side, adr, dim = env[feet], side[feet], adr[feet], dim[feet]
        foot_contact[env, side] = True
        efc = np.concatenate(forces + [np.zeros(1)])  # a trailing zero for padded / missing rows
        rows = np.where(dim > 1, 2 * (dim - 1), 1) if self._pyramidal else np.ones_like(dim)
        k = np.arange(rows.max(initial=1))
        idx = np.where((k < rows[:, None]) & (adr[:, None] >= 0), adr[:, None] + k, len(efc) - 1)
        np.add.at(foot_force, (env, side), np.abs(efc[idx].sum(axis=1)))
        return foot_contact, foot_force, torso_contact

    def fallen(self, obs: Observation | None = None) -> tuple[np.ndarray, list[str | None]]:
        """Fall detection: pelvis below ``fall_height``, ``|gravity_xy| > fall_gravity_xy`` or torso contact.

        Returns:
            ``(N,)`` bool and, per environment, the reason (None when standing).
        """
        obs = obs if obs is not None else self.observe()
        low = obs.base_pos[:, 2] < self.config.fall_height
        tilt = np.linalg.norm(obs.projected_gravity[:, :2], axis=1) > self.config.fall_gravity_xy
        fell = low | tilt | obs.torso_contact
        reasons: list[str | None] = [None] * obs.num_envs
        for i in np.flatnonzero(fell):
            if obs.torso_contact[i]:
                reasons[i] = "torso contact"
            elif tilt[i]:
                reasons[i] = f"tilted: |gravity_xy| > {self.config.fall_gravity_xy}"
            else:
                reasons[i] = f"pelvis below {self.config.fall_height} m"
        return fell, reasons
