"""Scripted tasks of the bundled sample: keyframed hand trajectories at different heights.

Each task is a function of a random generator returning an :class:`EpisodeScript`: per-hand keyframes
of the gripper's tool centre point (TCP) in the Agibot base frame (z up, heights above the floor), the
approach pitch/yaw of the gripper, its opening in mm, which hand holds the object when, and the
subtask segments. Keyframes are joined by minimum-jerk blends.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

OPEN_MM = 120.0
"""Opening of an open gripper in the scripts, mm (the reader's default full opening)."""


@dataclass(frozen=True)
class Key:
    """One hand keyframe: time (s), TCP position (m), approach pitch and yaw (rad), opening (mm)."""

    t: float
    pos: tuple[float, float, float]
    pitch: float
    yaw: float
    opening: float


@dataclass
class EpisodeScript:
    """A scripted episode.

    Attributes:
        keys: Keyframes per hand ``[left, right]``.
        holds: ``(t_start, t_end, hand)``: the object moves with that hand's TCP in between.
        obj_start: Initial object centre, m.
        obj_size: Object half sizes (box), m.
        boards: Support surfaces ``(centre xyz, half sizes xyz)``.
        shoulder_z: Shoulder height (torso lift), m.
        head_pitch: Head camera pitch down, rad.
        steps: Subtask segments ``(t_start, t_end, text, skill)``.
        duration: Episode length, s.
        scene_text: Initial scene description.
    """

    keys: tuple[list[Key], list[Key]]
    holds: list[tuple[float, float, int]]
    obj_start: tuple[float, float, float]
    obj_size: tuple[float, float, float]
    boards: list[tuple[tuple[float, float, float], tuple[float, float, float]]]
    shoulder_z: float
    head_pitch: float
    steps: list[tuple[float, float, str, str]] = field(default_factory=list)
    duration: float = 5.0
    scene_text: str = ""


def _home(side: int, shoulder_z: float) -> tuple[float, float, float]:
    return (0.28, 0.24 if side == 0 else -0.24, shoulder_z - 0.38)


def _pick_place(rng: np.random.Generator, hand: int, shoulder_z: float, pick: np.ndarray, place: np.ndarray,
                pitch: float, obj_name: str, place_text: str, duration: float) -> tuple:
    """Keyframes for one hand: reach, grasp, lift, move, release, retreat."""
    s = duration / 6.0
    j = rng.uniform(0.9, 1.1, size=6)
    t = np.cumsum(np.r_[0.3, s * j[:5]])
    home = _home(hand, shoulder_z)
    yaw = float(np.arctan2(pick[1] - (0.22 if hand == 0 else -0.22), pick[0])) * 0.5
    above = pick + np.array([-0.08, 0.0, 0.10])
    lift = pick + np.array([-0.03, 0.0, 0.12])
    over = place + np.array([0.0, 0.0, 0.08])
    w = 30.0 + 10 * rng.random()  # object width gripped, mm
    keys = [
        Key(0.0, home, 1.0, 0.0, OPEN_MM),
        Key(t[0], home, 1.0, 0.0, OPEN_MM),
        Key(t[1], tuple(above), pitch, yaw, OPEN_MM),
        Key(t[2], tuple(pick), pitch, yaw, OPEN_MM),
        Key(t[2] + 0.35, tuple(pick), pitch, yaw, w),
        Key(t[3], tuple(lift), pitch, yaw, w),
        Key(t[4], tuple(over), pitch, yaw * 0.5, w),
        Key(t[4] + 0.3, tuple(place), pitch, yaw * 0.5, w),
        Key(t[4] + 0.65, tuple(place), pitch, yaw * 0.5, OPEN_MM),
        Key(duration, tuple(place + np.array([-0.12, 0.0, 0.06])), pitch, 0.0, OPEN_MM),
    ]
    holds = [(t[2] + 0.3, t[4] + 0.6, hand)]
    steps = [(0.0, t[2], f"Reach for the {obj_name}", "Reach"),
             (t[2], t[3], f"Grasp the {obj_name}", "Pick"),
             (t[3], t[4] + 0.65, place_text, "Place"),
             (t[4] + 0.65, duration, "Retract the arm", "Retract")]
    return keys, holds, steps


def _idle(hand: int, shoulder_z: float, duration: float) -> list[Key]:
    home = _home(hand, shoulder_z)
    return [Key(0.0, home, 1.0, 0.0, OPEN_MM), Key(duration, home, 1.0, 0.0, OPEN_MM)]


def _jit(rng: np.random.Generator, p: tuple[float, float, float], s: float = 0.03) -> np.ndarray:
    return np.asarray(p) + rng.uniform(-s, s, size=3) * np.array([1.0, 1.0, 0.0])


def low_shelf(rng: np.random.Generator) -> EpisodeScript:
    """Right hand moves a cup on a low shelf (top at 0.30 m); torso lowered."""
    sz, d = 0.78, float(rng.uniform(5.5, 6.5))
    pick = _jit(rng, (0.52, -0.20, 0.34))
    place = _jit(rng, (0.52, -0.02, 0.34))
    keys, holds, steps = _pick_place(rng, 1, sz, pick, place, 0.75, "cup", "Move the cup to the middle of the shelf", d)
    return EpisodeScript((_idle(0, sz, d), keys), holds, tuple(pick), (0.03, 0.03, 0.04),
                         [((0.55, 0.0, 0.29), (0.2, 0.45, 0.01))], sz, 0.85, steps, d,
                         "A cup stands on the right of a low shelf in front of the robot.")


def table(rng: np.random.Generator) -> EpisodeScript:
    """Left hand moves a box across a table (top at 0.75 m)."""
    sz, d = 1.12, float(rng.uniform(5.5, 6.5))
    pick = _jit(rng, (0.52, 0.22, 0.79))
    place = _jit(rng, (0.50, 0.02, 0.79))
    keys, holds, steps = _pick_place(rng, 0, sz, pick, place, 0.55, "box", "Place the box in the middle of the table", d)
    return EpisodeScript((keys, _idle(1, sz, d)), holds, tuple(pick), (0.03, 0.03, 0.04),
                         [((0.6, 0.0, 0.74), (0.25, 0.5, 0.01))], sz, 0.7, steps, d,
                         "A box lies on the left side of a table in front of the robot.")


def high_shelf(rng: np.random.Generator) -> EpisodeScript:
    """Right hand takes a can from a high shelf (board at 1.10 m) and puts it on the table below."""
    sz, d = 1.22, float(rng.uniform(5.5, 6.5))
    pick = _jit(rng, (0.50, -0.18, 1.15))
    place = _jit(rng, (0.48, -0.10, 0.79))
    keys, holds, steps = _pick_place(rng, 1, sz, pick, place, 0.15, "can", "Put the can down on the table", d)
    return EpisodeScript((_idle(0, sz, d), keys), holds, tuple(pick), (0.03, 0.03, 0.05),
                         [((0.55, 0.0, 1.09), (0.15, 0.45, 0.01)), ((0.6, 0.0, 0.74), (0.25, 0.5, 0.01))],
                         sz, 0.45, steps, d, "A can stands on a high shelf above a table.")


def handover(rng: np.random.Generator) -> EpisodeScript:
    """Left hand picks a bottle on the table, hands it over to the right hand, which puts it down."""
    sz, d = 1.12, float(rng.uniform(7.0, 8.0))
    pick = _jit(rng, (0.50, 0.25, 0.80))
    meet = _jit(rng, (0.42, 0.0, 1.0), 0.02)
    place = _jit(rng, (0.50, -0.25, 0.80))
    j = rng.uniform(0.9, 1.1, size=4)
    w = 35.0
    L = [Key(0.0, _home(0, sz), 1.0, 0.0, OPEN_MM), Key(0.3, _home(0, sz), 1.0, 0.0, OPEN_MM),
         Key(1.4 * j[0], tuple(pick + [-0.08, 0, 0.1]), 0.6, 0.0, OPEN_MM),
         Key(2.0 * j[0], tuple(pick), 0.6, 0.0, OPEN_MM), Key(2.0 * j[0] + 0.35, tuple(pick), 0.6, 0.0, w),
         Key(3.4 * j[1], tuple(meet + [0, 0.05, 0]), 0.0, -0.6, w),
         Key(4.4, tuple(meet + [0, 0.05, 0]), 0.0, -0.6, w), Key(4.75, tuple(meet + [0, 0.05, 0]), 0.0, -0.6, OPEN_MM),
         Key(5.6, _home(0, sz), 1.0, 0.0, OPEN_MM), Key(d, _home(0, sz), 1.0, 0.0, OPEN_MM)]
    R = [Key(0.0, _home(1, sz), 1.0, 0.0, OPEN_MM), Key(3.0, _home(1, sz), 1.0, 0.0, OPEN_MM),
         Key(3.9, tuple(meet + [0, -0.12, 0]), 0.0, 0.6, OPEN_MM), Key(4.05, tuple(meet + [0, -0.05, 0]), 0.0, 0.6, OPEN_MM),
         Key(4.4, tuple(meet + [0, -0.05, 0]), 0.0, 0.6, w), Key(5.6 * j[2], tuple(place + [0, 0, 0.08]), 0.6, 0.0, w),
         Key(6.0 * j[2], tuple(place), 0.6, 0.0, w), Key(6.35 * j[2], tuple(place), 0.6, 0.0, OPEN_MM),
         Key(d, tuple(place + [-0.12, 0, 0.06]), 0.6, 0.0, OPEN_MM)]
    holds = [(2.0 * j[0] + 0.3, 4.6, 0), (4.6, 6.3 * j[2], 1)]
    steps = [(0.0, 2.0 * j[0], "Reach for the bottle with the left hand", "Reach"),
             (2.0 * j[0], 3.4 * j[1], "Grasp the bottle and lift it", "Pick"),
             (3.4 * j[1], 4.75, "Hand the bottle over to the right hand", "Handover"),
             (4.75, 6.35 * j[2], "Put the bottle down on the right", "Place"),
             (6.35 * j[2], d, "Retract the arms", "Retract")]
    return EpisodeScript((L, R), holds, tuple(pick), (0.025, 0.025, 0.06),
                         [((0.6, 0.0, 0.74), (0.25, 0.5, 0.01))], sz, 0.6, steps, d,
                         "A bottle stands on the left side of a table.")


@dataclass(frozen=True)
class TaskSpec:
    """A sample task: id, name, script and the number of gripper and dexterous-hand episodes."""

    task_id: str
    name: str
    script: Callable[[np.random.Generator], EpisodeScript]
    gripper_episodes: int = 3
    dexterous_episodes: int = 0


TASKS = (
    TaskSpec("101", "Move the cup on the low shelf", low_shelf),
    TaskSpec("102", "Place the box in the middle of the table", table, dexterous_episodes=1),
    TaskSpec("103", "Take the can from the high shelf", high_shelf),
    TaskSpec("104", "Hand the bottle over to the other hand", handover),
)
"""The bundled sample's tasks (low shelf ~0.3 m, table ~0.75 m, high shelf ~1.1 m, hand-over)."""


def min_jerk(keys: list[Key], t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Interpolate keyframes at times ``t`` (s) with minimum-jerk blends.

    Returns:
        ``(T, 3)`` TCP positions, ``(T,)`` pitch, ``(T,)`` yaw (rad), ``(T,)`` opening (mm).
    """
    kt = np.array([k.t for k in keys])
    vals = np.array([[*k.pos, k.pitch, k.yaw, k.opening] for k in keys])
    i = np.clip(np.searchsorted(kt, t, side="right") - 1, 0, len(keys) - 2)
    span = np.maximum(kt[i + 1] - kt[i], 1e-9)
    s = np.clip((t - kt[i]) / span, 0.0, 1.0)
    b = (10 * s**3 - 15 * s**4 + 6 * s**5)[:, None]
    out = vals[i] * (1 - b) + vals[i + 1] * b
    return out[:, :3], out[:, 3], out[:, 4], out[:, 5]
