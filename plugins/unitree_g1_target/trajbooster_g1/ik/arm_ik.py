"""The arm-policy component: closed-loop IK of N environments (:class:`BatchedArmSolver`, one row each).

Targets are both wrist (end-effector site) poses relative to the pelvis: positions in metres and wxyz
quaternions in the pelvis frame, hand axis ``[left, right]``. Outputs are joint targets for
:attr:`ArmIKBase.joint_names` (14 arm joints, plus the waist when enabled).
"""

from __future__ import annotations

from abc import abstractmethod
from collections.abc import Sequence
from typing import ClassVar, Literal, NamedTuple

import numpy as np
from pydantic import Field

from trajbooster.core.config import ComponentConfig
from trajbooster.core.interfaces import Component
from trajbooster.core.rotations import quat_to_matrix
from trajbooster_g1.ik.solver import BatchedArmSolver
from trajbooster_g1.robot import names


class IKResult(NamedTuple):
    """Result of :meth:`ArmIKBase.solve`.

    Attributes:
        q: ``(N, n)`` solved joints (rad), :attr:`ArmIKBase.joint_names` order.
        pos_err: ``(N, 2)`` remaining position error per hand (m).
        rot_err: ``(N, 2)`` remaining rotation angle error per hand (rad).
        converged: ``(N,)`` bool, both hands within the tolerances.
        iterations: ``(N,)`` iterations used.
    """

    q: np.ndarray
    pos_err: np.ndarray
    rot_err: np.ndarray
    converged: np.ndarray
    iterations: np.ndarray


class ArmIKBase(Component):
    """Base of arm policies (kind ``"g1.arm_ik"``): per-environment IK of both wrists."""

    kind: ClassVar[str] = "g1.arm_ik"

    @property
    @abstractmethod
    def joint_names(self) -> tuple[str, ...]:
        """Joints the IK outputs."""

    @abstractmethod
    def reset(self, num_envs: int, env_ids: Sequence[int] | None = None, q: np.ndarray | None = None) -> None:
        """(Re)create per-environment solvers; ``q`` is an optional ``(n_ids, n)`` warm start."""

    @abstractmethod
    def step(self, target_pos: np.ndarray, target_quat: np.ndarray,
             fixed: dict[str, np.ndarray] | None = None, hold: np.ndarray | None = None) -> np.ndarray:
        """One closed-loop control step: ``(N, 2, 3)``, ``(N, 2, 4)`` targets -> ``(N, n)`` smoothed joints.

        Args:
            fixed: Joints held but not solved (e.g. the measured waist), by name, each ``(N,)``.
            hold: ``(N, n)`` bool, solved joints (:attr:`joint_names` order) kept at their current solution in
                this step, per environment; None: none.
        """

    @abstractmethod
    def solve(self, target_pos: np.ndarray, target_quat: np.ndarray) -> IKResult:
        """Iterate to convergence from the current warm starts (no output smoothing)."""

    @classmethod
    def solved_joints(cls, config: ComponentConfig) -> tuple[str, ...] | None:
        """Joints an IK with this config solves, known before it is built; None: not known until then."""
        return None

    @classmethod
    def lock_joints(cls, config: ComponentConfig, joints: Sequence[str]) -> tuple[ComponentConfig, list[str]]:
        """A config that leaves ``joints`` unsolved (a worker holds them), and the settings it changed.

        Raises:
            ValueError: ``(setting, reason)``: the config explicitly asks to solve one of them.
        """
        return config, []


