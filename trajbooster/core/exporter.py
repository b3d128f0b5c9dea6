"""Write target episodes as a LeRobot dataset of triplets <source vision, source language, target action>.

Everything format-specific goes through lerobot's own dataset API (``LeRobotDataset.create``,
``add_frame``, ``save_episode``, ``finalize``, and ``aggregate_datasets`` for shards), so the output is
exactly what LeRobot reads. Feature names come from the target's declared layouts, ``meta/modality.json``
(GR00T's schema) from their groups, ``robot_type`` from the target. With ``export.format: v2.1`` the v3
dataset is then rewritten in the layout Isaac-GR00T N1.5 reads (:mod:`.lerobot_v21`).

Crash safety: a dataset is written into ``<root>.partial`` and renamed into place only after
``finalize()``; a rename is atomic on one filesystem, so a reader sees either no dataset or a complete
one. The pipeline builds on that: episodes go into shards of a few episodes each, every
shard is atomic, and the final dataset is aggregated from the shards (again atomically). An interrupted
export therefore loses at most the shard being written and never leaves a half-written episode.
"""

from __future__ import annotations

import json
import logging
import os
import shutil
from collections.abc import Iterable, Iterator, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from trajbooster.core.config import ExportConfig
from trajbooster.core.errors import EpisodeError
from trajbooster.core.types import Group, Layout, TargetEpisode
from trajbooster.core.video import VideoError

log = logging.getLogger(__name__)
MANIFEST = "meta/trajbooster_episodes.json"
"""Sidecar file listing, per dataset episode index, the source episode id and its tracking summary."""


def image_key(suffix: str) -> str:
    """LeRobot feature key of a camera."""
    return f"observation.images.{suffix}"


def lerobot_features(state_layout: Layout, action_layout: Layout, cameras: Sequence[str],
                     image_hw: tuple[int, int], use_videos: bool,
                     extras: Mapping[str, Sequence[str]] | None = None) -> dict[str, dict[str, Any]]:
    """LeRobot ``features`` dict for the triplets.

    Args:
        state_layout: Columns of ``observation.state``.
        action_layout: Columns of ``action``.
        cameras: Feature suffixes (``observation.images.<suffix>``).
        image_hw: Stored frame size.
        use_videos: Store cameras as video (else PNG images inline).
        extras: Further float features ``observation.<key>`` and their channel names.
    """
    h, w = image_hw
    feats: dict[str, dict[str, Any]] = {
        "observation.state": {"dtype": "float32", "shape": (state_layout.dim,), "names": list(state_layout.names)},
        "action": {"dtype": "float32", "shape": (action_layout.dim,), "names": list(action_layout.names)},
    }
    for suffix in cameras:
        feats[image_key(suffix)] = {"dtype": "video" if use_videos else "image", "shape": (h, w, 3),
                                    "names": ["height", "width", "channels"]}
    for key, names in (extras or {}).items():
        feats[f"observation.{key}"] = {"dtype": "float32", "shape": (len(names),), "names": list(names)}
    return feats


def episode_extras(ep: TargetEpisode, extras: Mapping[str, Sequence[str]]) -> dict[str, np.ndarray]:
    """``{observation.<key>: (T, D) float32}`` of ``ep.extras`` for the configured ``observation_extras``; a
    ``(D,)`` extra is repeated over the episode.

    Raises:
        EpisodeError: an extra is missing, has the wrong width or length, or holds non-finite values.
    """
    out = {}
    for key, names in extras.items():
        field_ = f"extras.{key}"
        if key not in ep.extras:
            raise EpisodeError(f"export.observation_extras names {key!r}, which the episode does not carry "
                               f"(it has {sorted(ep.extras)})", episode=ep.episode_id, field=field_)
        x = np.asarray(ep.extras[key], dtype=np.float32)
        if x.ndim == 1:
            x = np.broadcast_to(x, (ep.num_frames, x.shape[0]))
        if x.shape != (ep.num_frames, len(names)):
            raise EpisodeError(f"shape {x.shape}, expected ({ep.num_frames}, {len(names)}) for channels {list(names)}",
                               episode=ep.episode_id, field=field_)
        if not np.isfinite(x).all():
            raise EpisodeError("non-finite values", episode=ep.episode_id, field=field_)
        out[f"observation.{key}"] = x
    return out


