"""Small LeRobot v3 triplet datasets for tests, benchmarks and the quick PPT study.

:func:`write_dataset` writes :class:`~trajbooster.core.types.TargetEpisode` objects in the layout the
core exporter produces (``observation.state``, ``action``, ``observation.images.<camera>``, names in
``info.json`` and groups in ``meta/modality.json``). It uses the core exporter when the installed core
ships one and LeRobot's own writer otherwise.
"""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from trajbooster.core.types import TargetEpisode
from trajbooster.testing.fixtures import synthetic_target_episode

TASKS = ("pick up the cube", "place the cube on the shelf", "pass the water bottle")
"""Instructions of the synthetic tasks; each shifts the base commands and hand motion differently."""


def synthetic_triplets(num_episodes: int, seed: int = 0, tasks: Sequence[int] = (0, 1), num_frames: int = 40,
                       image_hw: tuple[int, int] = (32, 48)) -> list[TargetEpisode]:
    """Target episodes whose actions depend on the state, the time and the task.

    Episode ``i`` gets task ``tasks[i % len(tasks)]`` of :data:`TASKS`; its base command block gets a
    task-specific offset, so a policy must read the instruction to predict it.

    Args:
        num_episodes: How many episodes.
        seed: Base seed (episode ``i`` uses ``seed * 1000 + i``).
        tasks: Indices into :data:`TASKS`.
        num_frames: Frames per episode.
        image_hw: Camera frame size.
    """
    out = []
    for i in range(num_episodes):
        task = tasks[i % len(tasks)]
        ep = synthetic_target_episode(seed * 1000 + i, num_frames=num_frames, image_hw=image_hw)
        action = ep.action.copy()
        base = ep.action_layout.slice("base")
        action[:, base] += np.float32(0.3 * (task - 1))
        t = ep.timestamps.astype(np.float32)
        action[:, base.start] += np.float32(0.2) * np.sin((task + 1) * t)
        out.append(dataclasses.replace(ep, action=action, instruction=TASKS[task], task_id=f"task_{task}",
                                       episode_id=f"syn_{seed}_{i}"))
    return out


def _modality(ep: TargetEpisode, camera: str) -> dict:
    def groups(layout) -> dict:
        spans, start = {}, 0
        for g in layout.groups:
            spans[g.name] = {"start": start, "end": start + len(g.names)}
            start += len(g.names)
        return spans

    return {"state": groups(ep.state_layout), "action": groups(ep.action_layout),
            "video": {camera: {"original_key": f"observation.images.{camera}"}},
            "annotation": {"human.task_description": {"original_key": "task_index"}}}


def write_dataset(episodes: Sequence[TargetEpisode], root: Path, camera: str = "ego_view", source_camera: str = "head",
                  use_videos: bool = True, repo_id: str = "trajbooster/synthetic") -> Path:
    """Write episodes as a LeRobot v3 dataset at ``root`` (which must not exist).

    Args:
        episodes: Episodes with a camera called ``source_camera``.
        root: Dataset folder.
        camera: Feature suffix of the camera (``observation.images.<camera>``).
        source_camera: Key of the camera in :attr:`TargetEpisode.cameras`.
        use_videos: Encode the camera as video (else PNG frames inside the parquet files).
        repo_id: Repo id stored in the metadata.
    """
    try:
        from trajbooster.core.exporter import write_lerobot_dataset

        from trajbooster.core.config import ExportConfig
    except ImportError:
        write_lerobot_dataset = None
    if write_lerobot_dataset is not None:
        cfg = ExportConfig(repo_id=repo_id, cameras={source_camera: camera}, use_videos=use_videos,
                           image_size=None)
        write_lerobot_dataset(list(episodes), Path(root), cfg)
        return Path(root)
    return _write_with_lerobot(episodes, Path(root), camera, source_camera, use_videos, repo_id)


def _frames(ep: TargetEpisode, source_camera: str) -> np.ndarray:
    return np.asarray(ep.cameras[source_camera].read(None), dtype=np.uint8)


def _write_with_lerobot(episodes: Sequence[TargetEpisode], root: Path, camera: str, source_camera: str,
                        use_videos: bool, repo_id: str) -> Path:
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    first = episodes[0]
    frames0 = _frames(first, source_camera)
    features = {
        "observation.state": {"dtype": "float32", "shape": (first.state.shape[1],),
                              "names": list(first.state_layout.names)},
        "action": {"dtype": "float32", "shape": (first.action.shape[1],), "names": list(first.action_layout.names)},
        f"observation.images.{camera}": {"dtype": "video" if use_videos else "image",
                                         "shape": frames0.shape[1:], "names": ["height", "width", "channels"]},
    }
    ds = LeRobotDataset.create(repo_id, fps=int(round(first.fps)), features=features, root=root,
                               use_videos=use_videos, vcodec="h264")
    for ep in episodes:
        frames = _frames(ep, source_camera)
        for t in range(len(ep.timestamps)):
            ds.add_frame({"observation.state": ep.state[t].astype(np.float32),
                          "action": ep.action[t].astype(np.float32),
                          f"observation.images.{camera}": frames[t], "task": ep.instruction})
        ds.save_episode()
    ds.finalize()
    (root / "meta" / "modality.json").write_text(json.dumps(_modality(first, camera), indent=2))
    return root
