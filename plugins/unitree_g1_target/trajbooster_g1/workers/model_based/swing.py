"""Horizontal swing-foot trajectory that can be re-aimed mid-swing without jumps in acceleration.

The horizontal pose ``(x, y, yaw)`` of the swing foot follows a quintic (minimum-jerk) segment ending at rest on
the landing. Every control period the segment is solved again from the foot's current position, velocity and
acceleration to the current landing over the remaining time, so a landing that moves (capture step) bends the
path with a jump in jerk only: the inverse-dynamics feed-forward differentiates the foot motion twice, and a
jump in position or velocity became a torque spike there. With a fixed landing the re-solved segment is the
original one (a quintic is fixed by its six boundary values), so the plain minimum-jerk swing is unchanged.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


def quintic_to_rest(p0: np.ndarray, v0: np.ndarray, a0: np.ndarray, p1: np.ndarray, duration: float,
                    t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Position, velocity, acceleration at ``t`` of the quintic from ``(p0, v0, a0)`` to ``p1`` at rest.

    Args:
        p0, v0, a0: State at time 0 (any shape, elementwise).
        p1: End position, reached with zero velocity and acceleration at ``duration``.
        duration: Segment length (s), > 0.
        t: Evaluation time in ``[0, duration]`` (s).
    """
    T = duration
    d = p1 - p0
    c3 = (20.0 * d - 12.0 * v0 * T - 3.0 * a0 * T * T) / (2.0 * T ** 3)
    c4 = (-30.0 * d + 16.0 * v0 * T + 3.0 * a0 * T * T) / (2.0 * T ** 4)
    c5 = (12.0 * d - 6.0 * v0 * T - a0 * T * T) / (2.0 * T ** 5)
    p = p0 + v0 * t + 0.5 * a0 * t * t + c3 * t ** 3 + c4 * t ** 4 + c5 * t ** 5
    v = v0 + a0 * t + 3.0 * c3 * t * t + 4.0 * c4 * t ** 3 + 5.0 * c5 * t ** 4
    a = a0 + 6.0 * c3 * t + 12.0 * c4 * t * t + 20.0 * c5 * t ** 3
    return p, v, a


@dataclass
class SwingPath:
    """Horizontal state of one swing: motion between ``begin`` and ``end`` (s after lift-off).

    Attributes:
        start: ``(3,)`` ``(x, y, yaw)`` at lift-off.
        begin: Time the horizontal motion starts (s).
        end: Time the foot reaches the landing (s).
    """

    start: np.ndarray
    begin: float
    end: float
    time: float = 0.0
    pos: np.ndarray = field(init=False)
    vel: np.ndarray = field(init=False)
    acc: np.ndarray = field(init=False)

    def __post_init__(self) -> None:
        self.start = np.array(self.start, dtype=float)
        self.pos = self.start.copy()
        self.vel = np.zeros_like(self.pos)
        self.acc = np.zeros_like(self.pos)

    def advance(self, dt: float, landing: np.ndarray) -> np.ndarray:
        """Move ``dt`` towards ``landing`` ``(3,)`` (yaw unwrapped near the start's); returns the new pose."""
        t0 = max(self.time, self.begin)
        self.time += dt
        t1 = min(self.time, self.end)
        if t1 > t0:
            self.pos, self.vel, self.acc = quintic_to_rest(self.pos, self.vel, self.acc, landing,
                                                           self.end - t0, t1 - t0)
        if self.time >= self.end:
            self.pos, self.vel, self.acc = np.array(landing, dtype=float), 0.0 * self.vel, 0.0 * self.acc
        return self.pos.copy()
