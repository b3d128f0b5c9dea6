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


def _weights(T, t):
    """The 12 weights, rows position / velocity / acceleration and columns ``(p0, v0, a0, p1)``, of the quintic
    to rest of length ``T`` at time ``t``: plain floats for scalars, elementwise for arrays."""
    # c_k = cd_k d + cv_k v0 + ca_k a0 with d = p1 - p0; p0 enters through p = p0 + ... and d
    t2, t3, t4, t5 = t * t, t ** 3, t ** 4, t ** 5
    T2, T3, T4, T5 = T * T, T ** 3, T ** 4, T ** 5
    cd3, cv3, ca3 = 10.0 / T3, -6.0 / T2, -1.5 / T
    cd4, cv4, ca4 = -15.0 / T4, 8.0 / T3, 1.5 / T2
    cd5, cv5, ca5 = 6.0 / T5, -3.0 / T4, -0.5 / T3
    pd = cd3 * t3 + cd4 * t4 + cd5 * t5
    pv = t + cv3 * t3 + cv4 * t4 + cv5 * t5
    pa = 0.5 * t2 + ca3 * t3 + ca4 * t4 + ca5 * t5
    vd = 3.0 * cd3 * t2 + 4.0 * cd4 * t3 + 5.0 * cd5 * t4
    vv = 1.0 + 3.0 * cv3 * t2 + 4.0 * cv4 * t3 + 5.0 * cv5 * t4
    va = t + 3.0 * ca3 * t2 + 4.0 * ca4 * t3 + 5.0 * ca5 * t4
    ad = 6.0 * cd3 * t + 12.0 * cd4 * t2 + 20.0 * cd5 * t3
    av = 6.0 * cv3 * t + 12.0 * cv4 * t2 + 20.0 * cv5 * t3
    aa = 1.0 + 6.0 * ca3 * t + 12.0 * ca4 * t2 + 20.0 * ca5 * t3
    return 1.0 - pd, pv, pa, pd, -vd, vv, va, vd, -ad, av, aa, ad


def quintic_to_rest(p0: np.ndarray, v0: np.ndarray, a0: np.ndarray, p1: np.ndarray, duration: float,
                    t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Position, velocity, acceleration at ``t`` of the quintic from ``(p0, v0, a0)`` to ``p1`` at rest.

    Args:
        p0, v0, a0: State at time 0 (arrays of one shape, elementwise).
        p1: End position (the same shape), reached with zero velocity and acceleration at ``duration``.
        duration: Segment length (s), > 0.
        t: Evaluation time in ``[0, duration]`` (s).
    """
    # The state at t is linear in (p0, v0, a0, p1); its weights are scalars, so they are formed in plain floats
    # and applied in one small matrix product (the same quintic as the textbook coefficients
    # c3 = (20 d - 12 v0 T - 3 a0 T^2) / 2T^3, c4 = (-30 d + 16 v0 T + 3 a0 T^2) / 2T^4,
    # c5 = (12 d - 6 v0 T - a0 T^2) / 2T^5 with d = p1 - p0, at a fraction of the numpy calls).
    weights = np.array(_weights(float(duration), float(t))).reshape(3, 4)
    x = np.array([p0, v0, a0, p1], dtype=float)
    p, v, a = (weights @ x.reshape(4, -1)).reshape((3,) + x.shape[1:])
    return p, v, a


def quintic_to_rest_batch(p0: np.ndarray, v0: np.ndarray, a0: np.ndarray, p1: np.ndarray, duration: np.ndarray,
                          t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:func:`quintic_to_rest` of ``k`` segments at once: states ``(k, d)``, ``duration`` and ``t`` ``(k,)`` (s).

    The same weights as the scalar function, formed per row; each row only reads its own segment.
    """
    weights = np.stack(_weights(np.asarray(duration, dtype=float), np.asarray(t, dtype=float)),
                       axis=-1).reshape(-1, 3, 4)
    x = np.stack([p0, v0, a0, p1], axis=1)                       # (k, 4, d)
    out = weights @ x                                             # (k, 3, d)
    return out[:, 0], out[:, 1], out[:, 2]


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
