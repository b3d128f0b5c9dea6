"""One rollout of T manager steps in N environments: features, heuristic labels and tracking errors."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from trajbooster.core.rotations import quat_angle_error
from trajbooster.core.seeding import derive_seed
from trajbooster_g1.managers.base import stance_xy
from trajbooster_g1.retarget.env import HierarchicalEnv
from trajbooster_g1.retarget.reference import Reference
from trajbooster_g1.robot.pin_model import G1Pinocchio
from trajbooster_g1.training.labels import heuristic_labels
from trajbooster_g1.training.trajectories import TrajectoryConfig, make_reference


@dataclass(frozen=True)
class Rollout:
    """What a rollout produced.

    Attributes:
        x: ``(M, D)`` float32 features of the live (not yet ended) environments at each manager step.
        y: ``(M, 4)`` float32 heuristic labels for them.
        ep_cm: Mean wrist position error over hands, live steps after the blend (cm).
        er_deg: Mean wrist rotation error ``2 acos |<q, q*>|`` (deg).
        fall_rate: Fraction of environments that fell.
        env_steps: Control steps simulated (all environments).
    """

    x: np.ndarray
    y: np.ndarray
    ep_cm: float
    er_deg: float
    fall_rate: float
    env_steps: int


def make_references(env: HierarchicalEnv, obs, seed: int, cfgs: list[TrajectoryConfig], robot: G1Pinocchio,
                    motions: tuple[list[np.ndarray], float] | None = None) -> list[Reference]:
    """One generated reference per environment, env ``i`` from ``cfgs[i]`` seeded by ``(seed, i)``; arm motions
    from ``motions`` (recorded G1 data) when given."""
    return [make_reference(np.random.default_rng(derive_seed(seed, "traj", i)), cfgs[i], obs.ee_pos[i],
                           obs.ee_quat[i], env.dt, robot, motions) for i in range(env.num_envs)]


def collect(env: HierarchicalEnv, manager, refs: list[Reference], seeds: list[int], steps: int | None,
            policy: str, label_horizon_s: float = 1.0, obs=None, label_deadband: float = 0.05,
            label_yaw_deadband: float = 0.1, expert=None, label_moving_base: str = "pelvis",
            label_lookahead_s: float = 0.0) -> Rollout:
    """Run ``steps`` manager steps (None: until every reference ends) from freshly reset environments.

    Args:
        env: Environments, already reset with ``seeds`` when ``obs`` is given (else reset here).
        manager: The acting manager (a :class:`LearnedManager` when features are recorded).
        refs: One reference per environment (started with :meth:`HierarchicalEnv.begin` here).
        seeds: Seeds of the environment resets.
        steps: Manager steps ``T``.
        policy: ``"expert"`` (the heuristic labels act), ``"learner"`` (the manager acts, features and labels
            recorded) or ``"eval"`` (the manager acts, nothing recorded; any manager type).
        label_horizon_s: Horizon of the velocity labels (s).
        label_deadband: Base drift the velocity labels leave uncorrected on a still path (m), where the labels
            measure the base at the feet midpoint (see :mod:`~trajbooster_g1.training.labels`).
        label_yaw_deadband: Heading error the yaw labels leave uncorrected (rad).
        label_moving_base: Where the velocity labels measure the base while the path moves: ``"pelvis"`` or
            ``"stance"`` (the feet midpoint, as on a still path); see :mod:`~trajbooster_g1.training.labels`.
        label_lookahead_s: How far ahead the labels take the path's motion (s; 0: the paper's labels).
        expert: A manager whose commands are the labels (reset here with the same references), instead of
            the heuristic labels; None: heuristic labels.
    """
    n = env.num_envs
    if obs is None:
        obs = env.reset(list(range(n)), seeds)
    env.begin(list(range(n)), refs)
    limits = env.command_limits
    manager.reset(n, list(range(n)), refs, obs, limits)
    if expert is not None and policy in ("expert", "learner"):
        expert.reset(n, list(range(n)), refs, obs, limits)
    dec = manager.decimation(env.dt)
    horizon = int(round(label_horizon_s / env.dt))
    ahead = int(round(label_lookahead_s / env.dt))
    record = policy in ("expert", "learner")
    if label_moving_base not in ("pelvis", "stance"):
        raise ValueError(f"label_moving_base must be 'pelvis' or 'stance', got {label_moving_base!r}")
    if record:
        start = np.array([r.base[0, :2] for r in refs])
        stance_offset = start - stance_xy(obs)
        pelvis_offset = start - obs.base_pos[:, :2]
    xs, ys = [], []
    pe_sum, re_sum, count = 0.0, 0.0, 0
    t, sim_steps = 0, 0
    while (steps is None and not env.done.all()) or (steps is not None and t < steps):
        alive = ~env.done
        if record:
            x = manager.features(env.k, obs)
            if expert is None:
                moving = obs.base_pos[:, :2] + pelvis_offset if label_moving_base == "pelvis" else None
                y = heuristic_labels(refs, env.k, obs, horizon, limits, stance_xy(obs) + stance_offset,
                                     label_deadband, label_yaw_deadband, moving_xy=moving, lookahead_steps=ahead)
            else:
                y = expert.act(env.k, obs)
            # The learner acts on its raw (clipped) command: a manager's stand_deadband applies when it is
            # played (ManagerBase.act), not in these rollouts. With it here too, M = 10 at 20 iterations tracked
            # mobile references worse (3.26 cm against 2.90, both played with it): D keeps the plain policy's states.
            cmd = y if policy == "expert" else limits.clip(manager.predict(x))
            manager.push_history(cmd)
            xs.append(x[alive])
            ys.append(y[alive])
        else:
            cmd = manager.act(env.k, obs)
        for _ in range(dec):
            live = ~env.done
            obs = env.step(cmd)
            sim_steps += n
            pos, quat, _ = env.targets(env.k)
            after = live & np.array([int(env.k[i]) >= r.traj_start for i, r in enumerate(refs)])
            if after.any():
                pe_sum += float(np.linalg.norm(obs.ee_pos - pos, axis=-1)[after].sum())
                re_sum += float(quat_angle_error(obs.ee_quat, quat)[after].sum())
                count += 2 * int(after.sum())
        t += 1
    dim = manager.in_dim if record else 0
    x = np.concatenate(xs).astype(np.float32) if xs else np.zeros((0, dim), np.float32)
    y = np.concatenate(ys).astype(np.float32) if ys else np.zeros((0, 4), np.float32)
    return Rollout(x=x, y=y, ep_cm=100 * pe_sum / max(count, 1), er_deg=float(np.rad2deg(re_sum / max(count, 1))),
                   fall_rate=float(env.fell.mean()), env_steps=sim_steps)
