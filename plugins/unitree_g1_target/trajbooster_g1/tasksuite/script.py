"""The scripted demonstrator's wrist paths for a layout (executed by the hierarchical controller in physics).

Keyframes joined by minimum-jerk segments (:mod:`trajbooster_g1.demos.trajectory`): from the standing
robot's own wrist poses, the picking wrist reaches behind and above the object, approaches, closes, lifts
10 cm, carries it over the goal, lowers it to rest, opens, backs off and returns. The fingers pitch down more
the lower the support (:func:`pitch_for`), and the idle wrist rides 5 cm below the active one, so that the
planner's pelvis height suits the active wrist. Hand-over: after the lift both wrists meet in front of the chest,
the receiving hand closes, the giving hand opens and backs off, and the receiver places.
"""

from __future__ import annotations

import numpy as np

from trajbooster.core.types import SourceEpisode, Subtask
from trajbooster_g1.demos.tasks import wrist_for, wrist_quat
from trajbooster_g1.demos.trajectory import Key, sample
from trajbooster_g1.tasksuite.layout import TaskLayout, draw_layout

LIFT_HEIGHT = 0.10
"""How far the object is lifted above its start before carrying (m)."""
PLACE_CLEARANCE = 0.01
"""The object is released this far above its resting height (m)."""
BACK = np.array([-0.08, 0.0, 0.05])
"""Hand-over: the giving hand backs off by this (m, x only) and 6 cm outwards."""
SIDE = 0.04
"""Pre-grasp offset (m) outwards (away from the palm, which faces the midline): the palm then closes in on the
object sideways, which passes between the thumb and the fingers instead of being pushed by the fingertips.
More than 4 cm puts the pre-grasp of objects 20 cm or more to the side out of the arm's reach."""
RETREAT = (0.06, 0.04)
"""After releasing, the hand leaves the way it came: this far outwards and up (m). Backing straight off
(8 cm back, 5 cm up) dragged the placed carton over with the fingertips in 3 of 24 layouts."""
PHASES = (("raise", 0.9), ("reach", 1.0), ("approach", 1.2), ("settle", 0.6), ("close", 0.6), ("lift", 1.0), ("carry", 1.2), ("lower", 0.7),
          ("open", 0.4), ("retreat", 0.6), ("home", 1.0))
"""Pick-and-place segments and their durations (s), 7.8 s in all."""
VIA_X = 0.10
"""The wrist first rises in front of the body, at this distance ahead of the pelvis (m), to above the shelf
(clear of its front edge at 0.24 m), then reaches forward."""
HANDOVER_POINT = (0.32, 0.0)
"""Where the object is passed between the hands: ``(x, y)`` (m); the height follows the support."""


def pitch_for(surface: float) -> float:
    """Finger pitch (rad, positive tips the fingers down) for a support at ``surface`` (m)."""
    return float(np.interp(surface, [0.35, 0.55, 0.76, 1.10], [0.28, 0.18, 0.08, 0.0]))


