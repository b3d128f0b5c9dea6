"""Entry point of the ``trajbooster-lerobot`` distribution (group ``trajbooster``, name ``lerobot``)."""

from __future__ import annotations

from trajbooster.core.hookspecs import hookimpl


@hookimpl
def trajbooster_register(registry) -> None:
    """Register the ``lerobot`` source and the pass-through workspace mapper ``identity``. Implementations are
    named as ``"module:Class"`` so that listing plugins does not import the source's SciPy / LeRobot stack."""
    from trajbooster_lerobot.config import LeRobotSourceConfig
    from trajbooster_lerobot.identity import IdentityMapperConfig

    registry.add_source("lerobot", "trajbooster_lerobot.source:LeRobotSource", LeRobotSourceConfig)
    registry.add_workspace_mapper("identity", "trajbooster_lerobot.identity:IdentityMapper", IdentityMapperConfig)


@hookimpl
def trajbooster_cli(cli) -> None:
    """Add ``trajbooster lerobot-make-sample``."""
    from trajbooster_lerobot.cli import make_sample_command

    cli.add_command(make_sample_command)
