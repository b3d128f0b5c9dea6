"""Per-hand workspace statistics (mean/std of x, y, z) with provenance, and where they come from.

Source statistics come from source episodes; target statistics from a target-domain LeRobot v3
dataset (end-effector positions by forward kinematics of its joint states, joints matched by the
feature *names* in ``meta/info.json``) or from a JSON file.

The estimates are robust: per hand and axis, the central range ``[q, Q]`` between the
``tail_quantile`` and ``1 - tail_quantile`` quantiles is widened by ``fence`` times its width (at least
``min_range``) on each side, a frame outside it on any hand and axis is left out (and counted), and the
mean and standard deviation are taken over the remaining frames. One wild frame (a hand at x = 1e6 m)
cannot move a quantile, so it is left out; clean data keeps every frame and gives the plain mean and
standard deviation. Quantile fences rather than median / MAD: positions of a hand that rests most of an
episode have a MAD of zero, which would throw away every frame where it moves, and heights of several
tasks are multi-modal. A burst of wild frames longer than the tail (a whole bad episode) is what the
second check is for: with the episodes known, the largest change of any mean or standard deviation when
one episode is removed is reported (``influence``), so a fit that hangs on one episode is flagged.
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
from pydantic import BaseModel, ConfigDict, Field

from trajbooster.core.types import HANDS, JointTrajectory, SourceEpisode

AXES = ("x", "y", "z")
class RobustFitConfig(BaseModel):
    """How fitted workspace statistics resist outliers, and when a fit is flagged (see the module docstring)."""

    model_config = ConfigDict(extra="forbid", frozen=True)
    tail_quantile: float = Field(0.01, gt=0, lt=0.5, description="quantile that bounds the central range")
    fence: float = Field(1.0, gt=0, description="frames further outside the central range than this many of "
                                                "its widths (any hand, any axis) are left out")
    min_range: float = Field(0.05, gt=0, description="floor on the central range's width, m")
    influence_limit: float = Field(
        0.02, gt=0, description="flag the fit when removing one episode moves the x mean or x std of a hand "
                                "by more than this, m")


def robust_moments(positions: np.ndarray, config: RobustFitConfig | None = None
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Mean and std of ``(T, 2, 3)`` positions over the frames inside the quantile fences.

    Returns:
        ``(mean (2, 3), std (2, 3), inlier mask (T,))``.
    """
    c = config or RobustFitConfig()
    lo, hi = np.quantile(positions, [c.tail_quantile, 1.0 - c.tail_quantile], axis=0)
    margin = c.fence * np.maximum(hi - lo, c.min_range)
    inlier = ((positions >= lo - margin) & (positions <= hi + margin)).all(axis=(1, 2))
    kept = positions[inlier]
    if kept.shape[0] < 2:
        raise ValueError(f"only {kept.shape[0]} of {positions.shape[0]} frames are inside the outlier fences")
    return kept.mean(axis=0), kept.std(axis=0), inlier


def episode_influence(positions: np.ndarray, episode_of_frame: np.ndarray,
                      inlier: np.ndarray) -> tuple[np.ndarray, int] | None:
    """Largest change of each mean and std when one episode's inlier frames are removed.

    The inlier set is kept fixed (the exact leave-one-out change of the trimmed moments, computed from
    per-episode sums in one pass instead of one refit per episode).

    Returns:
        ``((2, 3) largest |change| of mean or std, m; index of the episode that causes the largest)``,
        or None with fewer than two episodes.
    """
    ids = episode_of_frame[inlier]
    pos = positions[inlier]
    n_ep = int(ids.max()) + 1 if ids.size else 0
    if np.unique(ids).size < 2:
        return None
    cnt = np.bincount(ids, minlength=n_ep).astype(float)
    s1 = np.stack([np.bincount(ids, pos[:, h, a], minlength=n_ep) for h in range(2) for a in range(3)], 1)
    s2 = np.stack([np.bincount(ids, pos[:, h, a] ** 2, minlength=n_ep) for h in range(2) for a in range(3)], 1)
    n, t1, t2 = cnt.sum(), s1.sum(0), s2.sum(0)
    mean = t1 / n
    std = np.sqrt(np.maximum(t2 / n - mean ** 2, 0.0))
    rest = n - cnt
    ok = (cnt > 0) & (rest >= 2)
    m_loo = (t1 - s1[ok]) / rest[ok, None]
    sd_loo = np.sqrt(np.maximum((t2 - s2[ok]) / rest[ok, None] - m_loo ** 2, 0.0))
    change = np.maximum(np.abs(m_loo - mean), np.abs(sd_loo - std))      # (E_ok, 6)
    worst = np.flatnonzero(ok)[np.argmax(change.max(axis=1))]
    return change.max(axis=0).reshape(2, 3), int(worst)


