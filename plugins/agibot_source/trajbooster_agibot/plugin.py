"""Entry point of the ``trajbooster-agibot`` distribution (group ``trajbooster``, name ``agibot``)."""

from __future__ import annotations

from trajbooster.core.hookspecs import hookimpl


@hookimpl
def trajbooster_register(registry) -> None:
    """Register the ``agibot`` source and the ``agibot_to_target`` workspace mapper."""
    from trajbooster_agibot.config import AgibotMapperConfig, AgibotSourceConfig

    # implementations are imported when built (scipy, h5py), configs now
    registry.add("source", "agibot", "trajbooster_agibot.source:AgibotSource", AgibotSourceConfig)
    registry.add("workspace_mapper", "agibot_to_target", "trajbooster_agibot.mapper:AgibotToTarget",
                 AgibotMapperConfig)


@hookimpl
def trajbooster_cli(cli) -> None:
    """Add ``agibot-make-sample`` and ``agibot-inspect``."""
    from trajbooster_agibot.cli import inspect_command, make_sample_command

    cli.add_command(make_sample_command)
    cli.add_command(inspect_command)
