"""Closed-loop rollouts: an actor's action chunks executed by the G1's own servos and worker in physics.

No inverse kinematics in the loop: each action row (the demonstrations' layout: 14 arm, 14 hand and the waist
yaw joint targets, then the base command ``vx, vy, vyaw, height``) is sent as it is, joint targets clipped to the joint
limits. The demonstrator's own environment does the sending (:meth:`HierarchicalEnv.send_upper` and
:meth:`~HierarchicalEnv.send_command`), so the joints get the same gravity and velocity feed-forward and the
base command the same worker and command clipping as in the demonstrations. The
environment starts like a demonstration: the start pose, held for the demonstrator's hold time, then frame 0.

The actor is queried at the dataset's frame rate every ``execute`` frames with the head-camera image and the
state (the actor's ``state_names``, default :data:`STATE_LAYOUT`) and its chunk's first ``execute`` rows
are played, one row per frame, each held for the control steps inside that frame. Action columns are read by
the actor's ``action_names`` (default :data:`ACTION_LAYOUT`); joints its action lacks hold their start pose.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import mujoco
import numpy as np

from trajbooster.core.types import TaskOutcome
from trajbooster_g1.demos.scene import HEAD_CAMERA
from trajbooster_g1.retarget.output import BASE_CHANNELS
from trajbooster_g1.retarget.output import layouts as retarget_layouts
from trajbooster_g1.tasksuite.layout import TaskLayout
from trajbooster_g1.tasksuite.scene import START_JOINTS, SceneState, render_view, task_model
from trajbooster_g1.tasksuite.success import judge

ACTION_WAIST = ("waist_yaw_joint",)
"""Waist joints in the demonstrations' action: the one the demonstrator's arm IK solves (roll and pitch only
follow the measured waist; the state holds all three)."""
STATE_LAYOUT, ACTION_LAYOUT = retarget_layouts(waist=True, action_waist=ACTION_WAIST)
"""The demonstrations' layouts: the retargeted triplets' groups plus the waist (the demonstrator turns it)."""


def state_vector(obs: Any) -> np.ndarray:
    """``(N, S)`` float32 state rows in :data:`STATE_LAYOUT` order from a simulation observation."""
    cols = []
    for g in STATE_LAYOUT.groups:
        if g.name == "base_pose":
            cols += [obs.base_pos, obs.base_quat]
        else:
            cols.append(obs.q(list(g.names)))
    return np.concatenate(cols, 1).astype(np.float32)


def channel_index(known: Sequence[str], names: Sequence[str], what: str) -> np.ndarray:
    """Positions of ``names`` in ``known``.

    Raises:
        ValueError: a name the task suite does not provide.
    """
    pos = {n: i for i, n in enumerate(known)}
    unknown = [n for n in names if n not in pos]
    if unknown:
        raise ValueError(f"actor {what} channels {unknown} are not among the G1 task suite's {list(known)}")
    return np.array([pos[n] for n in names], int)


class Rollout:
    """Runs actors in ``N`` task-scene environments built from a ``g1_hierarchical`` retarget model.

    Args:
        model: The retarget model whose worker, simulation and feed-forward settings are used.
        image_size: Head-camera frame size (px, square), as in the demonstration dataset.
        camera_key: The observation key's camera name (``observation.images.<camera_key>``).
        execute: Chunk rows played before the actor is asked again.
        fps: Frame rate of the actions (Hz), the demonstration dataset's.
    """

    def __init__(self, model: Any, image_size: int = 128, camera_key: str = "ego_view", execute: int = 8,
                 fps: float = 30.0):
        self.model, self.image_size, self.camera_key = model, int(image_size), camera_key
        self.execute, self.fps = int(execute), float(fps)
        self.hold_s = float(model.config.hold_s)

    def run(self, actor: Any, layouts: Sequence[TaskLayout], duration: float, video: int = 0,
            record: bool = False) -> list[TaskOutcome]:
        """Run ``actor`` on every layout (all side by side) for ``duration`` seconds after the hold.

        Args:
            video: Keep the head-camera frames of the first ``video`` episodes (``TaskOutcome.frames``).
            record: Also keep, for every episode, every frame's image and full state (:data:`STATE_LAYOUT`):
                ``frames`` and :attr:`states` ``(T, S)``, and :attr:`stopped` (the first frame after a fall,
                or T), for corrective demonstrations (:mod:`.dagger`).
        """
        n = len(layouts)
        if record:
            video = n
        env = self.model.make_env(n, sim_model=task_model((self.image_size, self.image_size)))
        sim = env.sim
        scene = SceneState(sim.model)
        obs = env.reset(list(range(n)), [lay.seed for lay in layouts], joints=START_JOINTS)
        for d, lay in zip(sim.datas, layouts, strict=True):
            scene.place(d, lay)
        renderer = mujoco.Renderer(sim.model, self.image_size, self.image_size)
        upper = env.upper_joints
        cols = sim.joint_index(upper)
        lower, high = sim.lower[cols], sim.upper[cols]
        state_names = getattr(actor, "state_names", None)
        state_idx = channel_index(STATE_LAYOUT.names, state_names or STATE_LAYOUT.names, "state")
        action_names = list(getattr(actor, "action_names", None) or ACTION_LAYOUT.names)
        channel_index(ACTION_LAYOUT.names, action_names, "action")
        missing = [c for c in BASE_CHANNELS if c not in action_names]
        if missing:
            raise ValueError(f"actor actions lack the base command channels {missing}")
        column = {name: i for i, name in enumerate(action_names)}
        in_action = np.isin(upper, action_names)
        act_idx = np.array([column[j] for j in np.asarray(upper)[in_action]], int)
        base = np.array([column[c] for c in BASE_CHANNELS], int)
        hold = obs.q(list(upper)).copy()   # before frame 0, and for IK-solved waist joints the action lacks
        command = np.tile(env.command[0], (n, 1))
        instructions = [lay.instruction for lay in layouts]
        steps_hold = int(round(self.hold_s / env.dt))
        steps = steps_hold + int(round(duration / env.dt))
        tracks = np.zeros((n, steps + 1, 7))
        tracks[:, 0] = [scene.object_pose(d) for d in sim.datas]
        closest = np.full(n, np.inf)   # nearest any grasp centre came to the object's centre (m)
        frames: list[list[np.ndarray]] = [[] for _ in range(min(video, n))]
        done = np.zeros(n, bool)
        fell = np.zeros(n, bool)
        chunk, chunk_frame = None, -10 ** 9
        last_frame = -1
        states: list[list[np.ndarray]] = [[] for _ in range(n if record else 0)]
        stopped = np.full(n, -1)
        for s in range(steps):
            target, cmd = hold, command
            if s >= steps_hold:
                f = int(((s - steps_hold) * env.dt + 1e-9) * self.fps)
                if f != last_frame:   # a new frame: the video's, and every execute-th one a query
                    last_frame = f
                    query = chunk is None or f - chunk_frame >= self.execute
                    images = np.stack([self._render(renderer, d) for d in sim.datas]) if query else None
                    for i in range(len(frames)):
                        frames[i].append(images[i] if query else self._render(renderer, sim.datas[i]))
                    rows = state_vector(obs) if record or query else None
                    if record:
                        for i in range(n):
                            states[i].append(rows[i])
                            if done[i] and stopped[i] < 0:
                                stopped[i] = f
                    if query:
                        ob = {"observation.state": rows[:, state_idx], "task": instructions,
                              "frame_index": np.full(n, f, np.int64), f"observation.images.{self.camera_key}": images}
                        chunk = np.asarray(actor(ob), float)
                        if chunk.ndim != 3 or chunk.shape[0] != n or chunk.shape[2] != len(action_names):
                            raise ValueError(f"actor returned {chunk.shape}, expected ({n}, H, {len(action_names)})")
                        chunk_frame = f
                row = chunk[:, min(f - chunk_frame, chunk.shape[1] - 1)]
                target = hold.copy()
                target[:, in_action] = row[:, act_idx]
                cmd = row[:, base]
            env.send_command(cmd)
            env.send_upper(np.clip(target, lower, high))
            obs = sim.step(skip=done)
            env.obs = obs
            fallen, _ = sim.fallen(obs)
            fell |= fallen & ~done
            done |= fallen
            tracks[:, s + 1] = [scene.object_pose(d) for d in sim.datas]
            for i, d in enumerate(sim.datas):
                if not done[i]:
                    closest[i] = min(closest[i], scene.hand_gap(d))
        renderer.close()
        if record:
            self.states = [np.stack(st) for st in states]
            self.stopped = np.where(stopped < 0, [len(st) for st in states], stopped)
        out = []
        for i, lay in enumerate(layouts):
            j = judge(tracks[i, steps_hold:], lay, env.dt, bool(fell[i]))
            out.append(TaskOutcome(task=lay.task, layout_id=str(lay.seed), bucket=lay.bucket, success=j.success,
                                   fell=j.fell, time_to_success=j.time_to_success, duration=duration,
                                   info={"goal_dist_m": j.goal_dist, "lifted": float(j.lifted),
                                         "closest_hand_m": float(closest[i])},
                                   frames=np.stack(frames[i]) if i < len(frames) else None))
        return out

    def _render(self, renderer: mujoco.Renderer, data: mujoco.MjData) -> np.ndarray:
        return render_view(renderer, data, HEAD_CAMERA)