class DlsArmIKConfig(ComponentConfig):
    """Damped-least-squares arm IK.

    Weights follow the reference cost ``50 |dp|^2 + 1 |log(R R*^T)|^2``; posture regularisation acts in the
    task null space and smoothing is the reference's ``[0.7, 0.2, 0.1]`` filter.
    """

    type: Literal["dls"] = "dls"
    waist: Literal["locked", "yaw", "all"] = Field("locked", description="waist joints the IK may move")
    pos_weight: float = Field(50 ** 0.5, gt=0, description="position error weight (1/m)")
    rot_weight: float = Field(1.0, gt=0, description="orientation error weight (1/rad)")
    damping: float = Field(1e-6, gt=0, description="base Levenberg-Marquardt damping lambda0 of the DLS step "
                                                    "(lambda = damping + error_damping |e|^2)")
    error_damping: float = Field(1e-2, ge=0, description="damping per squared weighted task error: large errors "
                                                         "(unreachable targets) take shorter, steadier steps")
    posture_gain: float = Field(0.05, ge=0, le=1, description="share of the way to posture taken per iteration, "
                                                              "in the task null space (0: no posture term)")
    posture: dict[str, float] = Field(default_factory=dict, description="posture by joint name (default 0)")
    max_step: float = Field(0.3, gt=0, description="largest joint step per iteration (rad)")
    limit_margin: float = Field(1e-3, ge=0, description="distance kept from joint limits (rad)")
    iterations_per_step: int = Field(3, ge=1, description="iterations per closed-loop control step")
    smoothing: tuple[float, ...] = Field((0.7, 0.2, 0.1), min_length=1, description="output filter weights over the "
                                         "last solutions, newest first, summing to 1 (the reference's filter)")
    max_iterations: int = Field(100, ge=1, description="iteration cap of solve()")
    pos_tol: float = Field(1e-4, gt=0, description="convergence tolerance of solve() (m)")
    rot_tol: float = Field(1e-3, gt=0, description="convergence tolerance of solve() (rad)")
    restarts: int = Field(8, ge=0, description="random restarts of solve() when a local minimum stalls")
    seed: int = Field(0, description="seed of the restart configurations (per env: seed + env index)")


_WAIST_MODES = {"all": names.WAIST_JOINTS, "yaw": ("waist_yaw_joint",), "locked": ()}


