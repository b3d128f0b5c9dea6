"""A scene guessed from a retargeted episode's hands, for replays of sources that record no scene geometry.

Agibot-World records no table or object poses, so a replay would show the robot grasping at air. The guess:
the object (a small box) sits at the grasp point of the first hand to close (closure above 0.5, as the
replay's :class:`~trajbooster_g1.demos.render.ObjectTracker` attaches it), on a board (table top) just
below it; where the hand opens again, a second board is added under the object if the first is not there
(a shelf at another height). It shows the motion in context; it is not a measurement of the source scene.
"""

from __future__ import annotations

import mujoco
import numpy as np

from trajbooster.core.types import TargetEpisode
from trajbooster_g1.demos.render import hand_closure
from trajbooster_g1.demos.scene import Box, DemoScene, SceneObject
from trajbooster_g1.demos.tasks import GRASP_OFFSET, OBJECTS

TABLE_DEPTH = 0.45
"""Depth (m, along x) of a guessed support; its front edge is 0.15 m before the grasp point."""
TABLE_WIDTH = 0.9
"""Width (m, along y) of a guessed support, centred on the grasp point's side."""
BOARD = 0.03
"""Thickness (m) of a guessed support: a board, so that a shelf above a table does not fill the space below."""
MIN_FRONT = 0.15
"""Closest a guessed support's front edge comes to the pelvis (m ahead), so that it clears the robot."""


def grasp_point(ep: TargetEpisode, t: int, hand: int) -> np.ndarray:
    """``(3,)`` object centre held by ``hand`` at frame ``t``: the wrist pose applied to its grasp offset."""
    mat = np.zeros(9)
    mujoco.mju_quat2Mat(mat, np.asarray(ep.ee_quat[t, hand], float))
    return np.asarray(ep.ee_pos[t, hand], float) + mat.reshape(3, 3) @ np.asarray(GRASP_OFFSET[hand])


def _support(at: np.ndarray, half_h: float) -> Box:
    """A board (table top or shelf) whose top is just under an object centred at ``at``."""
    top = float(at[2] - half_h)
    front = max(MIN_FRONT, float(at[0]) - 0.15)
    return Box(center=(front + TABLE_DEPTH / 2, float(at[1]), top - BOARD / 2),
               half=(TABLE_DEPTH / 2, TABLE_WIDTH / 2, BOARD / 2))


def inferred_scene(ep: TargetEpisode) -> DemoScene | None:
    """The guessed scene (see the module docstring); None when no hand closes or the guess lies below the floor."""
    closure = hand_closure(ep)
    closed = closure > 0.5
    if not closed.any():
        return None
    t0, hand = (int(v) for v in np.argwhere(closed)[0])  # first frame (then hand) that closes
    half = OBJECTS["box"][0]
    start = grasp_point(ep, t0, hand)
    if start[2] - half[2] <= 0.0:
        return None
    supports = [_support(start, half[2])]
    opened = np.flatnonzero(~closed[t0:, hand])
    if opened.size:
        t1 = t0 + int(opened[0])
        end = grasp_point(ep, t1, hand)
        below = supports[0]
        if end[2] - half[2] > 0.0 and (not below.covers(end[:2]) or abs(below.top - (end[2] - half[2])) > 0.03):
            supports.append(_support(end, half[2]))
    return DemoScene(tuple(supports), SceneObject("box", half, tuple(float(v) for v in start), (0.85, 0.2, 0.15, 1.0)))
