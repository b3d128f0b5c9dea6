"""TrajBooster core: interfaces, value types, plugin registry, config, pipeline and CLI.

The public names below are imported on first use (PEP 562), so ``trajbooster --help`` and a plugin's
entry-point module do not pay for numpy, pydantic or video decoding. The plugin loader is imported at
once: it is light and it tells config validation where the process-wide registry is.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

from trajbooster.core import plugins as _plugins  # noqa: F401  (installs the default registry)

_WHERE = {
    "config": ("ComponentConfig", "RunConfig", "component"),
    "errors": ("ConfigError", "EpisodeError", "RegistryError"),
    "hookspecs": ("hookimpl",),
    "interfaces": ("Component", "EndEffectorMapper", "Kinematics", "PolicyBackend", "RetargetModel",
                   "SourceDataset", "WorkspaceMapper"),
    "types": ("HANDS", "LEFT", "RIGHT", "Group", "JointTrajectory", "Layout", "SourceEpisode", "Subtask",
              "TargetEpisode", "TrainReport"),
    "video": ("ArrayVideo", "Mp4Video", "VideoError", "VideoStream"),
}
_MODULE_OF = {name: module for module, names in _WHERE.items() for name in names}

__all__ = [
    "HANDS", "LEFT", "RIGHT", "ArrayVideo", "Component", "ComponentConfig", "ConfigError",
    "EndEffectorMapper", "EpisodeError", "Group", "JointTrajectory", "Kinematics", "Layout", "Mp4Video",
    "PolicyBackend", "RegistryError", "RetargetModel", "RunConfig", "SourceDataset", "SourceEpisode",
    "Subtask", "TargetEpisode", "TrainReport", "VideoError", "VideoStream", "WorkspaceMapper",
    "component", "hookimpl",
]
assert sorted(__all__) == sorted(_MODULE_OF)


def __getattr__(name: str) -> Any:
    module = _MODULE_OF.get(name)
    if module is None:
        raise AttributeError(f"module 'trajbooster.core' has no attribute {name!r}")
    value = getattr(importlib.import_module(f"trajbooster.core.{module}"), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))


if TYPE_CHECKING:
    from trajbooster.core.config import ComponentConfig, RunConfig, component
    from trajbooster.core.errors import ConfigError, EpisodeError, RegistryError
    from trajbooster.core.hookspecs import hookimpl
    from trajbooster.core.interfaces import (
        Component,
        EndEffectorMapper,
        Kinematics,
        PolicyBackend,
        RetargetModel,
        SourceDataset,
        WorkspaceMapper,
    )
    from trajbooster.core.types import (
        HANDS,
        LEFT,
        RIGHT,
        Group,
        JointTrajectory,
        Layout,
        SourceEpisode,
        Subtask,
        TargetEpisode,
        TrainReport,
    )
    from trajbooster.core.video import ArrayVideo, Mp4Video, VideoError, VideoStream
