"""Hook specifications: the whole plugin contract of the core, in one place.

A plugin is a module (or object) exposed through the entry-point group ``trajbooster``::

    [project.entry-points.trajbooster]
    my_plugin = "my_package.plugin"

whose hook implementations are marked with :data:`hookimpl`. Built-in components use the same path.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import pluggy

if TYPE_CHECKING:
    import click

    from trajbooster.core.registry import Registry

PROJECT = "trajbooster"
hookspec = pluggy.HookspecMarker(PROJECT)
hookimpl = pluggy.HookimplMarker(PROJECT)
"""Marker for plugin hook implementations: ``@hookimpl def trajbooster_register(registry): ...``."""


@hookspec
def trajbooster_register(registry: Registry) -> None:
    """Register components.

    Called once per plugin when plugins load, with a registry view bound to the plugin's
    distribution. Call ``registry.add(kind, name, cls, config_cls)`` (or ``add_source`` and friends)
    for each component, and ``registry.add_kind(name, base)`` first for any plugin-specific kind.
    The registry refuses duplicate names and classes that do not implement the kind's interface.

    Keep this hook light: ``trajbooster plugins`` and ``validate`` run it. Give ``cls`` (and ``base``) as
    ``"module:Class"`` so the implementation is imported only when built, import config classes from
    modules that do not import torch, and pass ``checks="module:Class"`` when the class-level checks
    (``check_config`` and friends) live in a light class the implementation subclasses.
    """


@hookspec
def trajbooster_cli(cli: click.Group) -> None:
    """Add sub-commands to the ``trajbooster`` command line (e.g. data generators, inspectors).

    Commands should be named ``<plugin>-<verb>`` or grouped under one click group per plugin, so two
    plugins never collide.
    """
