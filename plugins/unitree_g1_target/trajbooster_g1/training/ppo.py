"""The paper's PPO baseline: the same manager MLP trained by PPO (rsl-rl-lib) on a tracking reward.

The actor is an rsl-rl :class:`~rsl_rl.modules.ActorCritic` whose actor has the learned manager's layout
(``hidden`` widths, ELU), so its weights load into :class:`~trajbooster_g1.managers.learned.ManagerNet`
unchanged. Inputs are the manager features normalised with statistics of one expert rollout (as the
DAgger variants do); actions are normalised commands (:data:`ACTION_CENTER` + :data:`ACTION_SCALE` a).
Reward per manager step, averaged over its control steps and both hands:
``exp(-Ep / 5 cm) + 0.5 exp(-Er / 0.3 rad)``, and ``-fall_penalty`` on a fall (which ends the episode).
Each iteration is ``T`` manager steps in freshly reset environments (seeded by ``(seed, i)``); the last
step is a time-out (bootstrapped). Checkpoint and resume follow :class:`ManagerTrainer`.
"""

from __future__ import annotations

import contextlib
import io
import logging
from pathlib import Path

import numpy as np
import torch
from pydantic import Field

from trajbooster.core.rotations import quat_angle_error
from trajbooster.core.seeding import derive_seed
from trajbooster_g1.managers.learned import ACTION_CENTER, ACTION_SCALE
from trajbooster_g1.training.rollout import Rollout, make_references
from trajbooster_g1.training.trainer import ManagerTrainer, TrainConfig

log = logging.getLogger(__name__)


class PPOConfig(TrainConfig):
    """PPO settings on top of the shared training settings (``variant`` is ignored)."""

    ppo_epochs: int = Field(5, ge=1)
    ppo_minibatches: int = Field(4, ge=1)
    clip: float = Field(0.2, gt=0)
    gamma: float = Field(0.95, gt=0, le=1, description="discount per manager step")
    lam: float = Field(0.95, gt=0, le=1)
    entropy_coef: float = Field(0.005, ge=0)
    init_noise_std: float = Field(0.3, gt=0)
    fall_penalty: float = Field(5.0, ge=0)


class PPOTrainer(ManagerTrainer):
    """PPO training of the manager into ``output_dir`` (same files as :class:`ManagerTrainer`)."""

    def __init__(self, config: PPOConfig, output_dir: Path, registry=None):
        if config.manager.walk_gate:
            raise ValueError("PPOTrainer: manager.walk_gate is trained by imitation only (the PPO actor has the four "
                             "command outputs); set walk_gate false")
        super().__init__(config, output_dir, registry)
        from rsl_rl.algorithms import PPO
        from rsl_rl.modules import ActorCritic

        d = self.manager.in_dim
        hidden = list(config.manager.hidden)
        torch.manual_seed(derive_seed(config.seed, "ppo-init"))
        with contextlib.redirect_stdout(io.StringIO()):  # rsl-rl prints the networks
            self.policy = ActorCritic(d, d, 4, actor_hidden_dims=hidden, critic_hidden_dims=hidden,
                                      activation="elu", init_noise_std=config.init_noise_std)
        self.ppo = PPO(self.policy, num_learning_epochs=config.ppo_epochs, num_mini_batches=config.ppo_minibatches,
                       clip_param=config.clip, gamma=config.gamma, lam=config.lam, entropy_coef=config.entropy_coef,
                       learning_rate=config.lr, device="cpu")
        self.ppo.init_storage("rl", config.num_envs, config.rollout_steps, [d], [d], [4])
        self.opt = self.ppo.optimizer

    def _norm(self, x: np.ndarray) -> torch.Tensor:
        net = self.manager.net
        return ((torch.from_numpy(x) - net.obs_mean) / net.obs_std).float()

    def stage1(self) -> None:
        """Input statistics from one expert rollout (no imitation: PPO learns from reward only)."""
        r = self.rollout("stage1/0", "expert")
        net = self.manager.net
        net.obs_mean.copy_(torch.from_numpy(r.x.mean(0).astype(np.float64)))
        net.obs_std.copy_(torch.from_numpy(np.maximum(r.x.std(0), 1e-2).astype(np.float64)))
        self._sync()
        self._log(0, float("nan"), float("nan"), r)

    def _sync(self) -> None:
        """Copy the actor's weights into the manager network."""
        self.manager.net.net.load_state_dict({k: v.double() for k, v in self.policy.actor.state_dict().items()})

    def iterate(self, it: int) -> None:
        c = self.config
        torch.manual_seed(derive_seed(c.seed, "torch", it))
        env, m = self.env, self.manager
        n = env.num_envs
        seed = derive_seed(c.seed, f"iter/{it}")
        seeds = [derive_seed(seed, "env", i) for i in range(n)]
        obs = env.reset(list(range(n)), seeds)
        refs = make_references(env, obs, seed, self.reference_configs(seed), self.robot, self.motions)
        env.begin(list(range(n)), refs)
        m.reset(n, list(range(n)), refs, obs, env.command_limits)
        dec = m.decimation(env.dt)
        self.policy.train()
        pe_all, re_all = [], []
        ended = np.zeros(n, bool)
        for t in range(c.rollout_steps):
            x = self._norm(m.features(env.k, obs))
            a = self.ppo.act(x, x)
            cmd = env.command_limits.clip(ACTION_CENTER + ACTION_SCALE * a.double().numpy())
            m.push_history(cmd)
            pe, re = np.zeros(n), np.zeros(n)
            for _ in range(dec):
                obs = env.step(cmd)
                pos, quat, _ = env.targets(env.k)
                pe += np.linalg.norm(obs.ee_pos - pos, axis=-1).mean(1) / dec
                re += quat_angle_error(obs.ee_quat, quat).mean(1) / dec
                self.env_steps += n
            live = ~ended
            pe_all.append(pe[live])
            re_all.append(re[live])
            reward = np.exp(-pe / 0.05) + 0.5 * np.exp(-re / 0.3) - c.fall_penalty * (env.fell & live)
            done = env.fell & live
            ended |= env.done
            last = t == c.rollout_steps - 1
            infos = {"time_outs": torch.full((n,), float(last))}
            self.ppo.process_env_step(torch.from_numpy(reward * live).float(),
                                      torch.from_numpy(done | last).float(), infos)
        self.ppo.compute_returns(self._norm(m.features(env.k, obs)))
        out = self.ppo.update()
        self._sync()
        loss = float(out["surrogate"]) if isinstance(out, dict) and "surrogate" in out else float("nan")
        pe_c, re_c = np.concatenate(pe_all), np.concatenate(re_all)
        empty = np.zeros((0, 4), np.float32)
        self._log(it, loss, float("nan"), Rollout(x=empty, y=empty, ep_cm=100 * float(pe_c.mean()),
                                                   er_deg=float(np.rad2deg(re_c.mean())),
                                                   fall_rate=float(env.fell.mean()), env_steps=0))

    @property
    def name(self) -> str:
        return "ppo"

    def _save_extra(self, folder: Path) -> None:
        torch.save(self.policy.state_dict(), folder / "policy.pt")

    def _load_extra(self, folder: Path) -> None:
        self.policy.load_state_dict(torch.load(folder / "policy.pt", weights_only=True))
