"""A SourceDataset reading one ``.npz`` file per episode.

File format (all SI, quaternions wxyz, hand axis [left, right]):

* ``timestamps`` (T,) seconds, ``ee_pos`` (T, 2, 3) m, ``ee_quat`` (T, 2, 4), ``closure`` (T, 2) in [0, 1]
* ``instruction`` a 0-d string array; ``task_id`` optional 0-d string array
* optional ``<episode_id>.mp4`` next to it: the head camera
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Literal

import numpy as np

from trajbooster.core import ComponentConfig, EpisodeError, Mp4Video, SourceDataset, SourceEpisode

_SHAPES = {"timestamps": (None,), "ee_pos": (None, 2, 3), "ee_quat": (None, 2, 4), "closure": (None, 2)}


class NpzSourceConfig(ComponentConfig):
    """Config of :class:`NpzSource`."""

    type: Literal["npz_episodes"] = "npz_episodes"
    root: Path
    frame: str = "agibot_base"
    fps: float = 30.0


class NpzSource(SourceDataset):
    """Episodes from a folder of ``.npz`` files, one per episode."""

    capabilities = frozenset({"video", "writable"})

    @classmethod
    def from_episodes(cls, episodes, root: Path) -> NpzSource:
        """Write ``episodes`` in this plugin's file format under ``root`` and return a source reading them.

        The contract kit's ``"writable"`` checks use it to feed the reader episodes whose right reading is known
        (one hand moving, known rotations, a NaN in one field).
        """
        for ep in episodes:
            np.savez(Path(root) / f"{ep.episode_id}.npz", timestamps=ep.timestamps, ee_pos=ep.ee_pos,
                     ee_quat=ep.ee_quat, closure=ep.closure, instruction=np.array(ep.instruction),
                     task_id=np.array(ep.task_id))
        return cls(NpzSourceConfig(root=Path(root), frame=episodes[0].frame if episodes else "agibot_base",
                                   fps=episodes[0].fps if episodes else 30.0))

    @classmethod
    def check_config(cls, config: NpzSourceConfig) -> list[tuple[str, str]]:
        if not Path(config.root).is_dir():
            return [("root", f"folder {config.root} does not exist")]
        return []

    def episode_ids(self) -> list[str]:
        return sorted(p.stem for p in Path(self.config.root).glob("*.npz") if re.fullmatch(r"[\w.-]+", p.stem))

    def load(self, episode_id: str) -> SourceEpisode:
        path = Path(self.config.root) / f"{episode_id}.npz"
        if not path.is_file():
            raise EpisodeError("no such episode", episode=episode_id, file=str(path))
        with np.load(path, allow_pickle=False) as data:
            arrays = {}
            for key, shape in _SHAPES.items():
                if key not in data:
                    raise EpisodeError("missing array", episode=episode_id, file=str(path), field=key)
                a = np.asarray(data[key], dtype=np.float64)
                if a.ndim != len(shape) or any(s is not None and s != d for s, d in zip(shape, a.shape, strict=True)):
                    raise EpisodeError(f"shape {a.shape}, expected {shape}", episode=episode_id, file=str(path), field=key)
                if not np.all(np.isfinite(a)):
                    raise EpisodeError("non-finite values", episode=episode_id, file=str(path), field=key)
                arrays[key] = a
            instruction = str(data["instruction"]) if "instruction" in data else ""
            task_id = str(data["task_id"]) if "task_id" in data else "default"
        n = arrays["timestamps"].shape[0]
        for key, a in arrays.items():
            if a.shape[0] != n:
                raise EpisodeError(f"{a.shape[0]} frames, timestamps have {n}", episode=episode_id, file=str(path),
                                   field=key)
        if np.any(np.diff(arrays["timestamps"]) <= 0):
            raise EpisodeError("timestamps not strictly increasing", episode=episode_id, file=str(path),
                               field="timestamps")
        norms = np.linalg.norm(arrays["ee_quat"], axis=-1)
        if np.max(np.abs(norms - 1)) > 1e-3:
            raise EpisodeError("quaternions are not unit length", episode=episode_id, file=str(path), field="ee_quat")
        video = path.with_suffix(".mp4")
        return SourceEpisode(
            episode_id=episode_id, task_id=task_id, timestamps=arrays["timestamps"] - arrays["timestamps"][0],
            ee_pos=arrays["ee_pos"], ee_quat=arrays["ee_quat"] / norms[..., None],
            closure=np.clip(arrays["closure"], 0.0, 1.0), instruction=instruction, frame=self.config.frame,
            fps=self.config.fps, cameras={"head": Mp4Video(video)} if video.is_file() else {})
