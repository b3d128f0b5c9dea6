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
from importlib import resources
from pathlib import Path
from typing import Literal, get_args

import numpy as np
import torch
from pydantic import Field
from safetensors.torch import load_file, save_file

from trajbooster_g1.managers.base import ManagerBase, ManagerConfigBase
from trajbooster_g1.managers.features import feature_dim, manager_features
from trajbooster_g1.sim.observation import Observation

ACTION_CENTER = np.array([0.2, 0.0, 0.0, 0.55])
"""Centre of the label ranges ``vx in [-0.8, 1.2], vy in [-0.5, 0.5], vyaw in [-1, 1], h in [0.3, 0.8]``."""
ACTION_SCALE = np.array([1.0, 0.5, 1.0, 0.25])
"""Half-widths of those ranges."""


ARCHITECTURE_FIELDS = ("hidden", "future_s", "history", "rate_hz", "walk_gate")
"""Config fields a checkpoint carries and must match: a manager is played with the settings it was trained with."""


PackagedCheckpoint = Literal["default", "walking"]
PACKAGED_CHECKPOINTS: tuple[str, ...] = get_args(PackagedCheckpoint)
"""Names of the checkpoints committed inside the package (``checkpoints/manager_<name>.safetensors``, see
its README): ``default`` trained with the squat-only ``model_based`` worker on static references,
``walking`` with its walking mode on static and mobile references (half and half)."""


def packaged_checkpoint(name: str = "default") -> Path:
    """The committed manager checkpoint ``name`` (one of :data:`PACKAGED_CHECKPOINTS`) inside the package."""
    if name not in PACKAGED_CHECKPOINTS:
        raise ValueError(f"no packaged manager checkpoint {name!r}; packaged: {list(PACKAGED_CHECKPOINTS)}")
    return Path(str(resources.files("trajbooster_g1") / "checkpoints" / f"manager_{name}.safetensors"))


class LearnedManagerConfig(ManagerConfigBase):
    """Settings of the learned manager."""

    type: Literal["learned"] = "learned"
    checkpoint: PackagedCheckpoint | Path | None = Field(
        None, description="safetensors weights, or the name of a checkpoint committed in the package ('default', "
                          "trained with the standing worker; 'walking', with the walking worker); None: 'default'")
    hidden: tuple[int, ...] = Field((256, 256), min_length=1, description="hidden layer widths (ELU)")
    future_s: tuple[float, ...] = Field((0.2, 0.4, 0.6, 1.0), description="look-ahead times of the targets (s)")
    history: int = Field(3, ge=0, description="past commands in the input")
    init: Literal["checkpoint", "random"] = Field(
        "checkpoint", description="'random' starts untrained (training); 'checkpoint' loads weights")
    seed: int = Field(0, description="seed of a random initialisation")
    walk_gate: bool = Field(False, description="a fifth output decides walk / stand; standing sends zero velocities")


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


class LearnedManager(ManagerBase):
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

    @classmethod
    def check_config(cls, config: LearnedManagerConfig) -> list[tuple[str, str]]:
        if config.init != "checkpoint" or not isinstance(config.checkpoint, Path):
            return []
        if not config.checkpoint.is_file():
            return [("checkpoint", f"file not found: {config.checkpoint}")]
        from safetensors import safe_open

        try:  # the header only: cheap, and a corrupt file is found before any work
            with safe_open(str(config.checkpoint), "pt") as f:
                f.metadata()
        except Exception as exc:
            return [("checkpoint", f"{config.checkpoint} is not a readable safetensors file ({exc})")]
        return []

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