@dataclass(frozen=True)
class HandStats:
    """Statistics of one domain.

    Attributes:
        mean: ``(2, 3)`` per-hand mean position (hand axis [left, right], x y z), m.
        std: ``(2, 3)`` per-hand standard deviation, m.
        frames: Number of frames the statistics were taken over (outliers excluded).
        episodes: Number of episodes.
        provenance: What data, when, which episodes, versions.
        excluded_frames: Frames left out as outliers (see the module docstring).
        influence: ``(2, 3)`` largest change of the mean or std when one episode is removed, m
            (None when unknown: fewer than two episodes, or statistics read from a file).
        influence_episode: The episode whose removal changes the statistics most (or None).
    """

    mean: np.ndarray
    std: np.ndarray
    frames: int
    episodes: int
    provenance: Mapping[str, Any] = field(default_factory=dict)
    excluded_frames: int = 0
    influence: np.ndarray | None = None
    influence_episode: str | None = None

    @classmethod
    def from_positions(cls, positions: np.ndarray, episodes: int, provenance: Mapping[str, Any],
                       robust: RobustFitConfig | None = None, episode_of_frame: np.ndarray | None = None,
                       episode_ids: list[str] | None = None) -> HandStats:
        """Robust statistics of ``(T, 2, 3)`` positions (see the module docstring).

        Args:
            positions: The frames.
            episodes: Number of episodes they come from.
            provenance: Stored with the statistics.
            robust: Outlier settings (defaults when None).
            episode_of_frame: ``(T,)`` episode index of each frame, for the leave-one-episode-out influence.
            episode_ids: Names of those episode indices.
        """
        if positions.ndim != 3 or positions.shape[1:] != (2, 3) or positions.shape[0] < 2:
            raise ValueError(f"need (T >= 2, 2, 3) positions, got {positions.shape}")
        r = robust or RobustFitConfig()
        mean, std, inlier = robust_moments(positions, r)
        infl, worst = None, None
        if episode_of_frame is not None:
            found = episode_influence(positions, np.asarray(episode_of_frame, np.int64), inlier)
            if found is not None:
                infl, k = found
                worst = episode_ids[k] if episode_ids is not None else str(k)
        prov = dict(provenance, method=f"mean/std of frames inside the {r.tail_quantile:g}-quantile fences "
                                       f"(fence {r.fence:g}, min_range {r.min_range:g} m)")
        return cls(mean, std, int(inlier.sum()), episodes, prov, int((~inlier).sum()), infl, worst)

    def to_dict(self) -> dict[str, Any]:
        """JSON form ``{hand: {axis: {mean, std}}, frames, episodes, excluded_frames, influence, provenance}``."""
        out: dict[str, Any] = {h: {a: {"mean": float(self.mean[i, j]), "std": float(self.std[i, j])}
                                   for j, a in enumerate(AXES)} for i, h in enumerate(HANDS)}
        out.update(frames=self.frames, episodes=self.episodes, excluded_frames=self.excluded_frames)
        if self.influence is not None:
            out["influence"] = {"max_change_m": {h: {a: float(self.influence[i, j]) for j, a in enumerate(AXES)}
                                                 for i, h in enumerate(HANDS)},
                                "episode": self.influence_episode}
        out["provenance"] = dict(self.provenance)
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
        infl, worst = None, None
        if isinstance(data.get("influence"), Mapping):
            try:
                ch = data["influence"]["max_change_m"]
                infl = np.array([[float(ch[h][a]) for a in AXES] for h in HANDS])
                worst = data["influence"].get("episode")
            except (KeyError, TypeError, ValueError):
                raise ValueError(f"{where}: malformed influence entry") from None
        return cls(mean, std, int(data.get("frames", 0)), int(data.get("episodes", 0)),
                   dict(data.get("provenance", {})), int(data.get("excluded_frames", 0)), infl, worst)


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


def source_stats(episodes: Iterable[SourceEpisode], max_episodes: int | None = None,
                 robust: RobustFitConfig | None = None) -> HandStats:
    """Robust statistics of the EE positions of the episodes (in their own frame).

    The positions are held in memory (48 bytes per frame: a million frames take 48 MB); fit on a
    seeded sample of episodes (the source's ``episodes_per_task``) for larger datasets.

    Args:
        episodes: Source episodes.
        max_episodes: Stop after this many (None: all).
        robust: Outlier settings (defaults when None).
    """
    chunks, owners, ids, frames = [], [], [], set()
    for ep in episodes:
        pos = np.asarray(ep.ee_pos, float)
        chunks.append(pos)
        owners.append(np.full(pos.shape[0], len(ids), np.int64))
        ids.append(ep.episode_id)
        frames.add(ep.frame)
        if max_episodes is not None and len(ids) >= max_episodes:
            break
    if sum(c.shape[0] for c in chunks) < 2:
        raise ValueError("no source episodes to take statistics from")
    prov = {"kind": "source_episodes", "frame": sorted(frames), "episode_ids": ids, "computed_at": now(),
            "versions": versions()}
    return HandStats.from_positions(np.concatenate(chunks), len(ids), prov, robust, np.concatenate(owners), ids)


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


def target_stats_from_dataset(root: Path, kinematics: Any, state_key: str, max_frames: int | None,
                              robust: RobustFitConfig | None = None) -> HandStats:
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
    return HandStats.from_positions(np.asarray(ee_pos, float), n_eps, prov, robust)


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
    return HandStats(stats.mean, stats.std, stats.frames, stats.episodes, prov, stats.excluded_frames,
                     stats.influence, stats.influence_episode)
