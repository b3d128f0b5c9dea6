"""Run the scripted demonstrator in the physics scene through the full hierarchical controller.

The wrist paths of :mod:`.script` go through the ``g1_hierarchical`` retarget model's environment (arm IK,
planner manager, worker) built on the task-scene model, so grasps, lifts and placements happen in physics.
Per episode this records the object's track (judged by :mod:`.success`) and the full ``qpos`` at every control
step (to render the head camera afterwards), and turns the control trace into a TargetEpisode with the same
state / action layouts as the retargeted Agibot triplets plus the waist groups (the arm IK turns the waist yaw,
which the standing arm alone cannot replace at objects 20 cm to the side, so the waist joints are exported).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from typing import Any

import mujoco
import numpy as np

from trajbooster.core.types import TargetEpisode
from trajbooster_g1.retarget.model import run_episodes
from trajbooster_g1.retarget.output import to_target_episode
from trajbooster_g1.retarget.reference import build_reference, check_episode
from trajbooster_g1.robot import names
from trajbooster_g1.tasksuite.layout import TaskLayout
from trajbooster_g1.tasksuite.rollout import ACTION_WAIST
from trajbooster_g1.tasksuite.scene import START_JOINTS, SceneState, render_view, task_model
from trajbooster_g1.tasksuite.script import script_episode
from trajbooster_g1.tasksuite.success import Judgement, judge

RETARGET = {"type": "g1_hierarchical", "arm_ik": {"type": "dls", "iterations_per_step": 3, "waist": "yaw"},
            "manager": {"type": "planner", "comfort_dz": 0.2}, "hold_s": 0.0, "blend_s": 0.0}
"""The retarget model the demonstrator uses. The waist yaw is solved (with it locked, grasp poses 20 cm or more
to the side stayed 4-8 cm off at rest); roll and pitch stay locked (freeing them toppled the robot). The planner
keeps the wrist 20 cm above the pelvis (default 12 cm), i.e. squats deeper: with 12 cm the wrists at low shelves
stayed 2-6 cm off at rest, with 20 cm 0-2 cm (``benchmarks/task_reach.py``). No hold before the first frame: the
planner looks ahead, so during a hold the robot already squatted and raised its arms, and a demonstration's first
state (pelvis 11 cm lower, shoulders 1 rad forward) was one a policy starting from the reset pose never sees."""


@dataclasses.dataclass
class DemoResult:
    """One scripted episode.

    Attributes:
        layout: Its scene.
        episode: The control trace as a TargetEpisode (source rate).
        judgement: Success from the physics state.
        qpos: ``(S+1, nq)`` full configuration per control step (robot and object), for rendering.
        dt: Control period (s).
        t0: Simulation time of the episode's first frame (s): the hold before it.
        closest_hand: Nearest a grasp centre came to the object's centre after the hold (m).
    """

    layout: TaskLayout
    episode: TargetEpisode
    judgement: Judgement
    qpos: np.ndarray
    dt: float
    t0: float
    closest_hand: float = float("nan")


def home_pose(model: Any) -> tuple[np.ndarray, np.ndarray]:
    """``(2, 3)`` wrist positions and ``(2, 4)`` orientations of the robot standing after a reset."""
    env = model.make_env(1, sim_model=task_model())
    obs = env.reset([0], [0], joints=START_JOINTS)
    return obs.ee_pos[0].copy(), obs.ee_quat[0].copy()


def make_model(registry=None, config: dict | None = None) -> Any:
    """The ``g1_hierarchical`` retarget model for demonstrations (:data:`RETARGET` updated by ``config``)."""
    from trajbooster.core.plugins import get_registry

    reg = registry or get_registry()
    return reg.create("retarget", {**RETARGET, **(config or {})})


def demonstrate(layouts: Sequence[TaskLayout], model: Any, hands: Any, fps: float = 30.0,
                batch: int = 8) -> list[DemoResult]:
    """Execute the scripted demonstrator on ``layouts`` in physics, ``batch`` environments at a time.

    Args:
        layouts: Scenes to demonstrate.
        model: The retarget model (:func:`make_model`).
        hands: The ``dex3`` end-effector mapper (closure -> hand joints).
        fps: Frame rate of the recorded episodes (Hz).
        batch: Environments simulated side by side.
    """
    home_p, home_q = home_pose(model)
    out: list[DemoResult] = []
    for s in range(0, len(layouts), batch):
        chunk = list(layouts[s:s + batch])
        out.extend(_run_batch(chunk, model, hands, fps, home_p, home_q))
    return out


def _run_batch(layouts: list[TaskLayout], model: Any, hands: Any, fps: float, home_p: np.ndarray,
               home_q: np.ndarray) -> list[DemoResult]:
    c = model.config
    n = len(layouts)
    env = model.make_env(n, sim_model=task_model())
    scene = SceneState(env.sim.model)
    obs = env.reset(list(range(n)), [lay.seed for lay in layouts], joints=START_JOINTS)
    for d, lay in zip(env.sim.datas, layouts, strict=True):
        scene.place(d, lay)
    eps = [script_episode(lay, home_p, home_q, fps, f"{lay.task}_{lay.seed}") for lay in layouts]
    refs = []
    for i, ep in enumerate(eps):
        hv = check_episode(ep, hands.map(ep.closure), names.HAND_JOINTS)
        refs.append(build_reference(ep, hv, names.HAND_JOINTS, obs.ee_pos[i], obs.ee_quat[i],
                                    obs.q(names.HAND_JOINTS)[i], dt=env.dt, hold_s=c.hold_s, blend_s=c.blend_s,
                                    z_offset=c.z_offset))
    env.begin(list(range(n)), refs)
    qpos = [[d.qpos.copy()] for d in env.sim.datas]

    def record(e) -> None:
        for i, d in enumerate(e.sim.datas):
            if len(qpos[i]) <= e.k[i]:
                qpos[i].append(d.qpos.copy())

    traces = run_episodes(env, model.manager, refs, obs, on_step=record)
    arm_cols = env.sim.joint_index(names.ARM_JOINTS)
    out = []
    for i, (lay, ep, ref, tr) in enumerate(zip(layouts, eps, refs, traces, strict=True)):
        target = to_target_episode(ep, ref, tr, env.dt, z_offset=c.z_offset, max_pos_err=c.max_pos_err,
                                   limit_tolerance=c.limit_tolerance, lower=env.sim.lower[arm_cols],
                                   upper=env.sim.upper[arm_cols], waist=True,
                                   action_waist=ACTION_WAIST)
        q = np.stack(qpos[i])
        track = q[:, scene.obj_q:scene.obj_q + 7]
        t0 = float(ref.source_times[0])
        first = int(round(t0 / env.dt))
        fell = bool(env.fell[i])
        out.append(DemoResult(lay, target, judge(track[first:], lay, env.dt, fell), q, env.dt, t0,
                              scene.closest_approach(q[first:])))
    return out


def render_frames(result: DemoResult, renderer: mujoco.Renderer, camera: str, times: np.ndarray) -> np.ndarray:
    """``(T, H, W, 3)`` uint8 frames of ``camera`` at episode ``times`` (s) from the recorded ``qpos``."""
    model = renderer.model
    d = mujoco.MjData(model)
    scene = SceneState(model)
    frames = []
    for t in times:
        k = min(int(round((result.t0 + t) / result.dt)), result.qpos.shape[0] - 1)
        d.qpos[:] = result.qpos[k]
        scene.place_static(d, result.layout)
        mujoco.mj_forward(model, d)
        frames.append(render_view(renderer, d, camera))
    return np.stack(frames)