def modality_json(state_layout: Layout, action_layout: Layout, cameras: Sequence[str],
                  video_aliases: Mapping[str, str] | None = None) -> dict[str, Any]:
    """GR00T ``meta/modality.json`` (Isaac-GR00T's ``LeRobotModalityMetadata``).

    Each group of a layout becomes an entry with its column range, ``absolute``, ``rotation_type`` when
    it is one rotation, and the dtype; a group's parts get entries of their own beside it.

    Args:
        state_layout: Columns of ``observation.state``.
        action_layout: Columns of ``action``.
        cameras: Feature suffixes; each is listed under its own name.
        video_aliases: Further video names, ``{name: suffix}`` (e.g. ``{"rs_view": "ego_view"}``).
    """

    def entry(start: int, group: Group, key: str) -> dict[str, Any]:
        out: dict[str, Any] = {"start": start, "end": start + len(group.names), "absolute": group.absolute}
        if group.rotation_type is not None:
            out["rotation_type"] = group.rotation_type
        out.update({"dtype": "float32", "original_key": key})
        return out

    def groups(layout: Layout, key: str) -> dict[str, dict[str, Any]]:
        out: dict[str, dict[str, Any]] = {}
        for g in layout.groups:
            start = layout.slice(g.name).start
            for name, part, first in [(g.name, g, start)] + [(p.name, p, start + g.part_slice(p.name).start)
                                                             for p in g.parts]:
                if name in out:
                    raise ValueError(f"{key}: modality name {name!r} is used twice (group and part names must "
                                     "be unique)")
                out[name] = entry(first, part, key)
        return out

    video = {suffix: {"original_key": image_key(suffix)} for suffix in cameras}
    for name, suffix in (video_aliases or {}).items():
        if suffix in cameras:
            video.setdefault(name, {"original_key": image_key(suffix)})
    return {
        "state": groups(state_layout, "observation.state"),
        "action": groups(action_layout, "action"),
        "video": video,
        "annotation": {"human.task_description": {"original_key": "task_index"}},
    }


def resolve_config(config: ExportConfig, robot_type: str) -> ExportConfig:
    """``config`` with ``robot_type`` filled in from the target (the retarget model's) when it is None."""
    return config if config.robot_type else config.model_copy(update={"robot_type": robot_type})


def _resize(frames: np.ndarray, hw: tuple[int, int] | None) -> np.ndarray:
    if hw is None or tuple(frames.shape[1:3]) == tuple(hw):
        return frames
    from PIL import Image

    h, w = hw
    return np.stack([np.asarray(Image.fromarray(f).resize((w, h), Image.BILINEAR)) for f in frames])


def aligned_frames(ep: TargetEpisode, camera: str, hw: tuple[int, int] | None) -> Iterator[np.ndarray]:
    """Check ``camera`` of ``ep`` and return an iterator over its frames aligned to the episode by timestamp.

    Frames are decoded and resized one at a time (a whole episode's video would not fit in memory).
    The frame count is checked before the iterator is returned, so a short video is refused before
    anything is written.

    Raises:
        EpisodeError: missing camera, unreadable video, or a frame count that does not match the episode.
    """
    if camera not in ep.cameras:
        raise EpisodeError(f"no camera {camera!r}; cameras are {sorted(ep.cameras)}",
                           episode=ep.episode_id, field=f"cameras.{camera}")
    stream = ep.cameras[camera]
    try:
        n = stream.num_frames()
    except VideoError as exc:
        raise EpisodeError(str(exc), episode=ep.episode_id, file=stream.uri, field=f"cameras.{camera}") from None
    if n < ep.num_frames - 1 or n > ep.num_frames + 1:
        raise EpisodeError(f"video has {n} frames but the episode has {ep.num_frames}",
                           episode=ep.episode_id, file=stream.uri, field=f"cameras.{camera}")
    idx = np.clip(np.round((ep.timestamps - ep.timestamps[0]) * ep.fps).astype(int), 0, n - 1)

    def frames() -> Iterator[np.ndarray]:
        it = iter(stream.iter_frames())
        current, pos = None, -1
        try:
            for want in idx:
                while pos < want:
                    current, pos = next(it), pos + 1
                yield _resize(current[None], hw)[0]
        except (VideoError, StopIteration) as exc:
            raise EpisodeError(f"video ended or broke at frame {pos + 1}: {exc}", episode=ep.episode_id,
                               file=stream.uri, field=f"cameras.{camera}") from None

    return frames()


def _source_hw(ep: TargetEpisode, camera: str | None) -> tuple[int, int]:
    if camera is None:
        return (0, 0)
    stream = ep.cameras[camera]
    try:
        first = stream.read([0])
    except (VideoError, IndexError) as exc:  # a video that breaks on its first frame fails its episode only
        raise EpisodeError(f"cannot decode the first frame: {exc}", episode=ep.episode_id, file=stream.uri,
                           field=f"cameras.{camera}") from None
    return int(first.shape[1]), int(first.shape[2])


