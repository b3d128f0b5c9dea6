"""One environment's arm IK solver: damped least squares with a joint-limit active set.

Why hand-written DLS and not a QP library or ``scipy.optimize.lsq_linear``: the problem is tiny (12 task
rows, 14-17 joints), runs every control step for every environment, and its only inequality constraints are
joint boxes. A closed-form damped solve plus an active set that freezes joints at their limits and re-solves
for the others (at most a few passes) gives the box-constrained step at ~10x less cost than a generic solver
call, and it does not stall at a limit the way plain clamping does.

Per iteration at configuration ``q`` (pelvis fixed at the origin, so all poses are pelvis-relative):

* task error ``e = [w_p (p* - p), w_r log(R* R^T)]`` for each hand (world-aligned axes of the pelvis frame);
* ``dq = J^T (J J^T + lambda I)^-1 e`` with Levenberg-Marquardt damping ``lambda = lambda0 + lambda_e |e|^2``
  (small near the solution, so the fixed point is exact);
* posture regularisation ``+ (I - J^+ J) k_post (q_post - q)`` in the task null space (it does not bias the
  wrist poses), and a step-norm limit;
* joints whose step would leave ``[lower + margin, upper - margin]`` are frozen at the bound and the step is
  re-solved for the rest.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pinocchio as pin

from trajbooster_g1.robot.pin_model import G1Pinocchio

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


class ArmSolver:
    """IK state of one environment: its own ``pin.Data``, warm start and smoothing history.

    Args:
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
    """

    def __init__(self, joint_names: Sequence[str], posture: np.ndarray, *, pos_weight: float = 50 ** 0.5,
                 rot_weight: float = 1.0, damping: float = 1e-6, error_damping: float = 1e-2,
                 posture_gain: float = 0.05, max_step: float = 0.3, limit_margin: float = 1e-3,
                 smoothing: Sequence[float] = (0.7, 0.2, 0.1)):
        self.robot = G1Pinocchio()
        self.joint_names = tuple(joint_names)
        self.iq = self.robot.q_index(self.joint_names)
        self.iv = self.robot.v_index(self.joint_names)
        m = self.robot.model
        self.lower = m.lowerPositionLimit[self.iq] + limit_margin
        self.upper = m.upperPositionLimit[self.iq] - limit_margin
        self.posture = np.clip(np.asarray(posture, float), self.lower, self.upper)
        self.w = np.array([pos_weight] * 3 + [rot_weight] * 3 + [pos_weight] * 3 + [rot_weight] * 3)
        self.damping, self.error_damping = damping, error_damping
        self.posture_gain, self.max_step = posture_gain, max_step
        self.smoothing = np.asarray(smoothing, float)
        if abs(self.smoothing.sum() - 1.0) > 1e-9:
            raise ValueError(f"smoothing weights must sum to 1, got {self.smoothing.tolist()}")
        self.q_full = self.robot.make_q()
        self.reset()

    def reset(self, q: np.ndarray | None = None, fixed: dict[str, float] | None = None) -> None:
        """Warm start at ``q`` (``(n,)``, default: the posture) and clear the output filter.

        Args:
            q: Initial solver joints.
            fixed: Values of other joints held during solving (e.g. a measured waist), by name.
        """
        self.q_full = self.robot.make_q(fixed)
        self.q = np.clip(self.posture.copy() if q is None else np.asarray(q, float), self.lower, self.upper)
        self.q_full[self.iq] = self.q
        self.history = [self.q.copy() for _ in self.smoothing]

    def set_fixed(self, fixed: dict[str, float]) -> None:
        """Update joints held fixed (not solved for), by name."""
        for n, v in fixed.items():
            self.q_full[self.robot.q_index([n])[0]] = v

    def errors(self, target_pos: np.ndarray, target_rot: np.ndarray, q: np.ndarray | None = None
               ) -> tuple[np.ndarray, np.ndarray]:
        """Per-hand position (m) and rotation (rad) errors at ``q`` (default: the current solution)."""
        if q is not None:
            self.q_full[self.iq] = q
        pos, rot = self.robot.ee_poses(self.q_full)
        self.q_full[self.iq] = self.q
        dp = np.linalg.norm(target_pos - pos, axis=1)
        dr = np.array([np.linalg.norm(pin.log3(target_rot[h] @ rot[h].T)) for h in range(2)])
        return dp, dr

    def iterate(self, target_pos: np.ndarray, target_rot: np.ndarray) -> float:
        """One DLS iteration towards ``(2, 3)`` positions and ``(2, 3, 3)`` rotations (pelvis frame).

        Returns:
            The weighted task error norm before the step.
        """
        m, d = self.robot.model, self.robot.data
        q_full = self.q_full
        q_full[self.iq] = self.q
        pin.computeJointJacobians(m, d, q_full)
        pin.updateFramePlacements(m, d)
        e = np.empty(12)
        jac = np.empty((12, len(self.iq)))
        for h, fid in enumerate(self.robot.ee_frame_ids):
            oMf = d.oMf[fid]
            e[6 * h:6 * h + 3] = target_pos[h] - oMf.translation
            e[6 * h + 3:6 * h + 6] = pin.log3(target_rot[h] @ oMf.rotation.T)
            jac[6 * h:6 * h + 6] = pin.getFrameJacobian(m, d, fid, _LWA)[:, self.iv]
        e *= self.w
        jac *= self.w[:, None]
        err = float(np.linalg.norm(e))
        lam = self.damping + self.error_damping * err ** 2
        post = self.posture_gain * (self.posture - self.q)
        free = np.ones(len(self.q), bool)
        dq = np.zeros(len(self.q))
        for _ in range(len(self.q)):  # active set: freeze joints that would pass a limit
            jf = jac[:, free]
            a = jf @ jf.T + lam * np.eye(12)
            step = jf.T @ np.linalg.solve(a, e)
            null = post[free] - jf.T @ np.linalg.solve(a, jf @ post[free])
            dq[:] = 0.0
            dq[free] = step + null
            peak = np.max(np.abs(dq))
            if peak > self.max_step:
                dq *= self.max_step / peak
            q_new = self.q + dq
            out = free & ((q_new < self.lower) | (q_new > self.upper))
            if not out.any():
                break
            pinned = np.clip(q_new[out], self.lower[out], self.upper[out])
            e = e - jac[:, out] @ (pinned - self.q[out])  # the task error left once they sit on the bound
            self.q[out] = pinned
            free &= ~out
            if not free.any():
                dq[:] = 0.0
                break
        self.q = np.clip(self.q + dq, self.lower, self.upper)
        return err

    def filtered(self) -> np.ndarray:
        """Push the current solution into the output filter and return the smoothed joints ``(n,)``."""
        self.history = [self.q.copy()] + self.history[:-1]
        return np.tensordot(self.smoothing, np.stack(self.history), axes=1)
