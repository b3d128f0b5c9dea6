"""Entry point of the ``trajbooster-gr00t`` distribution: registers the policy, its backbones and CLI."""

from __future__ import annotations

from trajbooster.core.hookspecs import hookimpl
from trajbooster_gr00t.backbones.base import KIND, Backbone
from trajbooster_gr00t.backbones.eagle import EagleBackbone, EagleBackboneConfig
from trajbooster_gr00t.backbones.small import SmallBackbone, SmallBackboneConfig
from trajbooster_gr00t.backend import Gr00tFlowPolicy
from trajbooster_gr00t.config import Gr00tFlowConfig


@hookimpl
def trajbooster_register(registry) -> None:
    """Register ``policy/gr00t_flow`` and the ``gr00t.backbone`` kind with ``small`` and ``eagle``."""
    registry.add_kind(KIND, Backbone, "vision-language backbone of the gr00t_flow policy")
    registry.add(KIND, "small", SmallBackbone, SmallBackboneConfig)
    registry.add(KIND, "eagle", EagleBackbone, EagleBackboneConfig)
    registry.add_policy("gr00t_flow", Gr00tFlowPolicy, Gr00tFlowConfig)


@hookimpl
def trajbooster_cli(cli) -> None:
    """Add ``gr00t-evaluate``."""
    from trajbooster_gr00t.cli import evaluate_command

    cli.add_command(evaluate_command)
