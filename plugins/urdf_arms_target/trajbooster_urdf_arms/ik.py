"""Inverse kinematics of one arm along a trajectory: damped least squares with joint limits, warm-started.

Why written here and not taken from a library: the problem per frame is one 6-row task on a 6-7 joint chain with
box limits only. A damped least-squares step with an active set (joints that would leave their limits are
pinned at the limit and the step is re-solved for the others) is a few lines of numpy on top of Pinocchio's
Jacobians, converges in a few iterations from the previous frame's solution, and does not stall at a limit
the way plain clamping does. QP-based IK libraries (e.g. mink) would add a solver dependency for the same
result. The G1 plugin has its own batched solver over its whole-body model; the two share no code because the
G1's works on stacked environments of one fixed robot.

Per iteration at ``q``: ``e = [p* - p, w_r log(R* R^T)]`` (target_workspace axes), ``J`` the hand Jacobian
with its angular rows scaled by ``w_r``, ``dq = J^T (J J^T + lambda I)^-1 e`` with
``lambda = damping + error_damping |e|^2``, the step's largest entry capped at ``max_step``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from trajbooster.core.rotations import matrix_to_rotvec
from trajbooster_urdf_arms.arm import ArmModel
from trajbooster_urdf_arms.config import IKConfig


@dataclass(frozen=True)
class IKResult:
    """The solution of one arm along a trajectory.

    Attributes:
        q: ``(T, n)`` moving joints (rad or m), :attr:`ArmModel.joints` order.
        pos: ``(T, 3)`` achieved hand positions, rot: ``(T, 3, 3)`` rotations (target_workspace).
        iterations: ``(T,)`` iterations used per frame.
    """

    q: np.ndarray
    pos: np.ndarray
    rot: np.ndarray
    iterations: np.ndarray


def _step(arm: ArmModel, jac: np.ndarray, e: np.ndarray, q: np.ndarray, cfg: IKConfig) -> np.ndarray:
    """One damped least-squares step; joints that would pass a limit are pinned on it and the rest re-solved."""
    n = jac.shape[1]
    free = np.ones(n, bool)
    lam = cfg.damping + cfg.error_damping * float(e @ e)
    pinned = np.zeros(n)  # steps of the joints pinned so far (zero for the free ones)
    for _ in range(n):
        jf = jac * free
        dq = jf.T @ np.linalg.solve(jf @ jf.T + lam * np.eye(jac.shape[0]), e)
        peak = np.abs(dq).max()
        if peak > cfg.max_step:
            dq *= cfg.max_step / peak
        new = q + pinned + dq
        out = free & ((new < arm.lower) | (new > arm.upper))
        if not out.any():
            return pinned + dq
        delta = np.clip(new[out], arm.lower[out], arm.upper[out]) - q[out]
        e = e - jac[:, out] @ delta  # the task error left once those joints sit on their bounds
        pinned[out] = delta
        free &= ~out
        if not free.any():
            break
    return pinned


def solve_trajectory(arm: ArmModel, target_pos: np.ndarray, target_rot: np.ndarray, cfg: IKConfig) -> IKResult:
    """Solve every frame of ``(T, 3)`` positions and ``(T, 3, 3)`` rotations (target_workspace), each frame
    starting from the previous solution (the first from the arm's posture, with 5x the iterations)."""
    data = arm.model.createData()
    q_full = arm.q0.copy()
    w = np.array([1.0, 1.0, 1.0, cfg.rot_weight, cfg.rot_weight, cfg.rot_weight])
    t_len = target_pos.shape[0]
    qs = np.empty((t_len, len(arm.iq)))
    pos = np.empty((t_len, 3))
    rot = np.empty((t_len, 3, 3))
    its = np.zeros(t_len, dtype=np.int64)
    for t in range(t_len):
        limit = cfg.max_iterations * (5 if t == 0 else 1)
        for k in range(limit + 1):
            p, r = arm.fk(q_full, data)
            dp = target_pos[t] - p
            dr = matrix_to_rotvec(target_rot[t] @ r.T)
            if (np.linalg.norm(dp) < cfg.pos_tolerance and np.linalg.norm(dr) < cfg.rot_tolerance) or k == limit:
                break
            jac = arm.jacobian(data) * w[:, None]
            q = q_full[arm.iq]
            q_full[arm.iq] = np.clip(q + _step(arm, jac, np.concatenate([dp, dr]) * w, q, cfg), arm.lower, arm.upper)
        qs[t], pos[t], rot[t], its[t] = q_full[arm.iq], p, r, k
    return IKResult(qs, pos, rot, its)

