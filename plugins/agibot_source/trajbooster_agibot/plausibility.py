"""Physical plausibility of one episode's end-effector track, checked at the reader.

Finite, well-shaped positions can still be impossible: one frame with a hand a kilometre away, or a
hand that jumps 30 cm between two frames. Such an episode must not reach the fitted statistics or the
dataset, so the reader rejects it with an :class:`~trajbooster.core.errors.EpisodeError` that names
the first offending frame, the hand and the value.

The limits are generous on purpose (an Agibot-World arm reaches under 1 m from its base and moves its
hand well under 2 m/s): they catch sensor glitches and unit errors, not unusual but real motion.
"""

from __future__ import annotations

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, model_validator

from trajbooster.core.errors import EpisodeError
from trajbooster.core.types import HANDS


class PlausibilityConfig(BaseModel):
    """Limits an end-effector track must respect (positions in the source base frame).

    Speeds and accelerations are finite differences over the recorded timestamps, so a dropped frame
    does not look like a fast move.
    """

    model_config = ConfigDict(extra="forbid", frozen=True)
    enabled: bool = Field(True, description="check every episode at load time")
    box_min: tuple[float, float, float] = Field(
        (-1.0, -1.5, -0.5), description="lowest allowed x, y, z of either end effector, m (source base frame)")
    box_max: tuple[float, float, float] = Field(
        (2.0, 1.5, 2.5), description="highest allowed x, y, z of either end effector, m")
    max_speed: float = Field(
        5.0, gt=0, description="largest allowed end-effector speed, m/s (arms of the sample move under 1 m/s)")
    max_accel: float = Field(
        100.0, gt=0, description="largest allowed end-effector acceleration, m/s^2 (the sample: under 16; 1 mm of "
                                 "noise at 30 Hz gives about 2; a one-frame 10 cm spike about 180)")

    @model_validator(mode="after")
    def _check(self) -> PlausibilityConfig:
        if any(lo >= hi for lo, hi in zip(self.box_min, self.box_max, strict=True)):
            raise ValueError(f"box_min {self.box_min} must be below box_max {self.box_max} on every axis")
        return self


def check_plausibility(ee_pos: np.ndarray, timestamps_ns: np.ndarray, config: PlausibilityConfig, *,
                       episode: str, file: str, key: str = "/state/end/position") -> None:
    """Raise for the first frame outside the box, too fast or accelerating too hard.

    Args:
        ee_pos: ``(N, 2, 3)`` end-effector positions, m.
        timestamps_ns: ``(N,)`` strictly increasing timestamps, ns.
        config: The limits.
        episode, file, key: Named in the error.

    Raises:
        EpisodeError: naming the frame, the hand and the measured value.
    """
    if not config.enabled:
        return

    def error(message: str) -> EpisodeError:
        return EpisodeError(message, episode=episode, file=file, field=key)

    pos = np.asarray(ee_pos, float)
    lo, hi = np.asarray(config.box_min), np.asarray(config.box_max)
    outside = (pos < lo) | (pos > hi)
    if outside.any():
        frame, hand, axis = (int(v) for v in np.argwhere(outside)[0])
        raise error(f"frame {frame}: {HANDS[hand]} end effector at {'xyz'[axis]} = {pos[frame, hand, axis]:.4g} m, "
                    f"outside the workspace box [{lo[axis]:g}, {hi[axis]:g}] m")
    dt = np.diff(np.asarray(timestamps_ns, np.int64)).astype(float) * 1e-9
    if dt.size == 0:
        return
    vel = np.diff(pos, axis=0) / dt[:, None, None]
    speed = np.linalg.norm(vel, axis=-1)
    if (speed > config.max_speed).any():
        k, hand = (int(v) for v in np.argwhere(speed > config.max_speed)[0])
        raise error(f"frame {k + 1}: {HANDS[hand]} end effector moves at {speed[k, hand]:.4g} m/s, "
                    f"above max_speed {config.max_speed:g} m/s")
    if dt.size < 2:
        return
    acc = np.linalg.norm(np.diff(vel, axis=0), axis=-1) / (0.5 * (dt[1:] + dt[:-1]))[:, None]
    if (acc > config.max_accel).any():
        k, hand = (int(v) for v in np.argwhere(acc > config.max_accel)[0])
        raise error(f"frame {k + 1}: {HANDS[hand]} end effector accelerates at {acc[k, hand]:.4g} m/s^2, "
                    f"above max_accel {config.max_accel:g} m/s^2")
