"""Per-hand workspace statistics (mean/std of x, y, z) with provenance, and where they come from.

Source statistics come from source episodes; target statistics from a target-domain LeRobot v3
dataset (end-effector positions by forward kinematics of its joint states, joints matched by the
feature *names* in ``meta/info.json``) or from a JSON file.
"""

from __future__ import annotations

import datetime as _dt
import json
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from importlib import metadata
from pathlib import Path
from typing import Any

import numpy as np

from trajbooster.core.types import HANDS, JointTrajectory, SourceEpisode

AXES = ("x", "y", "z")


@dataclass(frozen=True)
class HandStats:
    """Statistics of one domain.

    Attributes:
        mean: ``(2, 3)`` per-hand mean position (hand axis [left, right], x y z), m.
        std: ``(2, 3)`` per-hand standard deviation, m.
        frames: Number of frames the statistics were taken over.
        episodes: Number of episodes.
        provenance: What data, when, which episodes, versions.
    """

    mean: np.ndarray
    std: np.ndarray
    frames: int
    episodes: int
    provenance: Mapping[str, Any] = field(default_factory=dict)

    @classmethod
    def from_positions(cls, positions: np.ndarray, episodes: int, provenance: Mapping[str, Any]) -> HandStats:
        """Statistics of ``(T, 2, 3)`` positions."""
        if positions.ndim != 3 or positions.shape[1:] != (2, 3) or positions.shape[0] < 2:
            raise ValueError(f"need (T >= 2, 2, 3) positions, got {positions.shape}")
        return cls(positions.mean(axis=0), positions.std(axis=0), int(positions.shape[0]), episodes,
                   dict(provenance))

    def to_dict(self) -> dict[str, Any]:
        """JSON form ``{hand: {axis: {mean, std}}, frames, episodes, provenance}``."""
        out: dict[str, Any] = {h: {a: {"mean": float(self.mean[i, j]), "std": float(self.std[i, j])}
                                   for j, a in enumerate(AXES)} for i, h in enumerate(HANDS)}
        out.update(frames=self.frames, episodes=self.episodes, provenance=dict(self.provenance))
        return out

    @classmethod
    def from_dict(cls, data: Mapping[str, Any], where: str = "statistics") -> HandStats:
        """Inverse of :meth:`to_dict`; the error names the missing entry."""
        mean, std = np.zeros((2, 3)), np.zeros((2, 3))
        for i, h in enumerate(HANDS):
            for j, a in enumerate(AXES):
                try:
                    mean[i, j] = float(data[h][a]["mean"])
                    std[i, j] = float(data[h][a]["std"])
                except (KeyError, TypeError, ValueError):
                    raise ValueError(f"{where}: missing or invalid {h}.{a}.mean/std") from None
        if not (np.isfinite(mean).all() and np.isfinite(std).all() and (std >= 0).all()):
            raise ValueError(f"{where}: statistics must be finite with std >= 0")
        return cls(mean, std, int(data.get("frames", 0)), int(data.get("episodes", 0)),
                   dict(data.get("provenance", {})))


def versions() -> dict[str, str]:
    """Versions of the packages that produced statistics."""
    out = {}
    for dist in ("trajbooster", "trajbooster-agibot", "numpy"):
        try:
            out[dist] = metadata.version(dist)
        except metadata.PackageNotFoundError:
            pass
    return out


def now() -> str:
    """UTC time stamp, ISO 8601."""
    return _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds")


def source_stats(episodes: Iterable[SourceEpisode], max_episodes: int | None = None) -> HandStats:
    """Statistics of the EE positions of the episodes (in their own frame), accumulated as running
    sums so memory does not grow with the dataset.

    Args:
        episodes: Source episodes.
        max_episodes: Stop after this many (None: all).
    """
    n, total, total_sq = 0, np.zeros((2, 3)), np.zeros((2, 3))
    ids, frames = [], set()
    for ep in episodes:
        pos = np.asarray(ep.ee_pos, float)
        n += pos.shape[0]
        total += pos.sum(axis=0)
        total_sq += np.square(pos).sum(axis=0)
        ids.append(ep.episode_id)
        frames.add(ep.frame)
        if max_episodes is not None and len(ids) >= max_episodes:
            break
    if n < 2:
        raise ValueError("no source episodes to take statistics from")
    mean = total / n
    std = np.sqrt(np.maximum(total_sq / n - np.square(mean), 0.0))
    prov = {"kind": "source_episodes", "frame": sorted(frames), "episode_ids": ids, "computed_at": now(),
            "versions": versions()}
    return HandStats(mean, std, n, len(ids), prov)


