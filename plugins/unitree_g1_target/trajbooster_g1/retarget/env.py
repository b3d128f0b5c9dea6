"""N environments of the hierarchical model: arm IK + worker in the vectorised G1 simulation.

The manager is not part of the environment: callers (the retarget model, the trainer) run it at its own
rate and pass the held command to :meth:`HierarchicalEnv.step`. Everything per environment stays per
environment: one IK solver and output filter each (inside the arm IK component), worker state indexed by
environment, one MjData and RNG each (inside :class:`~trajbooster_g1.sim.VecSim`).

One control step of environment ``i`` at reference step ``k``:

1. the worker turns the command into 12 leg targets (and feed-forward torques);
2. the wrist targets of step ``k + 1`` (the pose to be reached at the end of this step) are expressed in
   the measured pelvis frame and the arm IK turns them into 14 arm joint targets (and waist targets when
   the IK solves the waist); waist joints the IK does not solve are held at their measured values in the
   IK model;
3. hand targets of step ``k + 1`` are set by name; arm and hand joints get a gravity / Coriolis
   feed-forward torque from the environment's own MjData (``qfrc_bias``), optional, and a velocity
   feed-forward (below), optional;
4. the simulation advances one control period; falls (pelvis low, tilt, torso contact) and wrists more
   than ``terminate_distance`` from their targets end the environment's episode. Environments whose episode
   ended are no longer stepped (their state freezes until the next reset).
"""

from __future__ import annotations

import dataclasses
import operator
from collections.abc import Sequence

import numpy as np

from trajbooster.core.rotations import quat_multiply, quat_to_matrix
from trajbooster_g1.ik.arm_ik import ArmIKBase
from trajbooster_g1.retarget.reference import Reference
from trajbooster_g1.robot import names
from trajbooster_g1.sim import SimConfig, VecSim
from trajbooster_g1.sim.observation import Observation
from trajbooster_g1.workers.base import CommandLimits, WorkerBase

_CONJ = np.array([1.0, -1.0, -1.0, -1.0])


def world_to_pelvis(pos: np.ndarray, quat: np.ndarray, base_pos: np.ndarray, base_quat: np.ndarray
                    ) -> tuple[np.ndarray, np.ndarray]:
    """Express ``(N, 2, 3)`` / ``(N, 2, 4)`` world wrist poses in the pelvis frames ``(N, 3)`` / ``(N, 4)``."""
    rot = quat_to_matrix(base_quat)
    rel = (pos - base_pos[:, None]) @ rot          # R^T (p - base) for each hand, as row vectors
    q = quat_multiply((base_quat * _CONJ)[:, None], quat)
    return rel, q


@dataclasses.dataclass(frozen=True)
class _StackedRefs:
    """Every environment's reference padded to the longest: ``pos`` ``(N, K, 2, 3)``, ``quat`` ``(N, K, 2, 4)``,
    ``hands`` ``(N, K, J)`` (full hand width; ``hand_set`` ``(N, J)`` marks the columns a reference sets),
    ``last`` ``(N,)`` its last step, ``has`` ``(N,)`` whether the environment has one."""

    pos: np.ndarray
    quat: np.ndarray
    hands: np.ndarray
    hand_set: np.ndarray
    last: np.ndarray
    has: np.ndarray

    @classmethod
    def of(cls, refs: Sequence[Reference | None], hand_cols: Sequence[np.ndarray], num_hand: int) -> _StackedRefs:
        n = len(refs)
        k = max([r.num_steps for r in refs if r is not None], default=1)
        pos, quat = np.zeros((n, k, 2, 3)), np.zeros((n, k, 2, 4))
        quat[..., 0] = 1.0
        hands, hand_set = np.zeros((n, k, num_hand)), np.zeros((n, num_hand), bool)
        last, has = np.zeros(n, np.int64), np.zeros(n, bool)
        for i, r in enumerate(refs):
            if r is None:
                continue
            m = r.num_steps
            pos[i, :m], quat[i, :m], last[i], has[i] = r.pos, r.quat, m - 1, True
            if r.hands.shape[1]:
                hands[i, :m][:, hand_cols[i]] = r.hands
                hand_set[i, hand_cols[i]] = True
        return cls(pos, quat, hands, hand_set, last, has)


