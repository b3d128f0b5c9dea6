"""TrajBooster source plugin for Agibot-World: raw-layout reader, workspace mapper, bundled sample.

``AgibotSource`` and ``sample_root`` are imported on first use, so loading the plugin's entry point
(``trajbooster --help``) does not import the reader.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

__all__ = ["AgibotSource", "sample_root"]

if TYPE_CHECKING:
    from trajbooster_agibot.source import AgibotSource, sample_root


def __getattr__(name: str) -> Any:
    if name in __all__:
        from trajbooster_agibot import source

        return getattr(source, name)
    raise AttributeError(f"module 'trajbooster_agibot' has no attribute {name!r}")
