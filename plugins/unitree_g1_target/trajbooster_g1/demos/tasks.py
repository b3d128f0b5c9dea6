"""Procedural G1 demonstration tasks: a support box at a given height, one object, a scripted wrist path.

Every episode is a single-hand pick and place in the target workspace frame (origin on the floor below the
pelvis at the start, x forward, y left, z up; wxyz quaternions): from a home pose the active wrist reaches a
pre-grasp pose, approaches the object, closes the hand, lifts, moves over the place spot, lowers, opens,
backs off and returns home. The other wrist stays near its home pose but follows the active wrist's height,
so the planner's squat keeps both wrists reachable. Keyframes are joined by minimum-jerk segments
(:mod:`.trajectory`). Per-episode seeded variation: support height (+-1.5 cm), object and place position
(+-3 cm), wrist yaw (+-0.1 rad), segment durations (x 0.9-1.1).

Instructions equal the bundled Agibot sample's task names (the post-training study matches tasks by name).
"Hand the bottle over to the other hand" is deliberately absent: it stays a PPT-only (zero-shot) task.

Wrist frame (``*_ee`` site, wrist_yaw_link + 5 cm): with the identity orientation the Dex-3 fingers point
forward (+x) and the palm faces the body's midline (the right palm +y, the left palm -y). The object is held
at :data:`GRASP_OFFSET` in that frame, between the thumb and the two fingers.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from trajbooster.core.rotations import from_rotation
from trajbooster.core.types import Subtask
from trajbooster_g1.demos.scene import Box, DemoScene, SceneObject
from trajbooster_g1.demos.trajectory import Key

GRASP_OFFSET = {0: (0.06, -0.045, 0.0), 1: (0.06, 0.045, 0.0)}
"""Object centre in the holding wrist's frame (m), by hand index (0 left, 1 right)."""
HOME = {0: (0.22, 0.20, 0.86), 1: (0.22, -0.20, 0.86)}
"""Home wrist positions (m), near the G1's wrists in its default standing pose."""
OBJECTS = {"cup": ((0.035, 0.035, 0.05), (0.85, 0.85, 0.9, 1.0)),
           "box": ((0.035, 0.035, 0.05), (0.2, 0.45, 0.85, 1.0)),
           "can": ((0.033, 0.033, 0.06), (0.85, 0.15, 0.15, 1.0))}
"""Object half sizes (m; radius, radius, half height for cylinders) and colours."""
SUPPORT_X = (0.24, 0.69)
"""Front and back edge of the support boxes (m ahead of the pelvis)."""


@dataclass(frozen=True)
class TaskVariant:
    """One task at one surface height.

    Attributes:
        key: Short identifier, also the dataset's task id (``g1_<key>``).
        instruction: Language instruction (an Agibot sample task name).
        surface: Nominal top of the support the object stands on (m).
        obj: Object kind (:data:`OBJECTS`).
        hand: Active hand, 0 left / 1 right.
        pick_xy: Nominal object start ``(x, y)`` (m).
        place_xy: Nominal place spot ``(x, y)`` (m).
        pitch: Fingers pitched down by this angle while working (rad).
        support_y: ``(y_min, y_max)`` of the support box (m).
    """

    key: str
    instruction: str
    surface: float
    obj: str
    hand: int
    pick_xy: tuple[float, float]
    place_xy: tuple[float, float]
    pitch: float
    support_y: tuple[float, float] = (-0.45, 0.45)

    @property
    def task_id(self) -> str:
        """Dataset task id."""
        return f"g1_{self.key}"


VARIANTS: tuple[TaskVariant, ...] = (
    TaskVariant("low_shelf", "Move the cup on the low shelf", 0.39, "cup", 1, (0.36, -0.20), (0.38, -0.04), 0.45),
    TaskVariant("table_55", "Place the box in the middle of the table", 0.55, "box", 0, (0.36, 0.22), (0.38, 0.04),
                0.30),
    TaskVariant("table_76", "Place the box in the middle of the table", 0.76, "box", 0, (0.36, 0.22), (0.38, 0.04),
                0.15),
    TaskVariant("high_shelf", "Take the can from the high shelf", 1.05, "can", 1, (0.39, -0.20), (0.30, -0.06),
                0.0),
)
"""The task variants (paper: 4 post-training tasks at plane heights 39, 55, 55 and 76 cm)."""

PHASES = (("start", 0.3), ("reach", 1.2), ("approach", 0.7), ("close", 0.4), ("lift", 0.6), ("move", 1.1),
          ("lower", 0.6), ("open", 0.4), ("retreat", 0.6), ("home", 0.9))
"""Nominal segment durations (s), about 6.8 s in all; each phase ends in its pose."""