class DlsArmIK(ArmIKBase):
    """Closed-loop arm IK (Pinocchio, damped least squares, joint-limit active set), batched across envs."""

    @classmethod
    def solved_joints(cls, config: DlsArmIKConfig) -> tuple[str, ...]:
        return names.ARM_JOINTS + _WAIST_MODES[config.waist]

    @classmethod
    def lock_joints(cls, config: DlsArmIKConfig, joints: Sequence[str]) -> tuple[DlsArmIKConfig, list[str]]:
        """Narrow ``waist`` to the widest mode that leaves ``joints`` alone (``all`` -> ``yaw`` for a worker holding
        roll and pitch, -> ``locked`` when it holds the yaw too); an explicit ``waist`` that moves them is refused."""
        clash = set(_WAIST_MODES[config.waist]) & set(joints)
        if not clash:
            return config, []
        if "waist" in config.model_fields_set:
            raise ValueError("waist", f"{config.waist!r} moves {', '.join(sorted(clash))}")
        for mode in ("all", "yaw", "locked"):
            if set(_WAIST_MODES[mode]) <= set(_WAIST_MODES[config.waist]) and not set(_WAIST_MODES[mode]) & set(joints):
                return config.model_copy(update={"waist": mode}), [f"waist: {config.waist} -> {mode}"]
        raise AssertionError("unreachable: 'locked' solves no waist joint")

    def __init__(self, config: DlsArmIKConfig):
        super().__init__(config)
        waist = {"locked": (), "yaw": ("waist_yaw_joint",), "all": names.WAIST_JOINTS}[config.waist]
        self._names = names.ARM_JOINTS + waist
        unknown = set(config.posture) - set(self._names)
        if unknown:
            raise ValueError(f"posture: joints {sorted(unknown)} are not solved by this IK; joints: {self._names}")
        self._posture = np.array([config.posture.get(n, 0.0) for n in self._names])
        self.solver: BatchedArmSolver | None = None
        self._hand_cols = np.array([[n in arm for n in self._names] for arm in (names.LEFT_ARM, names.RIGHT_ARM)])

    @property
    def joint_names(self) -> tuple[str, ...]:
        return self._names

    def _new_solver(self, num_envs: int) -> BatchedArmSolver:
        c = self.config
        return BatchedArmSolver(num_envs, self._names, self._posture, pos_weight=c.pos_weight,
                                rot_weight=c.rot_weight, damping=c.damping, error_damping=c.error_damping,
                                posture_gain=c.posture_gain, max_step=c.max_step, limit_margin=c.limit_margin,
                                smoothing=c.smoothing)

    @property
    def num_envs(self) -> int:
        """Number of environments (0 before :meth:`reset`)."""
        return 0 if self.solver is None else self.solver.num_envs

    def reset(self, num_envs: int, env_ids: Sequence[int] | None = None, q: np.ndarray | None = None) -> None:
        if self.solver is None:
            self.solver = self._new_solver(num_envs)
        else:
            self.solver.resize(num_envs)
        self.solver.reset(env_ids, q)

    def _targets(self, target_pos: np.ndarray, target_quat: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        n = self.num_envs
        if n == 0:
            raise RuntimeError("call reset(num_envs) before stepping the arm IK")
        target_pos = np.asarray(target_pos, float)
        target_quat = np.asarray(target_quat, float)
        if target_pos.shape != (n, 2, 3) or target_quat.shape != (n, 2, 4):
            raise ValueError(f"targets must be ({n}, 2, 3) and ({n}, 2, 4), got {target_pos.shape}, "
                             f"{target_quat.shape}")
        if not (np.all(np.isfinite(target_pos)) and np.all(np.isfinite(target_quat))):
            raise ValueError("IK targets hold NaN or inf")
        return target_pos, quat_to_matrix(target_quat)

    def step(self, target_pos: np.ndarray, target_quat: np.ndarray,
             fixed: dict[str, np.ndarray] | None = None, hold: np.ndarray | None = None) -> np.ndarray:
        pos, rot = self._targets(target_pos, target_quat)
        s = self.solver
        if fixed:
            s.set_fixed(fixed)
        if hold is not None and np.shape(hold) != s.q.shape:
            raise ValueError(f"hold must be {s.q.shape} (envs x {len(self._names)} IK joints), got {np.shape(hold)}")
        for _ in range(self.config.iterations_per_step):
            s.iterate(pos, rot, hold=hold)
        return s.filtered()

    def solve(self, target_pos: np.ndarray, target_quat: np.ndarray) -> IKResult:
        pos, rot = self._targets(target_pos, target_quat)
        c, s = self.config, self.solver
        n = s.num_envs
        rngs = [np.random.default_rng([c.seed, i]) for i in range(n)]
        its = np.zeros(n, int)
        best_score = np.full(n, np.inf)
        best_pe, best_re, best_q = np.empty((n, 2)), np.empty((n, 2)), s.q.copy()
        rows = np.arange(n)
        for attempt in range(c.restarts + 1):
            if attempt:  # local minimum: restart the failing arm(s) of each stalled env from a random configuration
                for i in rows:
                    stuck = self._hand_cols[(best_pe[i] >= c.pos_tol) | (best_re[i] >= c.rot_tol)].any(axis=0)
                    s.q[i] = np.where(stuck, rngs[i].uniform(s.lower, s.upper), best_q[i])
            dp, dr, n_it = self._iterate(rows, pos, rot)
            its[rows] += n_it
            score = dp.max(axis=1) / c.pos_tol + dr.max(axis=1) / c.rot_tol
            better = score < best_score[rows]
            b = rows[better]
            best_score[b], best_pe[b], best_re[b], best_q[b] = score[better], dp[better], dr[better], s.q[b]
            done = (dp.max(axis=1) < c.pos_tol) & (dr.max(axis=1) < c.rot_tol)
            rows = rows[~done]
            if not len(rows):
                break
        s.q[:] = best_q
        conv = (best_pe.max(axis=1) < c.pos_tol) & (best_re.max(axis=1) < c.rot_tol)
        return IKResult(best_q.copy(), best_pe, best_re, conv, its)

    def _iterate(self, rows: np.ndarray, pos: np.ndarray, rot: np.ndarray
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Iterate ``rows`` until each converges (checked every 5 iterations) or hits the cap.

        Returns:
            ``(k, 2)`` position and rotation errors and ``(k,)`` iterations used, per row.
        """
        c, s = self.config, self.solver
        k = len(rows)
        dp, dr = np.empty((k, 2)), np.empty((k, 2))
        its = np.full(k, c.max_iterations)
        active = np.arange(k)
        for it in range(1, c.max_iterations + 1):
            s.iterate(pos, rot, rows[active])
            if it % 5 == 0 or it == c.max_iterations:
                dp[active], dr[active] = s.errors(pos, rot, rows[active])
                done = (dp[active].max(axis=1) < c.pos_tol) & (dr[active].max(axis=1) < c.rot_tol)
                its[active[done]] = it
                active = active[~done]
                if not len(active):
                    break
        return dp, dr, its
