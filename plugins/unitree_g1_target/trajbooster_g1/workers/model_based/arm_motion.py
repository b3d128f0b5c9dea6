"""Arm-motion disturbances used to test lower-body workers (the way trained G1 lower-body policies are tested).

:class:`RandomArmTargets` draws, per environment, a new arm target uniformly across the arm joint ranges every
``period`` seconds and interpolates linearly from the previous target to it over that period.
:func:`sine_arm_targets` is a smooth, deterministic arm motion (for squat benchmarks and tests).
"""

from __future__ import annotations

import numpy as np

from trajbooster_g1.robot import names
from trajbooster_g1.robot.assets import joint_info


def arm_ranges(margin: float = 0.0, fraction: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    """``(14,)`` lower and upper limits (rad) of :data:`names.ARM_JOINTS`, shrunk by ``margin`` on each side,
    then scaled by ``fraction`` towards the standing pose (1 = the full range)."""
    info = joint_info()
    lo = np.array([info[n].lower for n in names.ARM_JOINTS]) + margin
    hi = np.array([info[n].upper for n in names.ARM_JOINTS]) - margin
    q0 = np.clip(names.default_pose(names.ARM_JOINTS), lo, hi)
    return q0 + fraction * (lo - q0), q0 + fraction * (hi - q0)


class RandomArmTargets:
    """Piecewise-linear random arm targets, one independent RNG per environment.

    Args:
        seeds: One seed per environment.
        period: Seconds between new targets (s).
        margin: Distance kept from each joint limit (rad).
        fraction: Share of each joint's range (around the standing pose) the targets are drawn from.
        start: ``(14,)`` arm pose at ``t = 0`` (default: the standing pose).
    """

    def __init__(self, seeds: list[int], period: float = 1.0, margin: float = 0.0, start: np.ndarray | None = None,
                 fraction: float = 1.0):
        if not 0.0 <= fraction <= 1.0:
            raise ValueError(f"fraction must be in [0, 1], got {fraction}")
        self.rngs = [np.random.default_rng(s) for s in seeds]
        self.period = period
        self.lo, self.hi = arm_ranges(margin, fraction)
        n = len(seeds)
        start = names.default_pose(names.ARM_JOINTS) if start is None else np.asarray(start, dtype=float)
        self._prev = np.tile(start, (n, 1))
        self._next = np.stack([r.uniform(self.lo, self.hi) for r in self.rngs])
        self._segment = 0

    def __call__(self, t: float) -> np.ndarray:
        """``(N, 14)`` arm targets (rad) at time ``t`` (s); call with non-decreasing ``t``."""
        seg = int(t // self.period)
        while self._segment < seg:
            self._prev = self._next
            self._next = np.stack([r.uniform(self.lo, self.hi) for r in self.rngs])
            self._segment += 1
        a = (t - seg * self.period) / self.period
        return (1.0 - a) * self._prev + a * self._next


def sine_arm_targets(t: float, num_envs: int = 1, amplitude: float = 0.6, frequency: float = 0.5) -> np.ndarray:
    """``(num_envs, 14)`` smooth arm motion (rad) at time ``t`` (s): shoulders and elbows swing in
    counter-phase, reaching forward and sideways, starting at the standing pose."""
    arm = names.default_pose(names.ARM_JOINTS).copy()
    w = 2 * np.pi * frequency * t
    s = np.sin(w)
    idx = {n: names.ARM_JOINTS.index(n) for n in names.ARM_JOINTS}
    arm[idx["left_shoulder_pitch_joint"]] -= amplitude * (1 - np.cos(w))
    arm[idx["right_shoulder_pitch_joint"]] -= amplitude * (1 - np.cos(w + np.pi / 2)) * 0.5
    arm[idx["left_shoulder_roll_joint"]] += 0.5 * amplitude * abs(s)
    arm[idx["right_shoulder_roll_joint"]] -= 0.5 * amplitude * abs(np.sin(w + 1.0))
    arm[idx["left_elbow_joint"]] += amplitude * (1 - np.cos(w)) * 0.8
    arm[idx["right_elbow_joint"]] += amplitude * (1 + s) * 0.6
    return np.tile(arm, (num_envs, 1))
