"""Entry point module: registers the component."""

from trajbooster.core import hookimpl
from trajbooster_npz_source.source import NpzSource, NpzSourceConfig


@hookimpl
def trajbooster_register(registry):
    registry.add_source("npz_episodes", NpzSource, NpzSourceConfig)
