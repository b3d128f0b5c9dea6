"""Task layouts: where the support, the object and the goal are, drawn per episode from a seed.

Frames are the target workspace frame (= MuJoCo world): origin on the floor below the pelvis at the start,
x forward, y left, z up. Every task is a pick and place on one support box whose top height is drawn
continuously over :data:`HEIGHT_RANGE`; the object and the goal are drawn uniformly over sideways bands
14 and 10 cm wide (:data:`PICK_Y`, :data:`PLACE_Y`) and +-5 cm forwards: farther than 24 cm to the side or
5 cm forwards the standing G1 cannot hold the grasp orientation (``benchmarks/task_reach.py``). The side (and so the hand) is drawn too, so a policy has to look to know which hand
to use.

Tasks:
    ``pick_place``: pick the object with the hand on its side and put it on the goal disc on the same side.
    ``handover``: pick it with the hand on its side, pass it to the other hand in front of the chest, put it
        on the goal disc on the other side.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from trajbooster.core.seeding import derive_seed

HEIGHT_RANGE = (0.35, 1.10)
"""Support top heights (m): a low shelf needing a deep squat up to a high shelf above the shoulders."""
HEIGHT_BUCKETS = ((0.35, 0.55), (0.55, 0.75), (0.75, 0.95), (0.95, 1.10))
"""Height buckets (m, lower edge inclusive) the closed-loop results are reported in."""
OBJECT_HALF = (0.03, 0.03, 0.06)
"""Object half sizes (m): a carton 6 x 6 x 12 cm."""
OBJECT_MASS = 0.12
"""Object mass (kg)."""
PICK_X = 0.36
"""Nominal object start ahead of the pelvis (m)."""
PICK_Y = (0.10, 0.24)
"""Range of the object's distance from the midline (m), on the picking hand's side."""
PLACE_X = {"pick_place": 0.38, "handover": 0.36}
"""Nominal goal ahead of the pelvis (m)."""
PLACE_Y = {"pick_place": (0.0, 0.10), "handover": (0.12, 0.30)}
"""Range of the goal's distance from the midline (m): pick_place on the picking side, nearer the middle;
handover on the other side."""
JITTER_X = 0.05
"""Half range of the uniform forward jitter of object and goal (m)."""
TASKS = {"pick_place": "Put the carton on the blue disc", "handover": "Hand the carton over to the other hand"}
"""Task name -> language instruction."""
SCENE_NAMES = ("obj_x", "obj_y", "obj_z", "goal_x", "goal_y")
"""Channels of a layout's scene vector (:attr:`TaskLayout.scene`, m, robot frame): the object's start centre and the
goal's x, y (the goal sits on the same support)."""


@dataclass(frozen=True)
class TaskLayout:
    """One episode's scene.

    Attributes:
        task: Task name (:data:`TASKS`).
        seed: The seed it was drawn from (also seeds the rollout).
        surface: Support top height (m).
        hand: Hand that picks: 0 left, 1 right (the object's side).
        obj: ``(3,)`` object start centre (m).
        goal: ``(3,)`` goal centre for the object (m): on the support, object resting.
    """

    task: str
    seed: int
    surface: float
    hand: int
    obj: tuple[float, float, float]
    goal: tuple[float, float, float]

    @property
    def instruction(self) -> str:
        """Language instruction."""
        return TASKS[self.task]

    @property
    def bucket(self) -> str:
        """Height bucket label, e.g. ``"0.35-0.55"``."""
        return bucket_of(self.surface)

    @property
    def scene(self) -> np.ndarray:
        """``(5,)`` :data:`SCENE_NAMES` (m): what a policy must read off the camera to act."""
        return np.array([*self.obj, self.goal[0], self.goal[1]], float)

    def to_dict(self) -> dict:
        """JSON form."""
        return asdict(self)


def bucket_of(surface: float) -> str:
    """Label of the :data:`HEIGHT_BUCKETS` entry holding ``surface`` (m)."""
    for lo, hi in HEIGHT_BUCKETS:
        if lo <= surface < hi or (hi == HEIGHT_BUCKETS[-1][1] and surface <= hi):
            return f"{lo:.2f}-{hi:.2f}"
    raise ValueError(f"surface {surface} m outside {HEIGHT_RANGE}")


def draw_layout(task: str, seed: int, surface: float | None = None) -> TaskLayout:
    """Draw one layout of ``task`` from ``seed`` (``surface``: fix the support height instead of drawing it)."""
    if task not in TASKS:
        raise ValueError(f"unknown task {task!r}; tasks are {sorted(TASKS)}")
    rng = np.random.default_rng(seed)
    top = float(rng.uniform(*HEIGHT_RANGE)) if surface is None else float(surface)
    hand = int(rng.integers(2))
    side = 1.0 if hand == 0 else -1.0           # the left hand works on +y
    z = top + OBJECT_HALF[2]
    ox, oy = PICK_X + rng.uniform(-JITTER_X, JITTER_X), side * rng.uniform(*PICK_Y)
    goal_side = side if task == "pick_place" else -side
    gx, gy = PLACE_X[task] + rng.uniform(-JITTER_X, JITTER_X), goal_side * rng.uniform(*PLACE_Y[task])
    return TaskLayout(task, int(seed), top, hand, (float(ox), float(oy), z), (float(gx), float(gy), z))


def draw_layouts(task: str, count: int, seed: int, split: str = "eval") -> list[TaskLayout]:
    """``count`` layouts of ``task``; ``split`` (``"train"`` or ``"eval"``) gives disjoint seed streams, so
    evaluation layouts are never demonstration layouts. Heights are stratified over the buckets (equal counts
    per bucket, in turn), so every bucket gets ``count / len(HEIGHT_BUCKETS)`` episodes."""
    if split not in ("train", "eval"):
        raise ValueError(f"split must be 'train' or 'eval', got {split!r}")
    out = []
    for i in range(count):
        s = derive_seed(seed, task, split, i)
        lo, hi = HEIGHT_BUCKETS[i % len(HEIGHT_BUCKETS)]
        top = float(np.random.default_rng(s + 1).uniform(lo, hi))
        out.append(draw_layout(task, s, surface=top))
    return out
