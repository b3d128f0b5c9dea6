"""Training the learned manager: Algorithm 1 of the paper (harmonized online DAgger) and its baselines.

Stage 1: expert rollouts (the heuristic labels drive the worker while the arms replay augmented G1 arm
motions) fill the aggregation set D; input normalisation is taken from it and the MLP is fitted on D.
Stage 2, each iteration ``i``: the current manager runs ``T`` manager steps in ``N`` freshly reset
environments (seeded by ``(seed, i)``, so iterations are reproducible on their own); then by variant

* ``online_dagger`` (harmonized, the paper's): ``L_rollout`` (``epochs`` x ``minibatches`` on the rollout);
  every ``M`` iterations the rollout is aggregated into D and ``L_DA`` (``da_updates`` batches from D) runs.
  ``M = 1`` is the paper's "online DAgger (M = 1)" baseline, ``M = 10`` its choice;
* ``standard_dagger``: aggregate every iteration, ``L_DA`` only;
* ``online_learning``: ``L_rollout`` only.

D is a bounded ring buffer (``buffer_size``). After every iteration a checkpoint (weights, optimiser state,
D, the log) is written atomically to ``output_dir/checkpoint``; a new run with the same output folder
resumes there and reproduces an uninterrupted run exactly. Logs: ``log.csv`` and ``curves.png``.
"""

from __future__ import annotations

import csv
import json
import logging
import shutil
import time
from pathlib import Path
from typing import Literal

import numpy as np
import torch
from pydantic import BaseModel, ConfigDict, Field

from trajbooster.core import progress
from trajbooster.core.config import component
from trajbooster.core.seeding import derive_seed
from trajbooster_g1.managers.learned import ACTION_CENTER, ACTION_SCALE, LearnedManager, LearnedManagerConfig
from trajbooster_g1.managers.planner import PlannerManager, PlannerManagerConfig
from trajbooster_g1.retarget.env import HierarchicalEnv
from trajbooster_g1.robot.pin_model import G1Pinocchio
from trajbooster_g1.sim import SimConfig
from trajbooster_g1.training.buffer import RingBuffer
from trajbooster_g1.training.rollout import Rollout, collect, make_references
from trajbooster_g1.training.seed_data import load_arm_motions
from trajbooster_g1.training.trajectories import TrajectoryConfig
from trajbooster_g1.workers.base import CommandLimits

log = logging.getLogger(__name__)
LOG_FIELDS = ("iteration", "env_steps", "wall_s", "loss_rollout", "loss_da", "buffer", "ep_cm", "er_deg", "fall_rate")