def episode_summary(ep: TargetEpisode) -> dict[str, Any]:
    """Manifest record of an exported episode."""
    return {
        "episode_id": ep.episode_id,
        "task_id": ep.task_id,
        "instruction": ep.instruction,
        "num_frames": ep.num_frames,
        "valid_fraction": float(np.mean(ep.valid)) if ep.num_frames else 0.0,
        "pos_err_mean_m": float(np.mean(ep.pos_err)) if ep.num_frames else 0.0,
        "rot_err_mean_rad": float(np.mean(ep.rot_err)) if ep.num_frames else 0.0,
    }


def _atomic_replace(partial: Path, final: Path) -> None:
    if final.exists():
        shutil.rmtree(final)
    os.replace(partial, final)


def quiet_encoders() -> None:
    """Silence FFmpeg's per-file encoder chatter and the datasets progress bars (the CLI shows progress).

    lerobot's video encoder ends with ``av.logging.restore_default_callback()``, which hands logging back
    to FFmpeg's own stderr printer; so this is called again before every encode, not once.
    """
    import av
    import datasets

    av.logging.set_level(av.logging.ERROR)
    if hasattr(av.logging, "set_libav_level"):  # FFmpeg's own printer, active after lerobot's restore
        av.logging.set_libav_level(av.logging.ERROR)
    datasets.disable_progress_bars()


def _check_robot_type(config: ExportConfig) -> None:
    if not config.robot_type:
        raise ValueError("export.robot_type is not set: give the target robot's name (e.g. unitree_g1); the "
                         "pipeline takes it from the retarget model (see resolve_config)")


def _finish(v3: Path, root: Path, config: ExportConfig, v3_root: Path | None) -> None:
    """Put the finished v3 dataset ``v3`` (a ``.partial`` folder) in place as ``config.format`` asks."""
    if config.format == "v3":
        _atomic_replace(v3, root)
        return
    from trajbooster.core.lerobot_v21 import convert_v3_to_v21

    partial = root.with_name(root.name + ".partial")
    if partial.exists():
        shutil.rmtree(partial)
    convert_v3_to_v21(v3, partial)
    if v3_root is None:
        shutil.rmtree(v3)
    else:
        Path(v3_root).parent.mkdir(parents=True, exist_ok=True)
        _atomic_replace(v3, Path(v3_root))
    _atomic_replace(partial, root)


def write_lerobot_dataset(episodes: Iterable[TargetEpisode], root: Path, config: ExportConfig,
                          on_error: Any = None, v3_root: Path | None = None) -> Path:
    """Write episodes into a new LeRobot dataset at ``root`` (atomically), in ``config.format``.

    Args:
        episodes: Target episodes sharing layouts and fps; their ``cameras`` supply the video.
        root: Dataset folder; it is replaced if it exists.
        config: Export settings (cameras, frame size, codec, format); ``robot_type`` must be set.
        on_error: Called with the :class:`EpisodeError` of an episode that cannot be written (that
            episode is left out); when None the error propagates.
        v3_root: With format v2.1, where the v3 dataset it was converted from is kept (None: deleted).

    Returns:
        ``root``.

    Raises:
        EpisodeError: as above; also when no episode could be written.
        ValueError: ``config.robot_type`` is not set.
    """
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    _check_robot_type(config)
    quiet_encoders()
    root = Path(root)
    partial = root.with_name(root.name + (".partial" if config.format == "v3" else ".v3.partial"))
    if partial.exists():
        shutil.rmtree(partial)
    root.parent.mkdir(parents=True, exist_ok=True)
    dataset = None
    manifest: list[dict[str, Any]] = []
    layouts: tuple[Layout, Layout] | None = None
    cams = dict(config.cameras)
    for ep in episodes:
        try:
            frames = {suffix: aligned_frames(ep, cam, config.image_size) for cam, suffix in cams.items()}
        except EpisodeError as exc:
            if on_error is None:
                raise
            on_error(exc)
            continue
        if dataset is None:
            try:
                hw = config.image_size or _source_hw(ep, next(iter(cams), None))
            except EpisodeError as exc:
                if on_error is None:
                    raise
                on_error(exc)
                continue
            layouts = (ep.state_layout, ep.action_layout)
            features = lerobot_features(ep.state_layout, ep.action_layout, list(cams.values()), hw, config.use_videos,
                                        config.observation_extras)
            dataset = LeRobotDataset.create(
                repo_id=config.repo_id, fps=int(round(ep.fps)), features=features, root=partial,
                robot_type=config.robot_type, use_videos=config.use_videos, vcodec=config.vcodec)
        elif (ep.state_layout, ep.action_layout) != layouts:
            exc = EpisodeError("state/action layout differs from the first exported episode", episode=ep.episode_id,
                               field="state_layout")
            if on_error is None:
                raise exc
            on_error(exc)
            continue
        try:
            extra = episode_extras(ep, config.observation_extras)
            for i in range(ep.num_frames):
                frame: dict[str, Any] = {
                    "observation.state": np.asarray(ep.state[i], dtype=np.float32),
                    "action": np.asarray(ep.action[i], dtype=np.float32),
                    "task": ep.instruction,
                    **{k: v[i] for k, v in extra.items()},
                }
                for suffix, it in frames.items():
                    frame[image_key(suffix)] = next(it)
                dataset.add_frame(frame)
        except EpisodeError as exc:  # the video broke mid-episode: drop the partial episode buffer
            dataset.clear_episode_buffer()
            if on_error is None:
                raise
            on_error(exc)
            continue
        quiet_encoders()
        dataset.save_episode()
        manifest.append(episode_summary(ep))
    if dataset is None:
        raise EpisodeError(f"no episode could be exported to {root}")
    quiet_encoders()
    dataset.finalize()
    _write_sidecars(partial, manifest, layouts, config)
    _finish(partial, root, config, v3_root)
    log.info("wrote %d episodes to %s (LeRobot %s)", len(manifest), root, config.format)
    return root


