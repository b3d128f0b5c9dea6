"""Entry point of the ``trajbooster-gr00t`` distribution: registers the policy, its backbones and CLI.

Registration imports configs and checks only; the torch implementations are imported when built.
"""

from __future__ import annotations

from trajbooster.core.hookspecs import hookimpl


@hookimpl
def trajbooster_register(registry) -> None:
    """Register ``policy/gr00t_flow`` and the ``gr00t.backbone`` kind with ``small`` and ``eagle``."""
    from trajbooster_gr00t.backbones.base import KIND, Backbone
    from trajbooster_gr00t.backbones.configs import EagleBackboneConfig, SmallBackboneConfig
    from trajbooster_gr00t.backbones.eagle_checks import EagleChecks
    from trajbooster_gr00t.checks import Gr00tFlowChecks
    from trajbooster_gr00t.config import Gr00tFlowConfig

    registry.add_kind(KIND, Backbone, "vision-language backbone of the gr00t_flow policy")
    registry.add(KIND, "small", "trajbooster_gr00t.backbones.small:SmallBackbone", SmallBackboneConfig,
                 checks=Backbone)
    registry.add(KIND, "eagle", "trajbooster_gr00t.backbones.eagle:EagleBackbone", EagleBackboneConfig,
                 checks=EagleChecks)
    registry.add_policy("gr00t_flow", "trajbooster_gr00t.backend:Gr00tFlowPolicy", Gr00tFlowConfig,
                        checks=Gr00tFlowChecks)


@hookimpl
def trajbooster_cli(cli) -> None:
    """Add ``gr00t-evaluate``."""
    from trajbooster_gr00t.cli import evaluate_command

    cli.add_command(evaluate_command)