def keyframes(layout: TaskLayout, home_pos: np.ndarray, home_quat: np.ndarray
              ) -> tuple[tuple[tuple[Key, ...], tuple[Key, ...]], list[tuple[float, str, str]]]:
    """Wrist keyframes ``(left, right)`` and subtask starts ``(t, text, skill)`` for ``layout``.

    Args:
        layout: The scene.
        home_pos: ``(2, 3)`` wrist positions of the standing robot (m), the start and end pose.
        home_quat: ``(2, 4)`` their wxyz orientations.
    """
    h, o = layout.hand, 1 - layout.hand
    q_work = wrist_quat(0.0, pitch_for(layout.surface))
    obj, goal = np.asarray(layout.obj), np.asarray(layout.goal)
    lift = np.r_[0.0, 0.0, LIFT_HEIGHT]
    grasp = wrist_for(obj, q_work, h)
    home = [tuple(map(float, p)) for p in home_pos]
    hq = [tuple(map(float, q)) for q in home_quat]
    act: list[Key] = [Key(0.0, home[h], hq[h], 0.0)]
    idle: list[Key] = [Key(0.0, home[o], hq[o], 0.0)]
    subtasks = [(0.0, "Reach for the carton", "Reach")]
    t = 0.0

    def add(name_dur: float, p_act, c_act, p_idle=None, q_act=q_work, q_idle=None, c_idle=0.0):
        nonlocal t
        t += name_dur
        act.append(Key(t, tuple(map(float, p_act)), q_act, c_act))
        # the idle wrist rides 5 cm below the active one: the planner chooses the pelvis height from both
        # wrists, and an idle wrist left at the (low) start pose made it squat under a high shelf
        pi = p_idle if p_idle is not None else (home[o][0], home[o][1], float(p_act[2]) - 0.05)
        idle.append(Key(t, tuple(map(float, pi)), q_idle or hq[o], c_idle))

    d = dict(PHASES)
    pre = grasp + [0.0, SIDE if h == 0 else -SIDE, 0.03]
    add(d["raise"], (VIA_X, pre[1], pre[2] + 0.06), 0.0)
    add(d["reach"], pre, 0.0)
    add(d["approach"], grasp, 0.0)
    subtasks.append((t, "Grasp the carton", "Pick"))
    add(d["settle"], grasp, 0.0)
    add(d["close"], grasp, 1.0)
    add(d["lift"], grasp + lift, 1.0)
    if layout.task == "handover":
        hz = max(float(obj[2] + LIFT_HEIGHT), 0.80)
        meet = np.r_[HANDOVER_POINT, hz]
        q_give = wrist_quat(0.0, 0.0)
        give = wrist_for(meet, q_give, h)
        take = wrist_for(meet, q_give, o)
        subtasks.append((t, "Pass the carton to the other hand", "Handover"))
        add(d["carry"], give, 1.0, p_idle=take + [-0.06, 0.0, 0.0], q_act=q_give, q_idle=q_give)
        add(0.7, give, 1.0, p_idle=take, q_act=q_give, q_idle=q_give)
        add(0.5, give, 1.0, p_idle=take, q_act=q_give, q_idle=q_give, c_idle=1.0)
        add(0.5, give, 0.0, p_idle=take, q_act=q_give, q_idle=q_give, c_idle=1.0)
        add(0.6, give + BACK * [1, 0, 0] + [0, 0.06 * (1 if h == 0 else -1), 0], 0.0, p_idle=take, q_act=q_give,
            q_idle=q_give, c_idle=1.0)
        # the receiving hand now places; swap roles
        act, idle = idle, act
        h, o = o, h
        release = wrist_for(goal + [0.0, 0.0, PLACE_CLEARANCE], q_work, h)
        subtasks.append((t, "Put the carton down", "Place"))
        add(d["carry"], release + lift, 1.0, p_idle=home[o])
        add(d["lower"], release, 1.0, p_idle=home[o])
        add(d["open"], release, 0.0, p_idle=home[o])
    else:
        release = wrist_for(goal + [0.0, 0.0, PLACE_CLEARANCE], q_work, h)
        subtasks.append((t, "Put the carton down", "Place"))
        add(d["carry"], release + lift, 1.0)
        add(d["lower"], release, 1.0)
        add(d["open"], release, 0.0)
    subtasks.append((t, "Retract the arm", "Retract"))
    out = np.r_[0.0, RETREAT[0] if h == 0 else -RETREAT[0], RETREAT[1]]
    add(d["retreat"], release + out, 0.0)
    add(d["raise"], (VIA_X, release[1] + out[1], release[2] + out[2] + 0.06), 0.0)
    add(d["home"], home[h], 0.0, q_act=hq[h])
    keys = (tuple(act), tuple(idle)) if h == 0 else (tuple(idle), tuple(act))
    return keys, subtasks


def nominal_duration(task: str) -> float:
    """Length (s) of the scripted episode of ``task``; keyframe times do not depend on the layout."""
    keys, _ = keyframes(draw_layout(task, 0), np.zeros((2, 3)), np.tile([1.0, 0.0, 0.0, 0.0], (2, 1)))
    return float(keys[0][-1].t)


def script_episode(layout: TaskLayout, home_pos: np.ndarray, home_quat: np.ndarray, fps: float,
                   episode_id: str) -> SourceEpisode:
    """The layout's scripted wrist path as a SourceEpisode already in the target workspace frame."""
    keys, subs = keyframes(layout, home_pos, home_quat)
    duration = keys[0][-1].t
    t = np.arange(int(round(duration * fps)) + 1) / fps
    pos, quat, clo = zip(*(sample(keys[i], t) for i in range(2)), strict=True)
    last = t.size
    bounds = [int(round(a * fps)) for a, _, _ in subs] + [last]
    subtasks = tuple(Subtask(bounds[i], max(bounds[i], bounds[i + 1] - 1), text, skill) for i, (_, text, skill) in enumerate(subs))
    return SourceEpisode(
        episode_id=episode_id, task_id=f"g1_{layout.task}", timestamps=t, ee_pos=np.stack(pos, 1),
        ee_quat=np.stack(quat, 1), closure=np.clip(np.stack(clo, 1), 0.0, 1.0), instruction=layout.instruction,
        frame="target_workspace", fps=fps, end_effector="dexterous", subtasks=subtasks,
        clipped=np.zeros(t.size, bool), meta={"source": "trajbooster_g1.tasksuite", "layout": layout.to_dict()})
