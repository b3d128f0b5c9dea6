"""Success of a task episode, judged from the physics state only (never from commanded hand closure)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from trajbooster_g1.tasksuite.layout import TaskLayout
from trajbooster_g1.tasksuite.scene import GOAL_RADIUS

LIFT = 0.05
"""The object must rise at least this far above its start (m) before it counts as picked."""
REST_TOL = 0.02
"""A placed object's centre is within this of its resting height on the support (m)."""
MAX_TILT = 0.5
"""A placed object's axis is within this of vertical (rad, ~29 deg): standing, not knocked over."""
MAX_SPEED = 0.05
"""A placed object moves slower than this (m/s)."""


@dataclass(frozen=True)
class Judgement:
    """What happened to the object.

    Attributes:
        success: Lifted, then resting upright within :data:`~trajbooster_g1.tasksuite.scene.GOAL_RADIUS` of the
            goal at the end, robot upright.
        lifted: The object rose at least :data:`LIFT` above its start.
        goal_dist: Final horizontal distance of the object from the goal (m).
        time_to_success: First time (s) from which the object stays placed until the end; None when it fails.
        fell: The robot fell.
    """

    success: bool
    lifted: bool
    goal_dist: float
    time_to_success: float | None
    fell: bool


def placed(track: np.ndarray, layout: TaskLayout, dt: float) -> np.ndarray:
    """``(S,)`` the object rests upright on the goal at each step of ``track`` ``(S, 7)`` (pos, wxyz)."""
    pos = track[:, :3]
    x, y = track[:, 4], track[:, 5]
    cos_tilt = 1.0 - 2.0 * (x * x + y * y) / np.maximum(np.sum(track[:, 3:] ** 2, 1), 1e-12)  # R[2, 2]
    speed = np.r_[0.0, np.linalg.norm(np.diff(pos, axis=0), axis=1) / dt]
    near = np.linalg.norm(pos[:, :2] - np.asarray(layout.goal[:2]), axis=1) <= GOAL_RADIUS
    rest = np.abs(pos[:, 2] - layout.goal[2]) <= REST_TOL
    return near & rest & (cos_tilt >= np.cos(MAX_TILT)) & (speed <= MAX_SPEED)


def judge(track: np.ndarray, layout: TaskLayout, dt: float, fell: bool) -> Judgement:
    """Judge an episode from the object's ``(S, 7)`` track sampled every ``dt`` seconds."""
    track = np.asarray(track, float)
    lift_at = np.flatnonzero(track[:, 2] - layout.obj[2] >= LIFT)
    lifted = lift_at.size > 0
    ok = placed(track, layout, dt)
    if lifted:
        ok[: lift_at[0]] = False
    t_success = None
    if ok[-1]:
        first = ok.size - int(np.argmin(ok[::-1])) if not ok.all() else 0
        t_success = float(first * dt)
    dist = float(np.linalg.norm(track[-1, :2] - np.asarray(layout.goal[:2])))
    return Judgement(bool(lifted and ok[-1] and not fell), lifted, dist, t_success if not fell else None, bool(fell))
