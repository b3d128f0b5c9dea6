"""Tiny deterministic fixtures for contract checks: synthetic episodes, layouts and datasets.

Everything here runs in milliseconds on a CPU and needs no files.
"""

from __future__ import annotations

import numpy as np

from trajbooster.core.rotations import from_rotation, quat_angle_error
from trajbooster.core.types import Group, JointTrajectory, Layout, SourceEpisode, Subtask, TargetEpisode
from trajbooster.core.video import ArrayVideo


def synthetic_episode(seed: int = 0, num_frames: int = 60, fps: float = 30.0, frame: str = "agibot_base",
                      with_video: bool = True, image_hw: tuple[int, int] = (32, 48),
                      episode_id: str | None = None) -> SourceEpisode:
    """A smooth dual-arm reach-and-grasp episode.

    Hands start near ``(0.45, +-0.2, 0.9)`` m in ``frame`` and move a few centimetres along smooth
    sinusoids; closure ramps from open to closed and back. The head camera is a moving gradient.

    Args:
        seed: Random seed (same seed, same episode).
        num_frames: ``T``.
        fps: Frame rate.
        frame: Value of :attr:`SourceEpisode.frame`.
        with_video: Attach an in-memory ``"head"`` camera.
        image_hw: Camera frame size.
        episode_id: Defaults to ``synthetic_<seed>``.
    """
    from scipy.spatial.transform import Rotation

    rng = np.random.default_rng(seed)
    t = np.arange(num_frames) / fps
    phase = rng.uniform(0, 2 * np.pi, size=(2, 3))
    amp = rng.uniform(0.02, 0.08, size=(2, 3))
    base = np.array([[0.45, 0.2, 0.9], [0.45, -0.2, 0.9]]) + rng.normal(0, 0.03, size=(2, 3))
    w = 2 * np.pi / max(t[-1], 1e-6) * 0.5
    pos = base[None] + amp[None] * np.sin(w * t[:, None, None] + phase[None])
    rpy0 = rng.normal(0, 0.2, size=(2, 3))
    quat = np.empty((num_frames, 2, 4))
    for h in range(2):
        rpy = rpy0[h][None] + 0.1 * np.sin(w * t[:, None] + phase[h][None])
        quat[:, h] = from_rotation(Rotation.from_euler("xyz", rpy))
    ramp = np.clip(np.sin(np.pi * t / max(t[-1], 1e-6)) * 1.5, 0.0, 1.0)
    closure = np.stack([ramp, ramp[::-1]], axis=1)
    cameras = {}
    if with_video:
        h_, w_ = image_hw
        yy, xx = np.mgrid[0:h_, 0:w_]
        frames = np.empty((num_frames, h_, w_, 3), dtype=np.uint8)
        for i in range(num_frames):
            frames[i, ..., 0] = (xx * 255 // max(w_ - 1, 1) + 3 * i) % 256
            frames[i, ..., 1] = (yy * 255 // max(h_ - 1, 1)) % 256
            frames[i, ..., 2] = (seed * 37 + i) % 256
        cameras["head"] = ArrayVideo(frames, f"synthetic_{seed}_head")
    half = num_frames // 2
    return SourceEpisode(
        episode_id=episode_id or f"synthetic_{seed}",
        task_id=f"synthetic_task_{seed % 2}",
        timestamps=t,
        ee_pos=pos,
        ee_quat=quat,
        closure=closure,
        instruction=["pick up the cube", "place the cube on the shelf"][seed % 2],
        frame=frame,
        fps=fps,
        end_effector="gripper",
        subtasks=(Subtask(0, half - 1, "reach the cube", "Reach"),
                  Subtask(half, num_frames - 1, "grasp the cube", "Pick")) if num_frames >= 2 else (),
        cameras=cameras,
    )


def toy_layouts(arm_dof: int = 2, hand_dof: int = 1) -> tuple[Layout, Layout]:
    """Small state and action layouts in the GR00T whole-body grouping (arms, hands, base)."""
    groups = []
    for side in ("left", "right"):
        groups.append(Group(f"{side}_arm", tuple(f"{side}_arm_{i}" for i in range(arm_dof))))
    for side in ("left", "right"):
        groups.append(Group(f"{side}_hand", tuple(f"{side}_hand_{i}" for i in range(hand_dof))))
    action = Layout(tuple(groups) + (Group("base", ("vx", "vy", "vyaw", "height"), absolute=False),))
    state = Layout(tuple(groups))
    return state, action


def synthetic_target_episode(seed: int = 0, num_frames: int = 40, fps: float = 30.0,
                             image_hw: tuple[int, int] = (32, 48)) -> TargetEpisode:
    """A target episode whose actions are a smooth, learnable function of time and of the state."""
    src = synthetic_episode(seed, num_frames, fps, frame="target_workspace", image_hw=image_hw)
    state_layout, action_layout = toy_layouts()
    t = src.timestamps
    rng = np.random.default_rng(seed)
    freq = rng.uniform(0.5, 1.5, size=state_layout.dim)
    state = np.sin(freq[None] * t[:, None] * 2 * np.pi + seed).astype(np.float32)
    nxt = np.roll(state, -1, axis=0)
    nxt[-1] = state[-1]
    base = np.stack([0.1 * np.ones_like(t), np.zeros_like(t), 0.2 * np.sin(t), 0.7 + 0.02 * np.cos(t)], axis=1)
    action = np.concatenate([nxt, base.astype(np.float32)], axis=1).astype(np.float32)
    err = np.zeros((num_frames, 2))
    return TargetEpisode(
        episode_id=src.episode_id, task_id=src.task_id, instruction=src.instruction, fps=fps,
        timestamps=t, state=state, action=action, state_layout=state_layout, action_layout=action_layout,
        ee_target_pos=src.ee_pos, ee_target_quat=src.ee_quat, ee_pos=src.ee_pos, ee_quat=src.ee_quat,
        pos_err=err, rot_err=quat_angle_error(src.ee_quat, src.ee_quat), valid=np.ones(num_frames, bool),
        cameras=src.cameras,
    )


def closure_sweep(num_frames: int = 21) -> np.ndarray:
    """``(T, 2)`` closures covering ``[0, 1]`` for both hands (left ascending, right descending)."""
    c = np.linspace(0.0, 1.0, num_frames)
    return np.stack([c, c[::-1]], axis=1)


def hand_zeros(names: tuple[str, ...], num_frames: int) -> JointTrajectory:
    """An all-zero hand trajectory with the given joint names."""
    return JointTrajectory(names, np.zeros((num_frames, len(names))))