def _feature_names(info: Mapping[str, Any], key: str, path: Path) -> list[str]:
    feats = info.get("features", {})
    if key not in feats:
        raise ValueError(f"{path}: no feature {key!r}; features are {sorted(feats)}")
    names = feats[key].get("names")
    if isinstance(names, Mapping):  # LeRobot sometimes nests names, e.g. {"motors": [...]}
        names = next(iter(names.values()), None) if len(names) == 1 else None
    if not isinstance(names, list) or not all(isinstance(n, str) for n in names):
        raise ValueError(f"{path}: feature {key!r} has no list of channel names (needed to match joints by name)")
    return names


def read_joint_states(root: Path, state_key: str) -> tuple[JointTrajectory, int, dict[str, Any]]:
    """Joint states of a LeRobot v3 dataset, straight from its parquet files.

    Returns:
        The ``(T, J)`` named states of all episodes, the number of episodes and the dataset's info.json.
    """
    import pyarrow.parquet as pq

    info_path = root / "meta" / "info.json"
    try:
        info = json.loads(info_path.read_text())
    except (OSError, json.JSONDecodeError) as exc:
        raise ValueError(f"{info_path}: cannot read LeRobot info ({exc})") from None
    names = _feature_names(info, state_key, info_path)
    files = sorted((root / "data").glob("chunk-*/file-*.parquet"))
    if not files:
        raise ValueError(f"{root}: no data/chunk-*/file-*.parquet files")
    rows, episodes = [], set()
    for f in files:
        table = pq.read_table(f, columns=[state_key, "episode_index"])
        rows.append(np.asarray(table.column(state_key).to_pylist(), dtype=np.float64))
        episodes.update(table.column("episode_index").to_pylist())
    states = np.concatenate(rows)
    if states.ndim != 2 or states.shape[1] != len(names):
        raise ValueError(f"{root}: {state_key} has shape {states.shape}, info.json names {len(names)} channels")
    return JointTrajectory(tuple(names), states), len(episodes), info


def target_stats_from_dataset(root: Path, kinematics: Any, state_key: str, max_frames: int | None) -> HandStats:
    """Target statistics by forward kinematics of a LeRobot dataset's joint states.

    Args:
        root: LeRobot v3 dataset folder.
        kinematics: A :class:`~trajbooster.core.interfaces.Kinematics` component.
        state_key: The joint-state feature.
        max_frames: Evenly subsample to at most this many frames.
    """
    joints, n_eps, info = read_joint_states(root, state_key)
    missing = [n for n in kinematics.joint_names if n not in joints.names]
    if missing:
        raise ValueError(f"{root}: {state_key} lacks joints the kinematics needs: {missing[:6]}")
    pos = joints.positions
    if max_frames is not None and pos.shape[0] > max_frames:
        pos = pos[np.linspace(0, pos.shape[0] - 1, max_frames).round().astype(int)]
    ee_pos, _ = kinematics.ee_poses(JointTrajectory(joints.names, pos))
    prov = {"kind": "lerobot_dataset", "root": str(root), "codebase_version": info.get("codebase_version"),
            "robot_type": info.get("robot_type"), "fps": info.get("fps"), "total_frames": info.get("total_frames"),
            "state_key": state_key, "kinematics": kinematics.config.model_dump(mode="json"),
            "frames_used": int(pos.shape[0]), "computed_at": now(), "versions": versions()}
    return HandStats.from_positions(np.asarray(ee_pos, float), n_eps, prov)


def load_target_stats(path: Path) -> HandStats:
    """Target statistics from a JSON file: a ``{"target": ...}`` statistics file or one domain's dict."""
    try:
        data = json.loads(Path(path).read_text())
    except (OSError, json.JSONDecodeError) as exc:
        raise ValueError(f"{path}: cannot read statistics ({exc})") from None
    section = data.get("target", data) if isinstance(data, dict) else None
    if not isinstance(section, dict):
        raise ValueError(f"{path}: statistics must be a JSON object")
    stats = HandStats.from_dict(section, str(path))
    prov = dict(stats.provenance)
    prov.setdefault("file", str(path))
    return HandStats(stats.mean, stats.std, stats.frames, stats.episodes, prov)
