"""Small LeRobot v3 triplet datasets for tests, benchmarks and the quick PPT study.

:func:`write_dataset` writes :class:`~trajbooster.core.types.TargetEpisode` objects through the core
exporter (``observation.state``, ``action``, ``observation.images.<camera>``, names in ``info.json``,
groups in ``meta/modality.json``), exactly as a retargeting run does.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from trajbooster.core.types import TargetEpisode
from trajbooster.testing.fixtures import synthetic_target_episode

TASKS = ("pick up the cube", "place the cube on the shelf", "pass the water bottle")
"""Instructions of the synthetic tasks; each has its own motion rate and base velocity."""


SCENE_NAMES = ("bar_x", "bar_x_sq")
"""Channels of the synthetic scene (``synthetic_triplets(scene=True)``): where the bar starts, as a fraction of the
image width, and its square."""


def synthetic_triplets(num_episodes: int, seed: int = 0, tasks: Sequence[int] = (0, 1), num_frames: int = 40,
                       image_hw: tuple[int, int] = (32, 48), fps: float = 30.0,
                       scene: bool = False) -> list[TargetEpisode]:
    """Target episodes whose action chunks are determined by the observation and the instruction.

    Each episode follows a phase ``phi(t) = phi0 + w_k t`` with a task-specific rate ``w_k``; the state
    (toy layout: 2 arm joints per arm, 1 hand joint per hand) holds ``sin``/``cos`` of the phase, so the
    state fixes the phase and the instruction fixes the rate; the action is the next state plus base
    commands ``(vx_k, 0, 0.2 sin phi, 0.7 + 0.02 cos phi)`` with a task-specific ``vx_k``. The camera shows
    a bar whose position follows the phase over a task-coloured background.

    Args:
        num_episodes: How many episodes.
        seed: Base seed (episode ``i`` draws its start phase and amplitude from ``seed * 1000 + i``).
        tasks: Indices into :data:`TASKS`; episode ``i`` gets ``tasks[i % len(tasks)]``.
        num_frames: Frames per episode.
        image_hw: Camera frame size.
        fps: Frame rate (Hz).
        scene: Also give each episode ``extras["scene"]`` (:data:`SCENE_NAMES`): the bar's start position, which
            its first frame shows.
    """
    from trajbooster.core.video import ArrayVideo

    out = []
    h, w = image_hw
    for i in range(num_episodes):
        task = tasks[i % len(tasks)]
        rng = np.random.default_rng(seed * 1000 + i)
        ep = synthetic_target_episode(seed * 1000 + i, num_frames=num_frames, fps=fps, image_hw=image_hw)
        t = np.arange(num_frames + 1) / fps
        rate = 2 * np.pi * (0.4 + 0.35 * task)
        phi = rng.uniform(0, 2 * np.pi) + rate * t
        amp = 0.8 + 0.1 * rng.standard_normal()
        full = np.stack([amp * np.sin(phi), amp * np.cos(phi), amp * np.sin(phi + np.pi / 3),
                         amp * np.cos(phi + np.pi / 3), 0.5 + 0.5 * np.sin(phi), 0.5 + 0.5 * np.cos(phi)], axis=1)
        state = full[:-1]
        base = np.stack([np.full(num_frames, 0.1 + 0.15 * task), np.zeros(num_frames), 0.2 * np.sin(phi[:-1]),
                         0.7 + 0.02 * np.cos(phi[:-1])], axis=1)
        action = np.concatenate([full[1:], base], axis=1)
        frames = np.empty((num_frames, h, w, 3), dtype=np.uint8)
        frames[...] = np.array([60 + 80 * task, 90, 200 - 70 * task], dtype=np.uint8)
        cols = ((0.5 + 0.45 * np.sin(phi[:-1])) * (w - 4)).astype(int)
        for f, c in enumerate(cols):
            frames[f, :, c:c + 4] = 255
        bar_x = (cols[0] + 2) / w
        extras = {**ep.extras, "scene": np.array([bar_x, bar_x ** 2], np.float32)} if scene else ep.extras
        out.append(dataclasses.replace(
            ep, state=state.astype(np.float32), action=action.astype(np.float32), instruction=TASKS[task],
            task_id=f"task_{task}", episode_id=f"syn_{seed}_{i}",
            cameras={"head": ArrayVideo(frames, f"syn_{seed}_{i}_head")}, extras=extras))
    return out


def write_dataset(episodes: Sequence[TargetEpisode], root: Path, camera: str = "ego_view", source_camera: str = "head",
                  use_videos: bool = True, repo_id: str = "trajbooster/synthetic",
                  extras: dict[str, list[str]] | None = None) -> Path:
    """Write episodes as a LeRobot v3 dataset at ``root`` with the core exporter (frames kept at their size).

    Args:
        episodes: Episodes with a camera called ``source_camera``.
        root: Dataset folder.
        camera: Feature suffix of the camera (``observation.images.<camera>``).
        source_camera: Key of the camera in :attr:`TargetEpisode.cameras`.
        use_videos: Encode the camera as video (else PNG frames inside the parquet files).
        repo_id: Repo id stored in the metadata.
        extras: ``export.observation_extras``: episode extras written as ``observation.<key>`` features.
    """
    from trajbooster.core.config import ExportConfig
    from trajbooster.core.exporter import write_lerobot_dataset

    cfg = ExportConfig(repo_id=repo_id, cameras={source_camera: camera}, use_videos=use_videos, image_size=None,
                       robot_type="synthetic", gr00t_video_keys={}, observation_extras=extras or {})
    return write_lerobot_dataset(list(episodes), Path(root), cfg)