class HierarchicalEnv:
    """Arm IK + worker + simulation for ``num_envs`` environments, each following its own reference.

    Args:
        num_envs: Number of environments ``N``.
        sim_config: Simulation settings (control period, model options).
        arm_ik: The arm policy (one solver per environment is created on reset).
        worker: The lower-body worker.
        gravity_compensation: Add ``qfrc_bias`` feed-forward torques to arm and hand joints.
        velocity_feedforward: Gain on the velocity feed-forward ``kd qd*`` of the joints the arm IK drives
            (0 disables; hands get none, their targets are often steps). The PD law ``kp (q* - q) - kd qd``
            alone makes a joint moving at ``qd`` trail its target by ``kd / kp qd`` (37.5 ms on the shoulders
            and elbows); ``qd*`` is the target's step-to-step speed, low-passed (``velocity_filter``) because
            one IK iteration per step leaves it noisy. Measured with the planner on 5 x 32 held-out references
            of 6 s: mobile (walking) Ep 4.26 -> 3.91 cm, Er 5.54 -> 4.91 deg, falls 3 -> 5 of 160; static
            (standing) Ep 1.59 -> 1.45 cm, Er 3.00 -> 2.51 deg. A gain of 1 (tried with the hands fed forward too) tracked the mobile set slightly better
            (3.82 cm) but fell in 14 of 160: the faster arms' reaction torques topple the robot on one foot.
        velocity_filter: Weight of the newest target speed in the low-pass of ``qd*`` (1 = unfiltered).
        terminate_distance: A wrist farther than this from its target ends the episode (m).
        walking_hold: IK-solved joints held at their current solution while an environment's command has a
            velocity (walking): by default waist roll and pitch, whose lean shifts the CoM sideways and forwards
            while on one foot (measured on the mobile set: 8 of 8 environments fell with the waist free, 4 of 8
            with it locked).
        sim_model: A task-scene model for the simulation (see :class:`~trajbooster_g1.sim.VecSim`); None
            builds the bare G1 from ``sim_config``.

    Attributes:
        k: ``(N,)`` current reference step of each environment.
        done: ``(N,)`` the episode ended (reference finished, fall or wrist too far).
        fell: ``(N,)`` the episode ended by a fall.
        end_reason: Per environment, why the episode ended early (None while running or when finished).
        arm_target: ``(N, 14)`` arm joint targets sent last (``names.ARM_JOINTS`` order).
        hand_target: ``(N, J)`` hand joint targets sent last.
        command: ``(N, 4)`` command executed last, in the manager's units (:attr:`command_limits`): the
            worker's command with the height offset added back.
        worker_command: ``(N, 4)`` what the worker got for it (:meth:`executable`).
        waist_target: ``(N, 3)`` waist targets sent last (:data:`names.WAIST_JOINTS` order; joints the IK does
            not solve hold their measured value).
    """

    def __init__(self, num_envs: int, sim_config: SimConfig, arm_ik: ArmIKBase, worker: WorkerBase,
                 gravity_compensation: bool = True, terminate_distance: float = 0.9,
                 walking_hold: Sequence[str] = ("waist_roll_joint", "waist_pitch_joint"),
                 velocity_feedforward: float = 0.5, velocity_filter: float = 0.5, sim_model=None):
        if velocity_feedforward < 0 or not 0 < velocity_filter <= 1:
            raise ValueError(f"velocity_feedforward must be >= 0 and velocity_filter in (0, 1], got "
                             f"{velocity_feedforward} and {velocity_filter}")
        self.sim = VecSim(num_envs, sim_config, model=sim_model)
        self.velocity_feedforward, self.velocity_filter = velocity_feedforward, velocity_filter
        self.arm_ik, self.worker = arm_ik, worker
        needs = worker.needs
        held = set(needs.held_joints) & set(arm_ik.joint_names)
        if held:
            raise ValueError(f"the arm IK solves {sorted(held)}, which worker {worker.config.type!r} holds "
                             f"(WorkerNeeds.held_joints); use an IK that leaves them alone")
        if needs.control_dt is not None and abs(needs.control_dt - sim_config.control_dt) > 1e-9:
            raise ValueError(f"worker {worker.config.type!r} runs at a control period of {needs.control_dt} s, the "
                             f"simulation at {sim_config.control_dt} s")
        self.height_offset = float(needs.height_offset)
        self.gravity_compensation = gravity_compensation
        self.terminate_distance = terminate_distance
        n = num_envs
        self.refs: list[Reference | None] = [None] * n
        self._stack: _StackedRefs | None = None
        self._stack_of: tuple[Reference | None, ...] = ()
        self._hand_cols: list[np.ndarray] = [np.zeros(0, np.int64)] * n
        self.k = np.zeros(n, np.int64)
        self.done = np.ones(n, bool)
        self.fell = np.zeros(n, bool)
        self.end_reason: list[str | None] = [None] * n
        self.arm_names = names.ARM_JOINTS
        ik_names = tuple(arm_ik.joint_names)
        missing = set(self.arm_names) - set(ik_names)
        if missing:
            raise ValueError(f"arm IK does not solve {sorted(missing)}")
        self._ik_arm_cols = np.array([ik_names.index(j) for j in self.arm_names])
        self._ik_names = ik_names
        unknown = set(walking_hold) - set(names.BODY_JOINTS)
        if unknown:
            raise ValueError(f"walking_hold: {sorted(unknown)} are not G1 joints")
        self._walk_hold = np.array([j in walking_hold for j in ik_names])
        self._waist_fixed = [w for w in names.WAIST_JOINTS if w not in ik_names]
        self.hand_names = names.HAND_JOINTS
        self.arm_target = np.tile(names.default_pose(self.arm_names), (n, 1))
        self.hand_target = np.zeros((n, len(self.hand_names)))
        self.command = np.zeros((n, 4))
        self.worker_command = np.zeros((n, 4))
        self.waist_target = np.zeros((n, len(names.WAIST_JOINTS)))
        self._waist_solved = tuple(w for w in names.WAIST_JOINTS if w in ik_names)
        self._ik_waist_cols = np.array([ik_names.index(j) for j in self._waist_solved], dtype=np.int64)
        self._waist_solved_cols = np.array([names.WAIST_JOINTS.index(j) for j in self._waist_solved], dtype=np.int64)
        self._ff_joints = self.arm_names + self.hand_names + self._waist_solved
        m = self.sim.model
        self._ff_dofs = np.array([m.joint(j).dofadr[0] for j in self._ff_joints])
        self._ff_cols = self.sim.joint_index(self._ff_joints)
        # velocity feed-forward on the IK joints only: hand targets are often steps (grasp open / close)
        self._ff_kd = np.where(np.isin(self._ff_joints, self.hand_names), 0.0, self.sim.kd[self._ff_cols])
        self._upper_speed = np.zeros((n, len(self._ff_joints)))  # low-passed speed qd* of their targets
        self.arm_ik.reset(n)
        self.worker.reset(n)
        self.obs = self.sim.observe()

    @property
    def num_envs(self) -> int:
        """Number of environments."""
        return self.sim.num_envs

    @property
    def dt(self) -> float:
        """Control period (s)."""
        return self.sim.dt

    def reset(self, env_ids: Sequence[int], seeds: Sequence[int], joints: dict[str, float] | None = None
              ) -> Observation:
        """Reset environments (standing, at rest); call :meth:`begin` with their references next.

        Args:
            joints: Joint values by name replacing the default standing pose (e.g. a task's start pose).

        Returns:
            The observation of all environments; the reset ones' wrist poses start their references.
        """
        ids = list(env_ids)
        obs = self.sim.reset(seeds=list(seeds), env_ids=ids, joints=joints)
        self.k[ids] = 0
        self.done[ids] = False
        self.fell[ids] = False
        for i in ids:
            self.refs[i] = None
            self.end_reason[i] = None
        self.arm_ik.reset(self.num_envs, ids, obs.q(self._ik_names)[ids])
        self.worker.reset(self.num_envs, ids, obs)
        self.arm_target[ids] = obs.q(self.arm_names)[ids]
        self.hand_target[ids] = obs.q(self.hand_names)[ids]
        self.waist_target[ids] = obs.q(names.WAIST_JOINTS)[ids]
        self._upper_speed[ids] = 0.0
        self.command[ids] = (0.0, 0.0, 0.0, self.command_limits.height[1])
        self.worker_command[ids] = self.command[ids] - (0.0, 0.0, 0.0, self.height_offset)
        self.obs = obs
        return obs

    def begin(self, env_ids: Sequence[int], refs: Sequence[Reference]) -> None:
        """Give freshly reset environments their references."""
        for i, r in zip(env_ids, refs, strict=True):
            self.refs[i] = r
            self._hand_cols[i] = np.array([self.hand_names.index(j) for j in r.hand_names], dtype=np.int64)

    def targets(self, k: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """World wrist targets ``(N, 2, 3)``, ``(N, 2, 4)`` and hand targets ``(N, J)`` at steps ``k``."""
        st = self._stacked_refs()
        kk = np.minimum(np.asarray(k, np.int64), st.last)
        rows = np.arange(self.num_envs)
        pos, quat = st.pos[rows, kk], st.quat[rows, kk]
        if not st.has.all():   # environments without a reference hold their wrists where they are
            pos[~st.has], quat[~st.has] = self.obs.ee_pos[~st.has], self.obs.ee_quat[~st.has]
        hands = np.where(st.hand_set, st.hands[rows, kk], self.hand_target)
        return pos, quat, hands

    def _stacked_refs(self) -> _StackedRefs:
        """The references of all environments padded into ``(N, K_max, ...)`` arrays, rebuilt when one changes
        (one gather per step instead of a Python loop over the environments)."""
        # compared by identity; the cache holds the references it was built from, so none is freed meanwhile
        if self._stack is None or len(self._stack_of) != len(self.refs) or not all(
                map(operator.is_, self._stack_of, self.refs)):
            self._stack = _StackedRefs.of(self.refs, self._hand_cols, len(self.hand_names))
            self._stack_of = tuple(self.refs)
        return self._stack

    @property
    def command_limits(self) -> CommandLimits:
        """The worker's real command envelope, in the units the manager means: its limits and dead band, the
        height range moved by the worker's calibrated height offset (a worker standing 2 cm above its command
        reaches ``[lo + 0.02, hi + 0.02]``)."""
        lim, off = self.worker.command_limits, self.height_offset
        if off == 0.0:
            return lim
        return dataclasses.replace(lim, height=(lim.height[0] + off, lim.height[1] + off),
                                   walk_height=None if lim.walk_height is None else lim.walk_height + off)

    def executable(self, command: np.ndarray, threshold: float = 0.02) -> np.ndarray:
        """What the worker gets for a meant ``(N, 4)`` command: the height minus the worker's height offset;
        velocities the worker's dead band would swallow (above ``threshold``, below the band) lifted to the
        band, so that a small correction is executed instead of ignored; then :meth:`feasible` and clipped
        into the worker's limits."""
        cmd = np.array(command, float)
        cmd[:, 3] -= self.height_offset
        band = np.asarray(self.worker.command_limits.dead_band, float)
        v = cmd[:, :3]
        lift = (np.abs(v) > threshold) & (np.abs(v) < band)
        v[lift] = np.sign(v[lift]) * np.broadcast_to(band, v.shape)[lift]
        return self.worker.command_limits.clip(self.feasible(cmd, threshold))

    def feasible(self, command: np.ndarray, walk_threshold: float = 0.02) -> np.ndarray:
        """Make a command follow the worker's :attr:`~trajbooster_g1.workers.base.CommandLimits.walk_height`
        rule (no velocity below that height), which box limits cannot express: where some velocity exceeds
        ``walk_threshold`` the height is raised to it; elsewhere below it the (small) velocities are zeroed."""
        low_h = self.worker.command_limits.walk_height
        if low_h is None:
            return command
        cmd = np.array(command, float)
        walk = np.any(np.abs(cmd[:, :3]) > walk_threshold, axis=1)
        cmd[walk, 3] = np.maximum(cmd[walk, 3], low_h)
        cmd[~walk & (cmd[:, 3] < low_h), :3] = 0.0
        return cmd

    def when(self, i: int) -> str:
        """Environment ``i``'s current time in words: clip time (from the source's first frame) and the
        simulation time, which also counts the hold and blend before the clip."""
        t = float(self.k[i] * self.sim.dt)
        r = self.refs[i]
        if r is None or not len(r.source_times):
            return f"simulation time {t:.2f} s"
        clip = t - float(r.source_times[0])
        if clip < 0:
            return f"simulation time {t:.2f} s, during the hold and blend before the clip"
        return f"clip time {clip:.2f} s (simulation time {t:.2f} s)"

    @property
    def upper_joints(self) -> tuple[str, ...]:
        """Joints :meth:`send_upper` drives, in its column order: the arms, the hands, then the waist joints the
        arm IK solves."""
        return self._ff_joints

    def send_command(self, command: np.ndarray) -> None:
        """Give the worker the held ``(N, 4)`` manager command for the next step and set its leg targets
        (:attr:`command`: as meant; :attr:`worker_command`: what the worker got, :meth:`executable`)."""
        self.worker_command = self.executable(np.asarray(command, float))
        self.command = self.worker_command.copy()
        self.command[:, 3] += self.height_offset
        out = self.worker.act(self.obs, self.worker_command, self.sim.dt)
        self.sim.set_targets(out.q_target, joint_names=self.worker.joint_names, tau_ff=out.tau_ff)

    def send_upper(self, upper: np.ndarray) -> None:
        """Set ``(N, len(upper_joints))`` targets for :attr:`upper_joints` with the gravity and velocity
        feed-forward of the class docstring (step 3); used by :meth:`step` and by callers that drive the joints
        themselves (closed-loop policies)."""
        sim = self.sim
        tau = np.zeros_like(upper)
        if self.gravity_compensation:
            tau += sim.bias_forces()[:, self._ff_dofs]
        if self.velocity_feedforward > 0:
            a = self.velocity_filter
            sent = sim.q_target[:, self._ff_cols]   # the targets of the last step (a reset: the joints)
            self._upper_speed = a * (upper - sent) / sim.dt + (1 - a) * self._upper_speed
            tau += self.velocity_feedforward * self._ff_kd * self._upper_speed
        sim.set_targets(upper, joint_names=self._ff_joints, tau_ff=tau)

    def step(self, command: np.ndarray) -> Observation:
        """Advance all environments by one control period with the held ``(N, 4)`` manager command
        (:attr:`command`: as meant; :attr:`worker_command`: what the worker got, :meth:`executable`)."""
        obs, sim = self.obs, self.sim
        self.send_command(command)
        pos, quat, hands = self.targets(self.k + 1)
        rel_pos, rel_quat = world_to_pelvis(pos, quat, obs.base_pos, obs.base_quat)
        fixed = {w: obs.q([w])[:, 0] for w in self._waist_fixed}
        hold = None
        if self._walk_hold.any():
            walking = np.any(self.worker_command[:, :3] != 0.0, axis=1) | self.worker.stepping(self.num_envs)
            hold = walking[:, None] & self._walk_hold[None] if walking.any() else None
        q_ik = self.arm_ik.step(rel_pos, rel_quat, fixed=fixed or None, hold=hold)
        self.arm_target = q_ik[:, self._ik_arm_cols]
        self.waist_target = obs.q(names.WAIST_JOINTS).copy()
        self.waist_target[:, self._waist_solved_cols] = q_ik[:, self._ik_waist_cols]
        self.hand_target = hands
        self.send_upper(np.concatenate([self.arm_target, hands, q_ik[:, self._ik_waist_cols]], 1))
        # finished environments wait for the batch without physics (a fallen robot kept stepping can blow up)
        obs = sim.step(skip=self.done)
        self.obs = obs
        running = ~self.done
        self.k[running] += 1
        fallen, reasons = sim.fallen(obs)
        tpos, _, _ = self.targets(self.k)
        far = np.linalg.norm(obs.ee_pos - tpos, axis=-1).max(axis=1) > self.terminate_distance
        st = self._stacked_refs()
        finished = st.has & (self.k >= st.last)
        for i in np.flatnonzero(running & (fallen | far | finished)):
            if fallen[i]:
                self.done[i], self.fell[i] = True, True
                self.end_reason[i] = f"fall at {self.when(i)}: {reasons[i]}"
            elif far[i]:
                self.done[i] = True
                self.end_reason[i] = (f"target too far: a wrist is more than {self.terminate_distance} m from "
                                      f"its target at {self.when(i)}")
            else:
                self.done[i] = True
        return obs
