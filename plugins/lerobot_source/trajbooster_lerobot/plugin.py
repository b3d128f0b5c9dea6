"""Entry point of the ``trajbooster-lerobot`` distribution (group ``trajbooster``, name ``lerobot``)."""

from __future__ import annotations

from trajbooster.core.hookspecs import hookimpl


@hookimpl
def trajbooster_register(registry) -> None:
    """Register the ``lerobot`` source and the pass-through workspace mapper ``identity``."""
    from trajbooster_lerobot.config import LeRobotSourceConfig
    from trajbooster_lerobot.identity import IdentityMapper, IdentityMapperConfig
    from trajbooster_lerobot.source import LeRobotSource

    registry.add_source("lerobot", LeRobotSource, LeRobotSourceConfig)
    registry.add_workspace_mapper("identity", IdentityMapper, IdentityMapperConfig)


@hookimpl
def trajbooster_cli(cli) -> None:
    """Add ``trajbooster lerobot-make-sample``."""
    from trajbooster_lerobot.cli import make_sample_command

    cli.add_command(make_sample_command)