def _write_sidecars(root: Path, manifest: list[dict[str, Any]], layouts: tuple[Layout, Layout] | None,
                    config: ExportConfig) -> None:
    (root / MANIFEST).write_text(json.dumps(manifest, indent=1))
    if layouts is not None:
        modality = modality_json(*layouts, list(config.cameras.values()), config.video_aliases())
        (root / "meta/modality.json").write_text(json.dumps(modality, indent=1))
        (root / "meta/trajbooster_layouts.json").write_text(json.dumps(
            {"state": layouts[0].to_dict(), "action": layouts[1].to_dict()}, indent=1))


def read_manifest(root: Path) -> list[dict[str, Any]]:
    """Per-episode records of a dataset written by this module (empty if absent)."""
    p = Path(root) / MANIFEST
    return json.loads(p.read_text()) if p.is_file() else []


def exported_ids(shards_dir: Path) -> dict[str, str]:
    """``{episode_id: shard name}`` over the complete shards in ``shards_dir``."""
    out: dict[str, str] = {}
    if not Path(shards_dir).is_dir():
        return out
    for shard in sorted(Path(shards_dir).iterdir()):
        if shard.name.endswith(".partial") or not (shard / MANIFEST).is_file():
            continue
        for rec in read_manifest(shard):
            out[rec["episode_id"]] = shard.name
    return out


def _sort_stats_keys(path: Path) -> None:
    """Rewrite LeRobot's aggregated ``stats.json`` with its features in sorted order.

    ``aggregate_datasets`` collects the feature names in a set, so their order in the file follows
    Python's per-process string hashing: two identical runs wrote different bytes. Values are untouched
    (same JSON numbers), and LeRobot reads the file by key.
    """
    if path.is_file():
        path.write_text(json.dumps(json.loads(path.read_text()), indent=4, sort_keys=True))


def aggregate(shard_roots: Sequence[Path], root: Path, config: ExportConfig, v3_root: Path | None = None) -> Path:
    """Merge complete v3 shard datasets into one dataset at ``root`` (atomically), in ``config.format``.

    Args:
        shard_roots: LeRobot v3 datasets written by :func:`write_lerobot_dataset` with format v3.
        root: The merged dataset's folder; replaced if it exists.
        config: Export settings; ``format`` decides the merged dataset's layout.
        v3_root: With format v2.1, where the merged v3 dataset is kept (None: deleted).
    """
    from lerobot.datasets.aggregate import aggregate_datasets

    _check_robot_type(config)
    quiet_encoders()
    root = Path(root)
    partial = root.with_name(root.name + (".partial" if config.format == "v3" else ".v3.partial"))
    if partial.exists():
        shutil.rmtree(partial)
    shard_roots = [Path(s) for s in shard_roots]
    aggregate_datasets(repo_ids=[config.repo_id] * len(shard_roots), aggr_repo_id=config.repo_id,
                       roots=shard_roots, aggr_root=partial)
    _sort_stats_keys(partial / "meta" / "stats.json")
    manifest = [rec for s in shard_roots for rec in read_manifest(s)]
    layouts_file = shard_roots[0] / "meta/trajbooster_layouts.json"
    layouts = None
    if layouts_file.is_file():
        d = json.loads(layouts_file.read_text())
        layouts = (Layout.from_dict(d["state"]), Layout.from_dict(d["action"]))
    _write_sidecars(partial, manifest, layouts, config)
    _finish(partial, root, config, v3_root)
    return root