class TrainConfig(BaseModel):
    """Settings of a manager training run (sizes for a 2-core CPU; the paper used 512 envs x 200 iterations)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    variant: Literal["online_dagger", "standard_dagger", "online_learning"] = "online_dagger"
    aggregate_every: int = Field(10, ge=1, description="M: aggregate into D every M iterations (online_dagger)")
    iterations: int = Field(20, ge=0)
    num_envs: int = Field(32, ge=1)
    rollout_steps: int = Field(50, ge=1, description="T: manager steps per iteration")
    stage1_rollouts: int = Field(2, ge=1, description="expert rollouts that seed D")
    stage1_updates: int = Field(400, ge=0, description="L_DA batches on the seed set")
    buffer_size: int = Field(60_000, ge=1, description="capacity of D (rows)")
    epochs: int = Field(5, ge=1, description="L_rollout epochs over each rollout")
    minibatches: int = Field(8, ge=1, description="minibatches per L_rollout epoch")
    da_updates: int = Field(50, ge=1, description="L_DA batches per aggregation")
    da_batch: int = Field(2048, ge=1, description="L_DA batch size")
    lr: float = Field(1e-3, gt=0)
    gate_weight: float = Field(0.1, ge=0, description="weight of the walk-gate loss (managers with walk_gate)")
    label_horizon_s: float = Field(1.0, gt=0)
    label_deadband: float = Field(0.05, ge=0, description="base drift the velocity labels leave uncorrected while "
                                                          "the reference's path is still (m)")
    label_yaw_deadband: float = Field(0.1, ge=0, description="heading error the yaw labels leave uncorrected (rad)")
    label_moving_base: Literal["pelvis", "stance"] = Field(
        "pelvis", description="where the velocity labels measure the base while the reference's path moves: the "
                              "pelvis (the wrists were made around the pelvis path) or the feet midpoint")
    label_lookahead_s: float = Field(0.0, ge=0, description="the velocity / turn labels take the path's motion this "
                                                            "far ahead (s; 0: the paper's labels)")
    expert: Literal["heuristic", "planner"] = Field(
        "heuristic", description="labels: the paper's heuristic labels from the augmentation's base path, or "
                                 "the commands of the offline planner manager on the same references")
    mobile_fraction: float | None = Field(None, ge=0, le=1,
                                          description="share of mobile references; None: 0.5 if the worker walks")
    seed: int = 0
    manager: LearnedManagerConfig = Field(default_factory=lambda: LearnedManagerConfig(init="random"))
    trajectories: TrajectoryConfig = Field(default_factory=lambda: TrajectoryConfig(duration_s=5.0))
    arm_ik: component("g1.arm_ik") = Field(
        default_factory=lambda: {"type": "dls", "iterations_per_step": 1, "waist": "all"}, validate_default=True)
    worker: component("g1.worker") = Field(default_factory=lambda: {"type": "model_based"}, validate_default=True)
    sim: SimConfig = Field(default_factory=SimConfig)


class ManagerTrainer:
    """Runs (or resumes) one training of the learned manager into ``output_dir``."""

    def __init__(self, config: TrainConfig, output_dir: Path, registry=None):
        if registry is None:
            from trajbooster.core.plugins import get_registry

            registry = get_registry()
        self.config, self.out = config, Path(output_dir)
        self.manager = LearnedManager(config.manager)
        self.env = HierarchicalEnv(config.num_envs, config.sim, registry.create("g1.arm_ik", config.arm_ik),
                                   registry.create("g1.worker", config.worker))
        self.robot = G1Pinocchio()
        self.opt = torch.optim.Adam(self.manager.net.parameters(), lr=config.lr)
        self.buffer = RingBuffer(config.buffer_size, self.manager.in_dim)
        self.rows: list[dict[str, float]] = []
        self.iteration = 0
        self.env_steps = 0
        ds = config.trajectories.seed_dataset
        self.motions = load_arm_motions(ds) if ds is not None else None
        self.expert = PlannerManager(PlannerManagerConfig()) if config.expert == "planner" else None
        walks = "walk" in self.env.worker.capabilities
        self.mobile_fraction = config.mobile_fraction if config.mobile_fraction is not None else (0.5 if walks else 0.0)
        if self.mobile_fraction > 0:
            check_mobile_speeds(config.trajectories, self.env.command_limits)

    def reference_configs(self, seed: int) -> list[TrajectoryConfig]:
        """One reference config per environment: mobile with probability ``mobile_fraction`` (seeded)."""
        n = self.env.num_envs
        mobile = np.random.default_rng(derive_seed(seed, "mobile")).uniform(size=n) < self.mobile_fraction
        return [self.config.trajectories.model_copy(update={"mobile": bool(m)}) for m in mobile]

    # data -----------------------------------------------------------------------------------------
    def rollout(self, tag: str, policy: str) -> Rollout:
        """Reset every environment and run one rollout seeded by ``tag``."""
        c = self.config
        seed = derive_seed(c.seed, tag)
        n = self.env.num_envs
        seeds = [derive_seed(seed, "env", i) for i in range(n)]
        obs = self.env.reset(list(range(n)), seeds)
        refs = make_references(self.env, obs, seed, self.reference_configs(seed), self.robot, self.motions)
        r = collect(self.env, self.manager, refs, seeds, c.rollout_steps, policy, c.label_horizon_s, obs=obs,
                    label_deadband=c.label_deadband, label_yaw_deadband=c.label_yaw_deadband, expert=self.expert,
                    label_moving_base=c.label_moving_base, label_lookahead_s=c.label_lookahead_s)
        self.env_steps += r.env_steps
        return r

    # optimisation ---------------------------------------------------------------------------------
    def _loss(self, x: np.ndarray, y: np.ndarray) -> torch.Tensor:
        """MSE on the normalised command; with a walk gate, plus ``gate_weight`` times the binary cross-entropy
        of the gate logit against "the label has a non-zero velocity"."""
        target = torch.from_numpy((y - ACTION_CENTER) / ACTION_SCALE)
        out = self.manager.net(torch.from_numpy(x.astype(np.float64)))
        loss = torch.nn.functional.mse_loss(out[:, :4], target)
        if self.manager.config.walk_gate:
            walks = torch.from_numpy(np.any(np.abs(y[:, :3]) > 1e-6, axis=1).astype(np.float64))
            loss = loss + self.config.gate_weight * torch.nn.functional.binary_cross_entropy_with_logits(
                out[:, 4], walks)
        return loss

    def _step(self, x: np.ndarray, y: np.ndarray) -> float:
        loss = self._loss(x, y)
        self.opt.zero_grad()
        loss.backward()
        self.opt.step()
        return float(loss.detach())

    def fit_rollout(self, r: Rollout, rng: np.random.Generator) -> float:
        """``L_rollout``: ``epochs`` passes of ``minibatches`` shuffled minibatches over the rollout."""
        losses = []
        for _ in range(self.config.epochs):
            for idx in np.array_split(rng.permutation(len(r.x)), self.config.minibatches):
                if idx.size:
                    losses.append(self._step(r.x[idx], r.y[idx]))
        return float(np.mean(losses)) if losses else float("nan")

    def fit_da(self, updates: int, rng: np.random.Generator) -> float:
        """``L_DA``: ``updates`` batches of ``da_batch`` rows drawn from D."""
        x, y = self.buffer.arrays()
        losses = [self._step(x[i], y[i]) for i in (rng.integers(0, len(x), min(self.config.da_batch, len(x)))
                                                   for _ in range(updates))]
        return float(np.mean(losses)) if losses else float("nan")

    # the algorithm --------------------------------------------------------------------------------
    def stage1(self) -> None:
        """Expert rollouts -> D, input normalisation from D, and ``stage1_updates`` of ``L_DA``."""
        c = self.config
        for j in range(c.stage1_rollouts):
            r = self.rollout(f"stage1/{j}", "expert")
            self.buffer.add(r.x, r.y)
        x, _ = self.buffer.arrays()
        net = self.manager.net
        net.obs_mean.copy_(torch.from_numpy(x.mean(0).astype(np.float64)))
        net.obs_std.copy_(torch.from_numpy(np.maximum(x.std(0), 1e-2).astype(np.float64)))
        loss = self.fit_da(c.stage1_updates, np.random.default_rng(derive_seed(c.seed, "fit", 0)))
        self._log(0, float("nan"), loss, r)

    def iterate(self, it: int) -> None:
        """One stage-2 iteration."""
        c = self.config
        torch.manual_seed(derive_seed(c.seed, "torch", it))
        rng = np.random.default_rng(derive_seed(c.seed, "fit", it))
        r = self.rollout(f"iter/{it}", "learner")
        loss_r = loss_da = float("nan")
        if c.variant in ("online_dagger", "online_learning"):
            loss_r = self.fit_rollout(r, rng)
        if c.variant == "standard_dagger" or (c.variant == "online_dagger" and it % c.aggregate_every == 0):
            self.buffer.add(r.x, r.y)
            loss_da = self.fit_da(c.da_updates, rng)
        self._log(it, loss_r, loss_da, r)

    def _log(self, it: int, loss_r: float, loss_da: float, r: Rollout) -> None:
        self.iteration = it
        row = {"iteration": it, "env_steps": self.env_steps, "wall_s": round(time.perf_counter() - self._t0, 2),
               "loss_rollout": loss_r, "loss_da": loss_da, "buffer": self.buffer.size, "ep_cm": r.ep_cm,
               "er_deg": r.er_deg, "fall_rate": r.fall_rate}
        self.rows.append(row)
        log.info("manager training %s", row)

    def run(self) -> Path:
        """Train (resuming from ``output_dir/checkpoint`` when present); returns the final weights file."""
        self.out.mkdir(parents=True, exist_ok=True)
        self._t0 = time.perf_counter()
        (self.out / "config.json").write_text(self.config.model_dump_json(indent=1))
        if (self.out / "checkpoint").is_dir():
            self.load_checkpoint()
        else:
            self.stage1()
            self.save_checkpoint()
        with progress.task(f"training manager ({self.name})", total=self.config.iterations) as bar:
            bar.advance(self.iteration)
            for it in range(self.iteration + 1, self.config.iterations + 1):
                self.iterate(it)
                self.save_checkpoint()
                bar.advance(1, ep_cm=round(self.rows[-1]["ep_cm"], 2))
        final = self.out / "manager.safetensors"
        self.manager.save(final, {"train_config": self.config.model_dump_json()})
        self.write_logs()
        return final

    # checkpoints and logs -------------------------------------------------------------------------
    def save_checkpoint(self) -> None:
        """Atomically write weights, optimiser state, D and the log to ``output_dir/checkpoint``."""
        tmp = self.out / "checkpoint.tmp"
        shutil.rmtree(tmp, ignore_errors=True)
        tmp.mkdir()
        self.manager.save(tmp / "manager.safetensors", exact=True)
        torch.save(self.opt.state_dict(), tmp / "optimizer.pt")
        self._save_extra(tmp)
        (tmp / "state.json").write_text(json.dumps({"iteration": self.iteration, "env_steps": self.env_steps,
                                                    "rows": self.rows}))
        final = self.out / "checkpoint"
        old = self.out / "checkpoint.old"
        if final.exists():
            final.rename(old)
        tmp.rename(final)
        shutil.rmtree(old, ignore_errors=True)

    def _save_extra(self, folder: Path) -> None:
        self.buffer.save(folder / "buffer.npz")

    def _load_extra(self, folder: Path) -> None:
        self.buffer = RingBuffer.load(folder / "buffer.npz", self.manager.in_dim)

    def load_checkpoint(self) -> None:
        """Restore what :meth:`save_checkpoint` wrote (weights-only loading)."""
        ck = self.out / "checkpoint"
        self.manager.load(ck / "manager.safetensors")
        self.opt.load_state_dict(torch.load(ck / "optimizer.pt", weights_only=True))
        self._load_extra(ck)
        state = json.loads((ck / "state.json").read_text())
        self.iteration, self.env_steps, self.rows = state["iteration"], state["env_steps"], state["rows"]
        log.info("resumed manager training at iteration %d", self.iteration)

    def write_logs(self) -> None:
        """``log.csv`` and ``curves.png`` (tracking error and losses per iteration)."""
        with open(self.out / "log.csv", "w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=LOG_FIELDS)
            w.writeheader()
            w.writerows(self.rows)
        plot_curves({self.name: self.rows}, self.out / "curves.png")

    @property
    def name(self) -> str:
        """Variant name used in logs and plots."""
        return self.config.variant


def check_mobile_speeds(cfg: TrajectoryConfig, limits: CommandLimits) -> None:
    """Refuse mobile training references whose base moves faster than the worker can walk.

    A base path beyond the worker's velocity limits cannot be followed: the robot falls behind, the episode
    ends (wrist too far) or falls, and the labels then describe states no manager can recover from (measured
    with the walking ``model_based`` worker and the former default speeds 0.5 / 0.25 / 0.5: 44 % of the
    expert's own training rollouts fell and every learner rollout after the second iteration).

    Raises:
        ValueError: naming the speed component and both values.
    """
    for name, speed, (lo, hi) in zip(("vx", "vy", "vyaw"), cfg.max_speed, (limits.vx, limits.vy, limits.vyaw),
                                     strict=True):
        limit = min(abs(lo), abs(hi))
        if speed > limit + 1e-9:
            raise ValueError(f"trajectories.max_speed: |{name}| {speed} of the mobile references exceeds the worker's "
                             f"limit {limit}; lower it or give the worker higher limits")


def plot_curves(runs: dict[str, list[dict[str, float]]], path: Path) -> None:
    """Learning curves (rollout Ep, Er and losses against iterations) of one or more runs into a PNG."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(13, 3.6))
    for name, rows in runs.items():
        it = [r["iteration"] for r in rows]
        axes[0].plot(it, [r["ep_cm"] for r in rows], label=name)
        axes[1].plot(it, [r["er_deg"] for r in rows], label=name)
        loss = [r["loss_rollout"] if r["loss_rollout"] == r["loss_rollout"] else r["loss_da"] for r in rows]
        axes[2].plot(it, loss, label=name)
    for ax, title in zip(axes, ("rollout Ep (cm)", "rollout Er (deg)", "training loss"), strict=True):
        ax.set_title(title)
        ax.set_xlabel("iteration")
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
