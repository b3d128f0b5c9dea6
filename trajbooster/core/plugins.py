"""Plugin discovery with pluggy over the entry-point group ``trajbooster``.

Operational switches (environment variables):

* ``TRAJBOOSTER_BLOCK_PLUGINS``: comma-separated entry-point names not to load.
* ``TRAJBOOSTER_TRACE_HOOKS``: when set to ``1``, every hook call and result is written to the
  ``trajbooster.hooks`` logger (level DEBUG) and to stderr.
"""

from __future__ import annotations

import logging
import os
import sys
import types
from dataclasses import dataclass
from functools import lru_cache
from typing import TYPE_CHECKING

import pluggy

from trajbooster.core import default_registry, hookspecs

if TYPE_CHECKING:
    from trajbooster.core.registry import Registry

log = logging.getLogger(__name__)
BLOCK_ENV = "TRAJBOOSTER_BLOCK_PLUGINS"
TRACE_ENV = "TRAJBOOSTER_TRACE_HOOKS"


@dataclass(frozen=True)
class LoadedPlugins:
    """The plugin manager and the registry its plugins filled."""

    manager: pluggy.PluginManager
    registry: Registry
    blocked: tuple[str, ...]


def _blocked_names() -> tuple[str, ...]:
    raw = os.environ.get(BLOCK_ENV, "")
    return tuple(n.strip() for n in raw.split(",") if n.strip())


def load_manager(extra: list[object] | None = None) -> tuple[pluggy.PluginManager, tuple[str, ...]]:
    """A plugin manager with the entry points (and ``extra``) loaded, before any registration: enough for
    the command line's ``trajbooster_cli`` hooks. Imports each plugin's entry-point module only.

    Returns:
        The manager and the blocked entry-point names.
    """
    pm = pluggy.PluginManager(hookspecs.PROJECT)
    pm.add_hookspecs(hookspecs)
    if os.environ.get(TRACE_ENV, "") not in ("", "0"):
        hook_log = logging.getLogger("trajbooster.hooks")

        def write(*args: object) -> None:
            text = " ".join(str(a) for a in args).rstrip()
            hook_log.debug(text)
            print(f"[trajbooster hook] {text}", file=sys.stderr)

        pm.trace.root.setwriter(write)
        pm.enable_tracing()
    blocked = _blocked_names()
    for name in blocked:
        pm.set_blocked(name)
    pm.load_setuptools_entrypoints(hookspecs.PROJECT)
    for obj in extra or []:  # a module keeps its name (the loader's registration order goes by name)
        pm.register(obj, name=obj.__name__ if isinstance(obj, types.ModuleType) else None)
    return pm, blocked


def load_plugins(extra: list[object] | None = None) -> LoadedPlugins:
    """Create a plugin manager, load entry points and let every plugin register its components.

    Args:
        extra: Plugin objects to add besides the entry points (used by tests).
    """
    return register_all(*load_manager(extra))


def register_all(pm: pluggy.PluginManager, blocked: tuple[str, ...]) -> LoadedPlugins:
    """Call every plugin's ``trajbooster_register`` on a fresh registry holding the core kinds."""
    from trajbooster.core.interfaces import INTERFACES
    from trajbooster.core.registry import Registry

    registry = Registry()
    for kind, base in INTERFACES.items():
        registry.add_kind(kind, base, (base.__doc__ or "").strip().splitlines()[0])
    dists = {id(p): (d.project_name, d.version) for p, d in pm.list_plugin_distinfo()}
    # Register plugin by plugin so each entry records the distribution it came from. pluggy keeps plugins in
    # a set (no fixed order): the registry accepts components before their kind and finish() checks the rest.
    for plugin in sorted(pm.get_plugins(), key=lambda p: pm.get_name(p) or repr(p)):
        if pm.is_blocked(pm.get_name(plugin) or ""):
            continue
        dist, version = dists.get(id(plugin), (pm.get_name(plugin) or repr(plugin), ""))
        others = [p for p in pm.get_plugins() if p is not plugin]
        caller = pm.subset_hook_caller("trajbooster_register", remove_plugins=others)
        caller(registry=registry._bound(dist, version))
    registry.finish()
    log.debug("loaded %d components from %d plugins", len(registry.entries()), len(pm.get_plugins()))
    return LoadedPlugins(pm, registry, blocked)


@lru_cache(maxsize=1)
def get_manager() -> tuple[pluggy.PluginManager, tuple[str, ...]]:
    """The process-wide plugin manager and blocked names (entry points loaded, nothing registered)."""
    return load_manager()


@lru_cache(maxsize=1)
def get_plugins() -> LoadedPlugins:
    """The process-wide loaded plugins (registered on first use, on the process-wide manager)."""
    return register_all(*get_manager())


def get_registry() -> Registry:
    """The process-wide registry."""
    return get_plugins().registry


def reset() -> None:
    """Forget the loaded plugins (tests, or after installing a plugin at run time)."""
    get_plugins.cache_clear()
    get_manager.cache_clear()


default_registry.install(lambda: get_registry())  # looked up per call: a test may replace get_registry
