"""Lower-body workers: ``(vx, vy, vyaw, h) -> 12 leg joint targets`` (plugin kind ``"g1.worker"``)."""

from trajbooster_g1.workers.base import (
    COMMAND_NAMES,
    CommandError,
    CommandLimits,
    WorkerBase,
    WorkerNeeds,
    WorkerOutput,
)

__all__ = ["COMMAND_NAMES", "CommandError", "CommandLimits", "WorkerBase", "WorkerNeeds", "WorkerOutput"]
