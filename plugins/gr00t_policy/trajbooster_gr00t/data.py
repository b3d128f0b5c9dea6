"""Reading LeRobot v3 datasets for training and evaluation: feature names, groups, statistics, chunks.

Action chunks come from LeRobot's ``delta_timestamps`` (``action`` at ``t, t + 1/fps, ...``); steps
past an episode's end are flagged in ``action_is_pad`` and masked out of the loss and the metrics.
"""

from __future__ import annotations

import json
import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch

from trajbooster.core.errors import EpisodeError
from trajbooster_gr00t.augment import ImageTransform
from trajbooster_gr00t.normalize import CONSTANT_SPAN, MinMax
from trajbooster_gr00t.presets import MAX_ACTION_DIM

STATE_KEY, ACTION_KEY = "observation.state", "action"


def image_key(camera: str) -> str:
    """LeRobot feature key of a camera suffix."""
    return f"observation.images.{camera}"


@dataclass(frozen=True)
class DataSpec:
    """What the policy knows about its data: names, groups, normalisation statistics, rate.

    Attributes:
        state_names: ``S`` state channel names.
        action_names: ``A`` action channel names.
        action_groups: Group name -> ``(start, end)`` column span of the action (from ``modality.json``).
        state: Min-max statistics of the state.
        action: Min-max statistics of the action.
        fps: Frame rate of the dataset (Hz); chunk steps are ``1 / fps`` apart.
        scene_key: Episode-level scene feature the policy reads off the first frame (``scene_key``), or None.
        scene_names: Its channel names.
        scene: Its min-max statistics (None without a scene).
    """

    state_names: tuple[str, ...]
    action_names: tuple[str, ...]
    action_groups: dict[str, tuple[int, int]]
    state: MinMax
    action: MinMax
    fps: float
    scene_key: str | None = None
    scene_names: tuple[str, ...] = ()
    scene: MinMax | None = None

    @property
    def action_slots(self) -> np.ndarray:
        """Action columns the head predicts, in order: all of them when they fit its 32 slots; otherwise the
        columns that vary in the statistics (a constant column, such as a joint the data never moves, is
        filled with its value instead of taking a slot)."""
        if self.action.dim <= MAX_ACTION_DIM:
            return np.arange(self.action.dim)
        return np.flatnonzero(self.action.max - self.action.min > CONSTANT_SPAN)

    def to_json(self) -> dict[str, Any]:
        """JSON form (stored in checkpoints)."""
        out = {"state_names": list(self.state_names), "action_names": list(self.action_names),
               "action_groups": {k: list(v) for k, v in self.action_groups.items()},
               "state": self.state.to_json(), "action": self.action.to_json(), "fps": self.fps}
        if self.scene is not None:
            out.update(scene_key=self.scene_key, scene_names=list(self.scene_names), scene=self.scene.to_json())
        return out

    @classmethod
    def from_json(cls, data: dict[str, Any]) -> DataSpec:
        """Inverse of :meth:`to_json`."""
        scene = MinMax.from_json(data["scene"]) if data.get("scene") is not None else None
        return cls(tuple(data["state_names"]), tuple(data["action_names"]),
                   {k: (int(v[0]), int(v[1])) for k, v in data["action_groups"].items()},
                   MinMax.from_json(data["state"]), MinMax.from_json(data["action"]), float(data["fps"]),
                   data.get("scene_key"), tuple(data.get("scene_names", ())), scene)


def _read_json(path: Path, root: Path) -> dict[str, Any]:
    try:
        return json.loads(path.read_text())
    except FileNotFoundError:
        raise EpisodeError(f"LeRobot dataset {root} has no {path.relative_to(root)}", file=str(path)) from None
    except json.JSONDecodeError as exc:
        raise EpisodeError(f"not valid JSON: {exc}", file=str(path)) from None


