"""The ``learned`` manager: an MLP from wrist targets (now and ahead), wrist poses, body state and a short
command history (:mod:`.features`) to ``[vx, vy, vyaw, h]``.

Weights live in a safetensors file (loaded weights-only; tensors ``net.*``, ``obs_mean``, ``obs_std``) whose
metadata holds the architecture (``hidden``, ``future_steps``, ``history``, ``rate_hz``); the rate in the
file must equal the config's, so a manager trained at one rate cannot be played at another. Outputs are
learned in units normalised by :data:`ACTION_SCALE` around :data:`ACTION_CENTER`.

With ``walk_gate`` the MLP has a fifth output, the logit of "the expert walks here" (any non-zero velocity
label); where it is negative the velocities are sent as exactly zero. A walking worker steps for any non-zero
velocity, and a regression head alone never outputs exactly zero: trained on static tasks, where the expert
says zero, it still sent creeping velocities (98 % of commands non-zero, median |vyaw| 0.06 rad/s), so the
worker stepped 86 % of the time and fell in 22-41 % of static episodes (measured).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import torch
from safetensors.torch import load_file, save_file

from trajbooster_g1.managers.features import feature_dim, manager_features
from trajbooster_g1.managers.learned_config import (  # noqa: F401  (ARCHITECTURE_FIELDS, PACKAGED_CHECKPOINTS: re-exported)
    ARCHITECTURE_FIELDS,
    PACKAGED_CHECKPOINTS,
    LearnedManagerChecks,
    LearnedManagerConfig,
    packaged_checkpoint,
)
from trajbooster_g1.sim.observation import Observation

ACTION_CENTER = np.array([0.2, 0.0, 0.0, 0.55])
"""Centre of the label ranges ``vx in [-0.8, 1.2], vy in [-0.5, 0.5], vyaw in [-1, 1], h in [0.3, 0.8]``."""
ACTION_SCALE = np.array([1.0, 0.5, 1.0, 0.25])
"""Half-widths of those ranges."""


class ManagerNet(torch.nn.Module):
    """Normalised-input MLP: ``(B, D)`` features -> ``(B, 4)`` normalised command (and the walk logit)."""

    def __init__(self, in_dim: int, hidden: tuple[int, ...], outputs: int = 4):
        super().__init__()
        layers: list[torch.nn.Module] = []
        d = in_dim
        for h in hidden:
            layers += [torch.nn.Linear(d, h), torch.nn.ELU()]
            d = h
        layers.append(torch.nn.Linear(d, outputs))
        self.net = torch.nn.Sequential(*layers)
        self.register_buffer("obs_mean", torch.zeros(in_dim))
        self.register_buffer("obs_std", torch.ones(in_dim))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.net((x - self.obs_mean) / self.obs_std)


class LearnedManager(LearnedManagerChecks):
    """MLP manager trained by harmonized online DAgger (see :mod:`trajbooster_g1.training`)."""

    def __init__(self, config: LearnedManagerConfig):
        super().__init__(config)
        self.dt = 0.02
        self.in_dim = feature_dim(len(config.future_s), config.history)
        torch.manual_seed(config.seed)
        self.net = ManagerNet(self.in_dim, tuple(config.hidden), 5 if config.walk_gate else 4).double()
        if config.init == "checkpoint":
            ck = config.checkpoint
            self.load(ck if isinstance(ck, Path) else packaged_checkpoint(ck or "default"))
        self.hist = np.zeros((0, config.history, 4))

    # persistence --------------------------------------------------------------------------------
    def metadata(self) -> dict[str, str]:
        """Architecture stored beside the weights."""
        c = self.config
        return {"format": "trajbooster_g1.manager/1", "hidden": json.dumps(list(c.hidden)),
                "future_s": json.dumps(list(c.future_s)), "history": str(c.history), "rate_hz": repr(c.rate_hz),
                "walk_gate": json.dumps(c.walk_gate)}

    def save(self, path: Path, extra: dict[str, str] | None = None, exact: bool = False) -> None:
        """Write the weights and architecture metadata to a safetensors file.

        Args:
            path: Output file.
            extra: More metadata entries.
            exact: Keep float64 (training checkpoints, for exact resume); float32 otherwise.
        """
        dtype = torch.float64 if exact else torch.float32
        tensors = {k: v.detach().to(dtype).contiguous() for k, v in self.net.state_dict().items()}
        save_file(tensors, str(path), metadata={**self.metadata(), **(extra or {})})

    def load(self, path: Path) -> None:
        """Load weights saved by :meth:`save` (weights only: safetensors cannot carry code).

        Raises:
            FileNotFoundError: no such file. ValueError: its architecture or rate differs from the config.
        """
        path = Path(path)
        if not path.is_file():
            raise FileNotFoundError(f"manager checkpoint {path} not found")
        from safetensors import safe_open

        from trajbooster.core.errors import CheckpointError

        try:  # an untrusted file: whatever the parser raises means it is not a readable checkpoint
            with safe_open(str(path), "pt") as f:
                meta = f.metadata() or {}
            weights = load_file(str(path))
        except Exception as exc:
            raise CheckpointError(f"manager checkpoint {path}: not a readable safetensors file ({exc})") from None
        mine = self.metadata()
        meta.setdefault("walk_gate", "false")    # checkpoints written before the gate existed
        for key in ARCHITECTURE_FIELDS:
            if meta.get(key) != mine[key]:
                raise CheckpointError(f"manager checkpoint {path}: {key} is {meta.get(key)} but the config says "
                                      f"{mine[key]}")
        try:
            self.net.load_state_dict({k: v.double() for k, v in weights.items()})
        except RuntimeError as exc:
            raise CheckpointError(f"manager checkpoint {path}: tensors do not fit the network ({exc})") from None

    # acting -------------------------------------------------------------------------------------
    def future_steps(self, dt: float) -> list[int]:
        """Look-ahead offsets in control steps."""
        return [int(round(s / dt)) for s in self.config.future_s]

    def _reset(self, num_envs: int, env_ids: list[int], obs: Observation) -> None:
        if self.hist.shape[0] != num_envs:
            self.hist = np.zeros((num_envs, self.config.history, 4))
        r = next(r for r in self.refs if r is not None)
        self.dt = r.dt
        self.hist[env_ids] = (0.0, 0.0, 0.0, self.limits.height[1])

    def features(self, step: np.ndarray, obs: Observation) -> np.ndarray:
        """``(N, D)`` input features at the current state (see :mod:`.features`)."""
        return manager_features(obs, self.refs, step, self.future_steps(self.dt), self.hist)

    def predict(self, feats: np.ndarray) -> np.ndarray:
        """``(N, D)`` features -> ``(N, 4)`` command in physical units (not clipped; gated velocities zero)."""
        with torch.no_grad():
            out = self.net(torch.from_numpy(np.ascontiguousarray(feats, dtype=np.float64))).numpy()
        cmd = ACTION_CENTER + ACTION_SCALE * out[:, :4]
        if self.config.walk_gate:
            cmd[out[:, 4] < 0.0, :3] = 0.0
        return cmd

    def push_history(self, cmd: np.ndarray) -> None:
        """Append the commands actually sent (clipped) to the history."""
        if self.config.history:
            self.hist = np.concatenate([self.hist[:, 1:], cmd[:, None]], 1)

    def _act(self, step: np.ndarray, obs: Observation) -> np.ndarray:
        return self.predict(self.features(step, obs))

    def act(self, step: np.ndarray, obs: Observation) -> np.ndarray:
        cmd = super().act(step, obs)
        self.push_history(cmd)
        return cmd
