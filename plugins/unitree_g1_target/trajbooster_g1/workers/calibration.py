"""A worker's measured command response (``trajbooster g1-calibrate-worker``), as a file workers load.

``dead_band`` and ``height_offset`` are what the retarget model applies (see
:class:`~trajbooster_g1.workers.base.WorkerNeeds` and :attr:`~trajbooster_g1.workers.base.CommandLimits.dead_band`);
``rows`` is the measured table they come from, kept for reading and plotting.
"""

from __future__ import annotations

import json
from pathlib import Path

from pydantic import BaseModel, ConfigDict, Field


class CalibrationRow(BaseModel):
    """One grid point: a held command and what the robot did over the measuring window.

    Attributes:
        command: ``[vx, vy, vyaw, height]`` sent to the worker (m/s, m/s, rad/s, m).
        achieved: ``[vx, vy, vyaw, height]`` measured: mean velocities in the pelvis heading frame and the mean
            pelvis height (m); None where the robot fell.
        fell: The robot fell before the window ended.
    """

    model_config = ConfigDict(extra="forbid")
    command: tuple[float, float, float, float]
    achieved: tuple[float, float, float, float] | None
    fell: bool


class WorkerCalibration(BaseModel):
    """Measured command response of one worker config.

    Attributes:
        worker: The worker config measured (as given).
        dead_band: Per velocity axis, the smallest commanded magnitude the robot executes (at least half of
            it achieved, no fall); smaller ones leave it standing. 0: executed from the smallest grid value.
            An axis nothing was executed on keeps 0 and is listed in ``unexecuted``.
        height_offset: Mean achieved minus commanded pelvis height at zero velocity (m).
        unexecuted: Velocity axes on which no grid command was executed.
        rows: The measured grid.
        seconds: Length of each grid point's measuring window (s).
    """

    model_config = ConfigDict(extra="forbid")
    worker: dict
    dead_band: tuple[float, float, float] = (0.0, 0.0, 0.0)
    height_offset: float = 0.0
    unexecuted: tuple[str, ...] = ()
    rows: list[CalibrationRow] = Field(default_factory=list)
    seconds: float = 0.0


def load_calibration(path: Path) -> WorkerCalibration:
    """Read a calibration JSON; errors name the file."""
    try:
        return WorkerCalibration.model_validate(json.loads(Path(path).read_text()))
    except (OSError, ValueError) as exc:
        raise ValueError(f"{path}: not a worker calibration file: {exc}") from exc