def _names(feature: dict[str, Any], key: str, dim: int) -> tuple[str, ...]:
    names = feature.get("names")
    if isinstance(names, dict):  # {"motors": [...]} style
        names = next(iter(names.values()), None)
    if isinstance(names, list) and len(names) == dim and all(isinstance(n, str) for n in names):
        return tuple(names)
    return tuple(f"{key}_{i}" for i in range(dim))


def _groups(modality: dict[str, Any] | None, dim: int, path: Path) -> dict[str, tuple[int, int]]:
    if not modality or "action" not in modality:
        return {"all": (0, dim)}
    groups = {}
    for name, span in modality["action"].items():
        start, end = int(span["start"]), int(span["end"])
        if not 0 <= start < end <= dim:
            raise EpisodeError(f"action group {name!r} spans [{start}, {end}) outside the {dim} action columns",
                               file=str(path), field=f"action.{name}")
        groups[name] = (start, end)
    return groups


def read_spec(root: Path, cameras: Sequence[str], scene_key: str | None = None) -> DataSpec:
    """Names, groups and statistics of the dataset at ``root``; checks the cameras (and the scene feature
    ``scene_key``, when given) exist.

    Raises:
        EpisodeError: the folder, a metadata file or a feature is missing or malformed; the message
            names the file and the field.
    """
    root = Path(root)
    if not root.is_dir():
        raise EpisodeError(f"dataset folder {root} does not exist", file=str(root))
    info_path = root / "meta" / "info.json"
    info = _read_json(info_path, root)
    feats = info.get("features", {})
    for key in (STATE_KEY, ACTION_KEY, *(image_key(c) for c in cameras), *([scene_key] if scene_key else [])):
        if key not in feats:
            raise EpisodeError(f"feature {key!r} is missing; the dataset has {sorted(feats)}",
                               file=str(info_path), field=key)
    stats_path = root / "meta" / "stats.json"
    stats = _read_json(stats_path, root)
    try:
        state_mm = MinMax.from_stats(stats.get(STATE_KEY, {}), STATE_KEY)
        action_mm = MinMax.from_stats(stats.get(ACTION_KEY, {}), ACTION_KEY)
        scene_mm = MinMax.from_stats(stats.get(scene_key, {}), scene_key) if scene_key else None
    except ValueError as exc:
        raise EpisodeError(str(exc), file=str(stats_path), field=str(exc).split("'")[1]) from None
    mod_path = root / "meta" / "modality.json"
    modality = _read_json(mod_path, root) if mod_path.exists() else None
    return DataSpec(
        state_names=_names(feats[STATE_KEY], "state", state_mm.dim),
        action_names=_names(feats[ACTION_KEY], "action", action_mm.dim),
        action_groups=_groups(modality, action_mm.dim, mod_path),
        state=state_mm, action=action_mm, fps=float(info["fps"]), scene_key=scene_key,
        scene_names=_names(feats[scene_key], "scene", scene_mm.dim) if scene_mm is not None else (), scene=scene_mm)


def has_feature(root: Path, key: str) -> bool:
    """Whether the dataset at ``root`` has feature ``key`` (``meta/info.json``)."""
    return key in _read_json(Path(root) / "meta" / "info.json", Path(root)).get("features", {})


def open_lerobot(root: Path, horizon: int, fps: float, episodes: Sequence[int] | None = None):
    """A ``LeRobotDataset`` giving ``horizon``-step action chunks (offline, PyAV video decoding)."""
    os.environ.setdefault("HF_HUB_OFFLINE", "1")
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    delta = {ACTION_KEY: [i / fps for i in range(horizon)]}
    try:
        return LeRobotDataset(Path(root).name, root=root, delta_timestamps=delta, video_backend="pyav",
                              episodes=list(episodes) if episodes is not None else None)
    except (FileNotFoundError, ValueError, KeyError) as exc:
        raise EpisodeError(f"cannot open the LeRobot dataset: {exc}", file=str(root)) from exc


def num_episodes(root: Path) -> int:
    """Episode count from ``meta/info.json``."""
    return int(_read_json(Path(root) / "meta" / "info.json", Path(root))["total_episodes"])


