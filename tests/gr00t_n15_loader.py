"""A small reader of LeRobot v2.1 datasets that follows Isaac-GR00T N1.5's published loader schema.

Written for the tests from the schema (``gr00t/data/schema.py``) and the behaviour of
``LeRobotSingleDataset`` (``gr00t/data/dataset.py``), not from the exporter, so that it fails where
GR00T would:

* ``meta/modality.json`` validates against the ``LeRobotModalityMetadata`` fields (``start``/``end``,
  ``absolute`` default true, ``rotation_type`` one of GR00T's names, ``dtype`` default float64,
  ``original_key``); video entries map a GR00T name to a feature of ``info.json``.
* Trajectories come from ``meta/episodes.jsonl`` (``episode_index``, ``length``), tasks from
  ``meta/tasks.jsonl``; files from ``info.json``'s ``data_path`` / ``video_path`` formatted with
  ``episode_chunk = episode_index // chunks_size``, ``episode_index`` and ``video_key``.
* Every ``meta/stats.json`` entry has max, min, mean, std, q01, q99; each state / action group takes every
  statistic of its original key sliced to ``arange(start, end)`` (a per-feature ``count`` fails here).
* Video resolution from the feature's shape and names, channels and fps from its ``info`` block.
* A step reads ``base_index + delta_indices`` per key: state / action outside the episode are padded with
  the first / last row when ``absolute``, with zeros otherwise; video frames are looked up by the parquet
  ``timestamp`` of the (clipped) indices; language maps ``task_index`` through the tasks table.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Literal

import numpy as np
from pydantic import BaseModel

RotationType = Literal["axis_angle", "quaternion", "rotation_6d", "matrix", "euler_angles_rpy", "euler_angles_ryp",
                       "euler_angles_pry", "euler_angles_pyr", "euler_angles_yrp", "euler_angles_ypr"]
STATS = ("max", "min", "mean", "std", "q01", "q99")


class Field(BaseModel):
    original_key: str | None = None


class StateAction(Field):
    start: int
    end: int
    rotation_type: RotationType | None = None
    absolute: bool = True
    dtype: str = "float64"
    range: tuple[float, float] | None = None


class Modality(BaseModel):
    state: dict[str, StateAction]
    action: dict[str, StateAction]
    video: dict[str, Field]
    annotation: dict[str, Field] | None = None


class N15Dataset:
    """Read ``root`` as GR00T N1.5 does, for the given ``modality.key`` names and delta indices.

    Args:
        root: Dataset folder.
        keys: ``{"video": [...], "state": [...], "action": [...], "language": [...]}`` full keys
            (``video.rs_view``, ``state.left_arm``, ``annotation.human.task_description``).
        deltas: Delta indices per modality (``{"action": range(16), ...}``).
    """

    def __init__(self, root: Path, keys: dict[str, list[str]], deltas: dict[str, list[int]]):
        self.root, self.keys, self.deltas = Path(root), keys, {m: np.asarray(d) for m, d in deltas.items()}
        self.modality = Modality.model_validate(json.loads((self.root / "meta/modality.json").read_text()))
        self.info = json.loads((self.root / "meta/info.json").read_text())
        episodes = [json.loads(line) for line in (self.root / "meta/episodes.jsonl").read_text().splitlines()]
        self.lengths = {int(e["episode_index"]): int(e["length"]) for e in episodes}
        tasks = [json.loads(line) for line in (self.root / "meta/tasks.jsonl").read_text().splitlines()]
        self.tasks = {int(t["task_index"]): t["task"] for t in tasks}
        for modality in ("state", "action", "video"):
            for key in keys.get(modality, []):
                sub = key.removeprefix(modality + ".")
                if sub not in getattr(self.modality, modality):
                    raise KeyError(f"{key} not in modality.json {modality} keys "
                                   f"{sorted(getattr(self.modality, modality))}")
        self.stats = self._stats()
        self.video_meta = self._video_meta()

    def _stats(self) -> dict[str, dict[str, dict[str, np.ndarray]]]:
        raw = json.loads((self.root / "meta/stats.json").read_text())
        for key, entry in raw.items():
            missing = [s for s in STATS if s not in entry]
            if missing:
                raise ValueError(f"stats.json {key}: missing {missing}")
        out: dict[str, dict[str, dict[str, np.ndarray]]] = {"state": {}, "action": {}}
        for modality in ("state", "action"):
            for sub, meta in getattr(self.modality, modality).items():
                original = meta.original_key or ("observation.state" if modality == "state" else "action")
                idx = np.arange(meta.start, meta.end)
                out[modality][sub] = {name: np.asarray(v)[idx] for name, v in raw[original].items()}
        return out

    def _video_meta(self) -> dict[str, dict[str, object]]:
        out = {}
        for name, meta in self.modality.video.items():
            feat = self.info["features"][meta.original_key or name]
            out[name] = {"resolution": (feat["shape"][feat["names"].index("width")],
                                        feat["shape"][feat["names"].index("height")]),
                         "channels": feat["info"]["video.channels"], "fps": feat["info"]["video.fps"]}
        return out

    def _path(self, pattern_key: str, episode: int, **kw: str) -> Path:
        chunk = episode // int(self.info["chunks_size"])
        return self.root / self.info[pattern_key].format(episode_chunk=chunk, episode_index=episode, **kw)

    def trajectory(self, episode: int):
        import pandas as pd

        path = self._path("data_path", episode)
        if not path.is_file():
            raise FileNotFoundError(f"parquet not found at {path}")
        return pd.read_parquet(path)

    def _frames(self, episode: int, name: str, timestamps: np.ndarray) -> np.ndarray:
        import av

        path = self._path("video_path", episode, video_key=self.modality.video[name].original_key or name)
        with av.open(str(path)) as c:
            decoded = [(float(f.time), f.to_ndarray(format="rgb24")) for f in c.decode(video=0)]
        times = np.array([t for t, _ in decoded])
        out = []
        for ts in timestamps:
            j = int(np.argmin(np.abs(times - ts)))
            if abs(times[j] - ts) > 0.5 / float(self.video_meta[name]["fps"]):
                raise ValueError(f"{path}: no frame at {ts:.3f} s (nearest {times[j]:.3f} s)")
            out.append(decoded[j][1])
        return np.stack(out)

    def step(self, episode: int, base: int) -> dict[str, object]:
        """The raw data of one sample: every requested key at ``base + delta``."""
        data = self.trajectory(episode)
        length = self.lengths[episode]
        out: dict[str, object] = {}
        for modality in ("state", "action"):
            for key in self.keys.get(modality, []):
                meta = getattr(self.modality, modality)[key.removeprefix(modality + ".")]
                array = np.stack(data[meta.original_key or modality].to_numpy())[:, meta.start:meta.end]
                idx = self.deltas[modality] + base
                inside = (idx >= 0) & (idx < length)
                if meta.absolute:
                    out[key] = array[np.clip(idx, 0, length - 1)]
                else:
                    rows = np.zeros((len(idx), array.shape[1]), dtype=array.dtype)
                    rows[inside] = array[idx[inside]]
                    out[key] = rows
        clipped = lambda m: np.clip(self.deltas[m] + base, 0, length - 1)  # noqa: E731
        for key in self.keys.get("video", []):
            ts = data["timestamp"].to_numpy()[clipped("video")]
            out[key] = self._frames(episode, key.removeprefix("video."), ts)
        for key in self.keys.get("language", []):
            meta = (self.modality.annotation or {})[key.removeprefix("annotation.")]
            task_index = data[meta.original_key or key].to_numpy()[clipped("language")]
            out[key] = [self.tasks[int(t)] for t in task_index]
        return out
