"""Where config validation finds the process-wide registry when none is passed in the validation context.

:mod:`trajbooster.core.plugins` installs its loader here when it is imported (``trajbooster.core`` imports
it first thing). The indirection keeps :mod:`trajbooster.core.config` from importing the plugin loader,
which imports the registry, which imports config: a circle.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

_provider: list[Callable[[], Any]] = []


def install(provider: Callable[[], Any]) -> None:
    """Make ``provider()`` the source of the process-wide registry."""
    _provider[:] = [provider]


def get() -> Any:
    """The process-wide registry (plugins are loaded on first use)."""
    if not _provider:
        raise RuntimeError("no plugin loader installed; import trajbooster.core.plugins first")
    return _provider[0]()