@dataclass(frozen=True)
class DemoScript:
    """A scripted episode.

    Attributes:
        variant: The task variant.
        scene: Support and object.
        keys: Wrist keyframes per hand ``[left, right]``.
        duration: Episode length (s).
        subtasks: ``(t_start, t_end, text, skill)`` segments.
    """

    variant: TaskVariant
    scene: DemoScene
    keys: tuple[tuple[Key, ...], tuple[Key, ...]]
    duration: float
    subtasks: tuple[tuple[float, float, str, str], ...]

    def subtask_frames(self, fps: float) -> tuple[Subtask, ...]:
        """Subtasks as frame ranges at ``fps``."""
        last = int(round(self.duration * fps))
        return tuple(Subtask(int(round(a * fps)), min(int(round(b * fps)), last), text, skill)
                     for a, b, text, skill in self.subtasks)


def wrist_quat(yaw: float, pitch: float) -> tuple[float, float, float, float]:
    """wxyz of ``Rz(yaw) Ry(pitch)`` (positive pitch tips the fingers down)."""
    q = from_rotation(Rotation.from_euler("ZY", [yaw, pitch]))[0]
    return tuple(float(v) for v in q)


def wrist_for(obj_center: np.ndarray, quat: tuple[float, float, float, float], hand: int) -> np.ndarray:
    """Wrist position that holds an object centred at ``obj_center`` ``(3,)`` with orientation ``quat``."""
    r = Rotation.from_quat([quat[1], quat[2], quat[3], quat[0]])
    return np.asarray(obj_center, float) - r.apply(GRASP_OFFSET[hand])


def make_script(variant: TaskVariant, rng: np.random.Generator, time_scale: float = 1.0) -> DemoScript:
    """Draw one episode of ``variant``.

    Args:
        variant: Task variant.
        rng: Source of the per-episode variation.
        time_scale: Multiplies every segment duration (1 = about 6.8 s; tests use short episodes).
    """
    if time_scale <= 0:
        raise ValueError(f"time_scale must be > 0, got {time_scale}")
    h = variant.hand
    top = variant.surface + rng.uniform(-0.015, 0.015)
    half, rgba = OBJECTS[variant.obj]
    pick = np.r_[np.asarray(variant.pick_xy) + rng.uniform(-0.03, 0.03, 2), top + half[2]]
    place = np.r_[np.asarray(variant.place_xy) + rng.uniform(-0.03, 0.03, 2), top + half[2]]
    y0, y1 = variant.support_y
    support = Box(((SUPPORT_X[0] + SUPPORT_X[1]) / 2, (y0 + y1) / 2, top / 2),
                  ((SUPPORT_X[1] - SUPPORT_X[0]) / 2, (y1 - y0) / 2, top / 2))
    scene = DemoScene((support,), SceneObject(variant.obj, half, tuple(float(v) for v in pick), rgba))
    q_home = wrist_quat(0.0, 0.0)
    q_work = wrist_quat(float(rng.uniform(-0.1, 0.1)), variant.pitch)
    grasp = wrist_for(pick, q_work, h)
    release = wrist_for(place, q_work, h)
    back = np.array([-0.08, 0.0, 0.05])
    poses = {
        "start": (np.asarray(HOME[h]), q_home, 0.0), "reach": (grasp + back, q_work, 0.0),
        "approach": (grasp, q_work, 0.0), "close": (grasp, q_work, 1.0),
        "lift": (grasp + [0.0, 0.0, 0.06], q_work, 1.0), "move": (release + [0.0, 0.0, 0.06], q_work, 1.0),
        "lower": (release, q_work, 1.0), "open": (release, q_work, 0.0),
        "retreat": (release + back, q_work, 0.0), "home": (np.asarray(HOME[h]), q_home, 0.0),
    }
    scale = rng.uniform(0.9, 1.1, len(PHASES))
    t, active, idle = 0.0, [], []
    ends = {}
    other = 1 - h
    home_other = np.asarray(HOME[other]) + np.r_[rng.uniform(-0.02, 0.02, 2), 0.0]
    for i, ((name, dur), s) in enumerate(zip(PHASES, scale, strict=True)):
        pos, quat, clo = poses[name]
        # the idle wrist stays at most 8 cm above the active one, so a squat keeps both within reach
        z = min(home_other[2], float(pos[2]) + 0.08)
        if i == 0:  # the episode opens at rest in the start pose
            active.append(Key(0.0, tuple(float(v) for v in pos), quat, clo))
            idle.append(Key(0.0, (float(home_other[0]), float(home_other[1]), z), q_home, 0.0))
        t = t + dur * s * time_scale
        active.append(Key(t, tuple(float(v) for v in pos), quat, clo))
        idle.append(Key(t, (float(home_other[0]), float(home_other[1]), z), q_home, 0.0))
        ends[name] = t
    keys = (tuple(active), tuple(idle)) if h == 0 else (tuple(idle), tuple(active))
    o = variant.obj
    subtasks = ((0.0, ends["approach"], f"Reach for the {o}", "Reach"),
                (ends["approach"], ends["lift"], f"Grasp the {o}", "Pick"),
                (ends["lift"], ends["open"], f"Put the {o} down", "Place"),
                (ends["open"], ends["home"], "Retract the arm", "Retract"))
    return DemoScript(variant, scene, keys, float(ends["home"]), subtasks)
