"""Arm IK of N environments: damped least squares with a joint-limit active set, batched across environments.

Why hand-written DLS and not a QP library or ``scipy.optimize.lsq_linear``: the problem is tiny (12 task
rows, 14-17 joints), runs every control step for every environment, and its only inequality constraints are
joint boxes. A closed-form damped solve plus an active set that freezes joints at their limits and re-solves
for the others (at most a few passes) gives the box-constrained step at a fraction of a generic solver's
cost, and it does not stall at a limit the way plain clamping does.

Why batched by hand: Pinocchio's Python API computes one configuration per call, and at this problem size the
per-call overhead of numpy dominates (measured: Pinocchio took ~9 us of a per-environment solver's 224 us
per control step, the rest was small numpy calls). So Pinocchio computes each environment's joint Jacobians
and the two frame placements (in one scratch ``pin.Data``), and every linear-algebra step runs once for
all environments as stacked ``(N, ...)`` arrays. Each row of every array belongs to one environment; rows never mix.

Per iteration at configuration ``q`` (pelvis fixed at the origin, so all poses are pelvis-relative):

* task error ``e = [w_p (p* - p), w_r log(R* R^T)]`` for each hand (world-aligned axes of the pelvis frame);
* frame Jacobians in local-world-aligned form from Pinocchio's world joint Jacobians ``J``: for a frame at
  ``p``, ``J_lin(p) = J_lin + J_ang x p`` over the joints that support that hand (waist + its arm);
* ``dq = J^T (J J^T + lambda I)^-1 e`` with Levenberg-Marquardt damping ``lambda = lambda0 + lambda_e |e|^2``
  (small near the solution, so the fixed point is exact);
* posture regularisation ``+ (I - J^+ J) k_post (q_post - q)`` in the task null space (it does not bias the
  wrist poses), and a step-norm limit;
* joints whose step would leave ``[lower + margin, upper - margin]`` are frozen at the bound and the step is
  re-solved for the rest (a frozen joint is a zeroed Jacobian column and posture term).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pinocchio as pin

from trajbooster.core.rotations import matrix_to_rotvec
from trajbooster_g1.robot import names
from trajbooster_g1.robot.pin_model import G1Pinocchio, point_jacobians


class BatchedArmSolver:
    """IK state of ``num_envs`` environments: warm start and smoothing history per row.

    Args:
        num_envs: Number of environments (rows).
        joint_names: The joints the solver moves (arms, optionally waist).
        posture: ``(n,)`` posture the null-space term pulls towards (rad).
        pos_weight: Weight of position errors (1/m); squared it is the cost weight (50 -> ~7.07).
        rot_weight: Weight of orientation errors (1/rad).
        damping: Base damping ``lambda0``.
        error_damping: Error-proportional damping ``lambda_e``.
        posture_gain: Null-space posture gain per iteration (0..1).
        max_step: Largest joint step per iteration (rad, infinity norm).
        limit_margin: Distance kept from joint limits (rad).
        smoothing: Output filter weights, newest first (sum 1).

    Attributes:
        q: ``(N, n)`` current solutions (rad).
        q_full: ``(N, nq)`` Pinocchio configurations (held joints, e.g. a measured waist, live here).
        data: The scratch ``pin.Data`` every row's kinematics are computed in (nothing is kept there).
        lower, upper: ``(n,)`` joint bounds including the margin.
    """

    def __init__(self, num_envs: int, joint_names: Sequence[str], posture: np.ndarray, *,
                 pos_weight: float = 50 ** 0.5, rot_weight: float = 1.0, damping: float = 1e-6,
                 error_damping: float = 1e-2, posture_gain: float = 0.05, max_step: float = 0.3,
                 limit_margin: float = 1e-3, smoothing: Sequence[float] = (0.7, 0.2, 0.1)):
        self.robot = G1Pinocchio()
        self.model = self.robot.model
        self.joint_names = tuple(joint_names)
        self.iq = self.robot.q_index(self.joint_names)
        self.iv = self.robot.v_index(self.joint_names)
        m = self.model
        self.lower = m.lowerPositionLimit[self.iq] + limit_margin
        self.upper = m.upperPositionLimit[self.iq] - limit_margin
        self.posture = np.clip(np.asarray(posture, float), self.lower, self.upper)
        self.w = np.array([pos_weight] * 3 + [rot_weight] * 3 + [pos_weight] * 3 + [rot_weight] * 3)
        self.damping, self.error_damping = damping, error_damping
        self.posture_gain, self.max_step = posture_gain, max_step
        self.smoothing = np.asarray(smoothing, float)
        if abs(self.smoothing.sum() - 1.0) > 1e-9:
            raise ValueError(f"smoothing weights must sum to 1, got {self.smoothing.tolist()}")
        # (2, n): which solver joints move each hand (its arm and the waist); the others' columns are zero
        arms = (names.LEFT_ARM, names.RIGHT_ARM)
        self.supports = np.array([[j in arm or j in names.WAIST_JOINTS for j in self.joint_names] for arm in arms])
        self.ee_frame_ids = self.robot.ee_frame_ids
        self.data = self.model.createData()
        self.num_envs = 0
        self.resize(num_envs)

    def resize(self, num_envs: int) -> None:
        """Set the number of environments; new rows start at the posture, existing rows are kept."""
        old = self.num_envs
        if old == num_envs:
            return
        n = len(self.iq)
        keep = min(old, num_envs)
        q = np.empty((num_envs, n))
        q_full = np.empty((num_envs, self.model.nq))
        history = np.empty((num_envs, len(self.smoothing), n))
        if keep:
            q[:keep], q_full[:keep], history[:keep] = self.q[:keep], self.q_full[:keep], self.history[:keep]
        self.q, self.q_full, self.history = q, q_full, history
        self.num_envs = num_envs
        if num_envs > old:
            self.reset(range(old, num_envs))

    def reset(self, env_ids: Sequence[int] | None = None, q: np.ndarray | None = None,
              fixed: dict[str, float] | None = None) -> None:
        """Warm start rows ``env_ids`` (default all) at ``q`` (``(n_ids, n)``, default: the posture).

        Args:
            env_ids: Rows to reset.
            q: Initial solver joints.
            fixed: Values of other joints held during solving (e.g. a measured waist), by name.
        """
        ids = np.arange(self.num_envs) if env_ids is None else np.asarray(list(env_ids), dtype=np.int64)
        q0 = np.broadcast_to(self.posture, (len(ids), len(self.iq))) if q is None else np.asarray(q, float)
        self.q_full[ids] = self.robot.make_q(fixed)
        self.q[ids] = np.clip(q0, self.lower, self.upper)
        self.q_full[ids[:, None], self.iq] = self.q[ids]
        self.history[ids] = self.q[ids][:, None, :]

    def set_fixed(self, fixed: dict[str, np.ndarray]) -> None:
        """Update joints held fixed (not solved for), by name, each ``(N,)``."""
        for n, v in fixed.items():
            self.q_full[:, self.robot.q_index([n])[0]] = v

    def _kinematics(self, rows: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Wrist poses and world joint Jacobians of ``rows``: ``(k, 2, 3)``, ``(k, 2, 3, 3)``, ``(k, 6, n)``."""
        k, m = len(rows), self.model
        pose = np.empty((k, 2, 4, 4))
        jac = np.empty((k, 6, m.nv))
        if k == self.num_envs and np.array_equal(rows, np.arange(k)):   # all rows: no gathered copies
            self.q_full[:, self.iq] = self.q
        else:
            self.q_full[np.ix_(rows, self.iq)] = self.q[rows]
        q_full = self.q_full
        left, right = self.ee_frame_ids
        d = self.data
        for r, i in enumerate(rows):
            pin.computeJointJacobians(m, d, q_full[i])
            pose[r, 0] = pin.updateFramePlacement(m, d, left).homogeneous
            pose[r, 1] = pin.updateFramePlacement(m, d, right).homogeneous
            jac[r] = d.J
        return pose[:, :, :3, 3], pose[:, :, :3, :3], np.ascontiguousarray(jac[:, :, self.iv])

    def errors(self, target_pos: np.ndarray, target_rot: np.ndarray, rows: np.ndarray | None = None
               ) -> tuple[np.ndarray, np.ndarray]:
        """Per-hand position (m) and rotation (rad) errors ``(k, 2)`` of the current solutions of ``rows``."""
        rows = np.arange(self.num_envs) if rows is None else rows
        pos, rot, _ = self._kinematics(rows)
        dp = np.linalg.norm(target_pos[rows] - pos, axis=-1)
        dr = np.linalg.norm(matrix_to_rotvec(target_rot[rows] @ np.swapaxes(rot, -1, -2)), axis=-1)
        return dp, dr

    def iterate(self, target_pos: np.ndarray, target_rot: np.ndarray, rows: np.ndarray | None = None,
                hold: np.ndarray | None = None) -> np.ndarray:
        """One DLS iteration of ``rows`` (default all) towards ``(N, 2, 3)`` positions, ``(N, 2, 3, 3)`` rotations.

        Args:
            hold: ``(N, n)`` bool, solver joints kept where they are in this iteration (frozen like a joint at
                its limit); None: none.

        Returns:
            ``(k,)`` weighted task error norms before the step.
        """
        all_rows = rows is None
        rows = np.arange(self.num_envs) if rows is None else rows
        k, n = len(rows), len(self.iq)
        pos, rot, jw = self._kinematics(rows)
        at = slice(None) if all_rows else rows   # a slice makes views instead of gathered copies
        e = np.concatenate([target_pos[at] - pos, matrix_to_rotvec(target_rot[at] @ np.swapaxes(rot, -1, -2))],
                           axis=-1).reshape(k, 12)
        jac = point_jacobians(jw, pos, self.supports).reshape(k, 12, n)
        e *= self.w
        jac *= self.w[:, None]
        err = np.linalg.norm(e, axis=1)
        lam = (self.damping + self.error_damping * err ** 2)[:, None, None] * np.eye(12)
        q = self.q[at]
        post = self.posture_gain * (self.posture - q)
        free = np.ones((k, n), bool) if hold is None else ~np.asarray(hold, bool)[at]
        dq = np.zeros((k, n))
        todo = np.arange(k)  # rows whose step is not final yet
        for it in range(n):  # active set: freeze joints that would pass a limit, re-solve the others
            sel = slice(None) if it == 0 else todo   # every row takes the first pass
            jf = jac[sel] * free[sel, None, :]
            pf = post[sel] * free[sel]
            jft = np.swapaxes(jf, 1, 2)
            a = jf @ jft + lam[sel]
            rhs = np.concatenate([e[sel, :, None], jf @ pf[..., None]], axis=-1)
            sol = jft @ np.linalg.solve(a, rhs)
            step = sol[..., 0] + pf - sol[..., 1]
            peak = np.abs(step).max(axis=1)
            scale = np.where(peak > self.max_step, self.max_step / np.maximum(peak, 1e-300), 1.0)
            step *= scale[:, None]
            dq[sel] = step
            q_new = q[sel] + step
            out = free[sel] & ((q_new < self.lower) | (q_new > self.upper))
            hit = out.any(axis=1)
            if not hit.any():
                break
            todo, out, q_new = todo[hit], out[hit], q_new[hit]
            pinned = np.where(out, np.clip(q_new, self.lower, self.upper), q[todo])
            # the task error left once the frozen joints sit on their bounds
            e[todo] -= (jac[todo] @ (pinned - q[todo])[..., None])[..., 0]
            q[todo] = pinned
            free[todo] &= ~out
            stuck = todo[~free[todo].any(axis=1)]  # every joint at a bound: no step left
            dq[stuck] = 0.0
            todo = todo[free[todo].any(axis=1)]
            if not len(todo):
                break
        self.q[at] = np.clip(q + dq, self.lower, self.upper)
        return err

    def filtered(self) -> np.ndarray:
        """Push the current solutions into the output filter and return the smoothed joints ``(N, n)``."""
        self.history = np.concatenate([self.q[:, None], self.history[:, :-1]], axis=1)
        return np.einsum("h,khn->kn", self.smoothing, self.history)