class ChunkDataset(torch.utils.data.Dataset):
    """Training samples: images ``(K, 3, h, w)`` float, ``task`` str, raw ``state`` ``(S,)``, raw
    ``action`` ``(horizon, A)`` and ``action_is_pad`` ``(horizon,)``.

    Args:
        lerobot_ds: From :func:`open_lerobot`.
        cameras: Camera suffixes, in order.
        transform: Image preprocessing (random for training).
        cache: Keep decoded samples in memory (uint8 frames) so later epochs skip video decoding; for
            datasets that fit in RAM. Each DataLoader worker holds its own cache.
        scene_key: Also give this episode-level feature, as ``scene`` (raw).
    """

    def __init__(self, lerobot_ds, cameras: Sequence[str], transform: ImageTransform, cache: bool = False,
                 scene_key: str | None = None):
        self.ds, self.cameras, self.transform, self.scene_key = lerobot_ds, tuple(cameras), transform, scene_key
        self._cache: dict[int, dict[str, Any]] | None = {} if cache else None

    def __len__(self) -> int:
        return len(self.ds)

    def _raw(self, i: int) -> dict[str, Any]:
        if self._cache is not None and i in self._cache:
            return self._cache[i]
        item = self.ds[i]
        if self._cache is not None:
            item = dict(item)
            for c in self.cameras:
                item[image_key(c)] = (item[image_key(c)] * 255).round().to(torch.uint8)
            self._cache[i] = item
        return item

    def __getitem__(self, i: int) -> dict[str, Any]:
        item = self._raw(i)
        where = {"episode": str(int(item["episode_index"])), "file": str(self.ds.root)}
        for key in (STATE_KEY, ACTION_KEY):
            if not torch.isfinite(item[key]).all():
                raise EpisodeError(f"non-finite values at frame {int(item['frame_index'])}", field=key, **where)
        images = torch.stack([self.transform(_unit(item[image_key(c)])) for c in self.cameras])
        out = {"images": images, "task": item["task"], "state": item[STATE_KEY].float(),
               "action": item[ACTION_KEY].float(), "action_is_pad": item["action_is_pad"],
               "episode_index": item["episode_index"], "frame_index": item["frame_index"]}
        if self.scene_key is not None:
            out["scene"] = item[self.scene_key].float()
        return out


def _unit(img: torch.Tensor) -> torch.Tensor:
    """``(3, H, W)`` float in ``[0, 1]`` from LeRobot's float frames or cached uint8 ones."""
    return img.float() / 255.0 if img.dtype == torch.uint8 else img.float()


def check_dims(spec: DataSpec, other: DataSpec, where: str) -> None:
    """Raise when two specs disagree on the state or action names (e.g. eval data vs checkpoint), or on which
    action columns take the head's slots."""
    for what, a, b in (("observation.state", spec.state_names, other.state_names),
                       ("action", spec.action_names, other.action_names)):
        if a != b:
            raise EpisodeError(f"{what} channels {list(b)} differ from the policy's {list(a)}", file=where,
                               field=what)
    if spec.scene_names and other.scene_names and spec.scene_names != other.scene_names:   # (PPT data has none)
        raise EpisodeError(f"scene channels {list(other.scene_names)} ({other.scene_key}) differ from the policy's "
                           f"{list(spec.scene_names)} ({spec.scene_key})", file=where, field=str(other.scene_key))
    if not np.array_equal(spec.action_slots, other.action_slots):
        names = lambda sp: [sp.action_names[i] for i in sp.action_slots]  # noqa: E731
        raise EpisodeError(f"the head predicts action columns {names(spec)}, but in this data the varying ones are "
                           f"{names(other)} (wider than the head's {MAX_ACTION_DIM} slots, only varying columns "
                           "are predicted)", file=where, field="action")


def as_numpy(x: torch.Tensor) -> np.ndarray:
    """float32 numpy copy of a tensor."""
    return x.detach().float().cpu().numpy().astype(np.float32)
