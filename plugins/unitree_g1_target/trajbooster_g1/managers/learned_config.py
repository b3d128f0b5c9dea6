"""Config and class-level checks of the ``learned`` manager, importable without torch (registration and
``trajbooster validate`` use them; the torch implementation is :mod:`.learned`)."""

from __future__ import annotations

from importlib import resources
from pathlib import Path
from typing import Literal, get_args

from pydantic import Field

from trajbooster_g1.managers.base import ManagerBase, ManagerConfigBase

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


class LearnedManagerChecks(ManagerBase):
    """What ``trajbooster validate`` asks of the ``learned`` manager (its implementation subclasses this)."""

    @classmethod
    def check_config(cls, config: LearnedManagerConfig) -> list[tuple[str, str]]:
        """A configured checkpoint file exists and its safetensors header reads."""
        if config.init != "checkpoint" or not isinstance(config.checkpoint, Path):
            return []
        if not config.checkpoint.is_file():
            return [("checkpoint", f"file not found: {config.checkpoint}")]
        from safetensors import safe_open

        try:  # the header only: cheap, and a corrupt file is found before any work
            with safe_open(str(config.checkpoint), "np") as f:
                f.metadata()
        except Exception as exc:
            return [("checkpoint", f"{config.checkpoint} is not a readable safetensors file ({exc})")]
        return []
