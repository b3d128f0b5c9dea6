"""TrajBooster core: interfaces, value types, plugin registry, config, pipeline and CLI."""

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

__all__ = [
    "HANDS", "LEFT", "RIGHT", "ArrayVideo", "Component", "ComponentConfig", "ConfigError",
    "EndEffectorMapper", "EpisodeError", "Group", "JointTrajectory", "Kinematics", "Layout", "Mp4Video",
    "PolicyBackend", "RegistryError", "RetargetModel", "RunConfig", "SourceDataset", "SourceEpisode",
    "Subtask", "TargetEpisode", "TrainReport", "VideoError", "VideoStream", "WorkspaceMapper",
    "component", "hookimpl",
]
