"""Class-level checks of the ``gr00t_flow`` policy, importable without torch (``trajbooster validate``)."""

from __future__ import annotations

from trajbooster.core.interfaces import PolicyBackend
from trajbooster.core.types import Layout
from trajbooster_gr00t.config import Gr00tFlowConfig
from trajbooster_gr00t.presets import MAX_ACTION_DIM, MAX_STATE_DIM


class Gr00tFlowChecks(PolicyBackend):
    """What ``trajbooster validate`` asks of ``gr00t_flow`` (the backend subclasses this)."""

    @classmethod
    def check_config(cls, config: Gr00tFlowConfig) -> list[tuple[str, str]]:
        """The backbone's problems (e.g. eagle weights or flash-attn missing), under ``backbone.``."""
        from trajbooster.core.plugins import get_registry

        entry = get_registry().get("gr00t.backbone", config.backbone.type)
        return [(f"backbone.{f}", m) for f, m in entry.checks.check_config(config.backbone)]

    @classmethod
    def check_layouts(cls, config: Gr00tFlowConfig, state: Layout, action: Layout) -> list[str]:
        """The head takes at most 64 state dimensions. The action's width is checked when the data is known:
        a layout wider than 32 fits if no more than 32 of its columns vary (e.g. base velocities a standing
        worker never commands), which only the dataset's statistics tell."""
        return state_width_problems(state.dim)


def state_width_problems(state_dim: int) -> list[str]:
    """A state wider than the head's padded 64 dimensions."""
    if state_dim > MAX_STATE_DIM:
        return [f"observation.state has {state_dim} dimensions; the head takes at most {MAX_STATE_DIM}"]
    return []


def width_problems(state_dim: int, action_dim: int, varying: int | None = None) -> list[str]:
    """What does not fit the head's padded widths (``varying``: how many action dimensions are not constant in
    the data, when known; a wider action fits if no more than 32 of them vary)."""
    out = state_width_problems(state_dim)
    if action_dim > MAX_ACTION_DIM and (varying is None or varying > MAX_ACTION_DIM):
        what = f"{action_dim} dimensions" + (f", {varying} of them varying" if varying is not None else "")
        out.append(f"action has {what}; the head takes at most {MAX_ACTION_DIM}")
    return out
