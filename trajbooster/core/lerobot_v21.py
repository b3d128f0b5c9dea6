"""Rewrite a LeRobot v3.0 dataset in the v2.1 layout, the one Isaac-GR00T N1.5's loader reads.

v2.1 keeps one parquet file and one mp4 per episode (paths formatted with ``episode_chunk`` and
``episode_index``), ``meta/episodes.jsonl``, ``meta/tasks.jsonl`` and ``meta/episodes_stats.jsonl``; v3
packs many episodes per file and keeps its metadata in parquet. LeRobot 0.4.4 ships only the opposite
conversion (``lerobot.datasets.v30.convert_dataset_v21_to_v30``), so this one is written here.

Videos are cut without re-encoding: LeRobot builds each v3 video by stream-copying per-episode files one
after another, so every episode starts on a key frame and its packets are exactly those whose timestamps
fall in the episode's ``[from_timestamp, to_timestamp)``. Copying those packets back out, timestamps
shifted to start at 0, gives the same pixels as the v3 file (checked by the tests).

``meta/stats.json`` holds, per numeric feature, the six statistics GR00T slices per modality group
(mean, std, min, max, q01, q99, each one value per dimension) computed exactly over every frame; LeRobot's
v3 ``count`` (one value, not per dimension) and histogram quantiles are left out. Camera statistics are
carried over from v3 with the same six keys.
"""

from __future__ import annotations

import bisect
import json
import math
import shutil
from pathlib import Path
from typing import Any

import numpy as np

V21_DATA_PATH = "data/chunk-{episode_chunk:03d}/episode_{episode_index:06d}.parquet"
"""``info.json`` ``data_path`` of a v2.1 dataset."""
V21_VIDEO_PATH = "videos/chunk-{episode_chunk:03d}/{video_key}/episode_{episode_index:06d}.mp4"
"""``info.json`` ``video_path`` of a v2.1 dataset."""
GR00T_STATS = ("mean", "std", "min", "max", "q01", "q99")
"""Statistics Isaac-GR00T's loader reads for every ``stats.json`` entry and slices per group."""
_V3_ONLY_META = {"info.json", "stats.json", "tasks.parquet"}


def _tolist(value: Any) -> Any:
    """Plain lists from the (possibly nested object) arrays pandas returns for list columns."""
    if isinstance(value, np.ndarray):
        if value.dtype == object:
            return [_tolist(v) for v in value]
        return value.tolist()
    if isinstance(value, (list, tuple)):
        return [_tolist(v) for v in value]
    if isinstance(value, np.generic):
        return value.item()
    return value


def _episodes(src: Path) -> Any:
    import pandas as pd

    files = sorted((src / "meta" / "episodes").glob("chunk-*/file-*.parquet"))
    if not files:
        raise ValueError(f"{src}: no meta/episodes/chunk-*/file-*.parquet (not a LeRobot v3.0 dataset)")
    return pd.concat([pd.read_parquet(f) for f in files]).sort_values("episode_index").reset_index(drop=True)


def _write_jsonl(path: Path, rows: list[dict[str, Any]]) -> None:
    path.write_text("".join(json.dumps(r) + "\n" for r in rows))


def _split_data(src: Path, dst: Path, info: dict[str, Any], episodes: Any) -> list[Any]:
    """One parquet file per episode; returns the tables (for the statistics)."""
    import pyarrow.compute as pc
    import pyarrow.parquet as pq

    tables = []
    for (chunk, file), eps in episodes.groupby(["data/chunk_index", "data/file_index"]):
        path = src / info["data_path"].format(chunk_index=int(chunk), file_index=int(file))
        table = pq.read_table(path)
        for ep in eps.itertuples():
            i = int(ep.episode_index)
            part = table.filter(pc.equal(table["episode_index"], i))
            if part.num_rows != int(ep.length):
                raise ValueError(f"{path}: episode {i} has {part.num_rows} rows, its metadata says {ep.length}")
            out = dst / V21_DATA_PATH.format(episode_chunk=i // info["chunks_size"], episode_index=i)
            out.parent.mkdir(parents=True, exist_ok=True)
            pq.write_table(part, out)
            tables.append(part)
    return tables


def _cut_video(path: Path, cuts: list[tuple[int, float, float, int, Path]], fps: float) -> None:
    """Copy each episode's packets of the v3 video ``path`` into its own mp4 (no re-encoding).

    Args:
        path: The v3 video file.
        cuts: ``(episode_index, from_timestamp, to_timestamp, length, output path)`` in time order.
        fps: Frame rate (half a frame is the timestamp tolerance).
    """
    import av

    half = 0.5 / fps
    starts = [c[1] for c in cuts]
    with av.open(str(path)) as src:
        stream = src.streams.video[0]
        tb = stream.time_base
        k, out, out_stream, offset, count = -1, None, None, 0, 0

        def close() -> None:
            nonlocal out
            if out is None:
                return
            out.close()
            out = None
            index, _, _, length, _ = cuts[k]
            if count != length:
                raise ValueError(f"{path}: episode {index} has {count} video frames, its metadata says {length}")

        try:
            for packet in src.demux(stream):
                if packet.dts is None or packet.pts is None:
                    continue
                t = float(packet.pts * tb)
                j = bisect.bisect_right(starts, t + half) - 1
                if j < 0 or t >= cuts[j][2] - half:
                    continue
                if j != k:
                    close()
                    k, count = j, 0
                    index, start, _, _, dest = cuts[k]
                    if not packet.is_keyframe:
                        raise ValueError(f"{path}: episode {index} does not start on a key frame (t={t:.3f} s); "
                                         "it cannot be cut without re-encoding")
                    dest.parent.mkdir(parents=True, exist_ok=True)
                    out = av.open(str(dest), mode="w")
                    out_stream = out.add_stream_from_template(template=stream, opaque=True)
                    out_stream.time_base = tb
                    offset = int(round(start / tb))
                packet.pts -= offset
                packet.dts -= offset
                packet.stream = out_stream
                out.mux(packet)
                count += 1
            close()
        finally:
            if out is not None:
                out.close()
    for index, _, _, _, dest in cuts:
        if not dest.is_file():
            raise ValueError(f"{path}: no video frames for episode {index}")


def _gr00t_stats(tables: list[Any], features: dict[str, Any]) -> dict[str, dict[str, list[float]]]:
    """Exact per-dimension statistics of every numeric feature over all frames."""
    import pyarrow as pa

    table = pa.concat_tables(tables)
    out: dict[str, dict[str, list[float]]] = {}
    for key, feat in features.items():
        if feat["dtype"] in ("video", "image", "string") or key not in table.column_names:
            continue
        col = table[key].combine_chunks()
        nested = pa.types.is_fixed_size_list(col.type) or pa.types.is_list(col.type) or pa.types.is_large_list(col.type)
        values = np.asarray(col.flatten() if nested else col, dtype=np.float64)
        values = values.reshape(table.num_rows, -1)
        out[key] = {"mean": values.mean(0).tolist(), "std": values.std(0).tolist(), "min": values.min(0).tolist(),
                    "max": values.max(0).tolist(), "q01": np.quantile(values, 0.01, axis=0).tolist(),
                    "q99": np.quantile(values, 0.99, axis=0).tolist()}
    return out


def convert_v3_to_v21(src: Path, dst: Path) -> Path:
    """Write the LeRobot v3.0 dataset ``src`` as a v2.1 dataset in the new folder ``dst``.

    Files other than LeRobot's own in ``src/meta`` (``modality.json``, the exporter's sidecars) are copied.

    Raises:
        ValueError: ``src`` is not v3.0, or its files disagree with its metadata (naming file and episode).
        FileExistsError: ``dst`` exists.
    """
    import pandas as pd

    src, dst = Path(src), Path(dst)
    info = json.loads((src / "meta" / "info.json").read_text())
    if info.get("codebase_version") != "v3.0":
        raise ValueError(f"{src}/meta/info.json: codebase_version is {info.get('codebase_version')!r}, not 'v3.0'")
    episodes = _episodes(src)
    tasks = pd.read_parquet(src / "meta" / "tasks.parquet")
    video_keys = [k for k, f in info["features"].items() if f["dtype"] == "video"]
    dst.mkdir(parents=True)
    (dst / "meta").mkdir()

    tables = _split_data(src, dst, info, episodes)
    fps = float(info["fps"])
    for key in video_keys:
        group = [f"videos/{key}/chunk_index", f"videos/{key}/file_index"]
        for (chunk, file), eps in episodes.groupby(group):
            path = src / info["video_path"].format(video_key=key, chunk_index=int(chunk), file_index=int(file))
            cuts = [(int(ep["episode_index"]), float(ep[f"videos/{key}/from_timestamp"]),
                     float(ep[f"videos/{key}/to_timestamp"]), int(ep["length"]),
                     dst / V21_VIDEO_PATH.format(episode_chunk=int(ep["episode_index"]) // info["chunks_size"],
                                                 video_key=key, episode_index=int(ep["episode_index"])))
                    for _, ep in eps.sort_values(f"videos/{key}/from_timestamp").iterrows()]
            _cut_video(path, cuts, fps)

    n = len(episodes)
    info21 = {k: v for k, v in info.items() if k not in ("data_files_size_in_mb", "video_files_size_in_mb")}
    info21.update({"codebase_version": "v2.1", "total_chunks": max(1, math.ceil(n / info["chunks_size"])),
                   "total_videos": n * len(video_keys), "data_path": V21_DATA_PATH,
                   "video_path": V21_VIDEO_PATH if video_keys else None})
    (dst / "meta" / "info.json").write_text(json.dumps(info21, indent=4))
    _write_jsonl(dst / "meta" / "episodes.jsonl", [
        {"episode_index": int(ep["episode_index"]), "tasks": _tolist(ep["tasks"]), "length": int(ep["length"])}
        for _, ep in episodes.iterrows()])
    _write_jsonl(dst / "meta" / "tasks.jsonl", [
        {"task_index": int(idx), "task": str(task)} for task, idx in sorted(
            zip(tasks.index, tasks["task_index"], strict=True), key=lambda r: int(r[1]))])
    stat_cols = [c for c in episodes.columns if c.startswith("stats/")]
    rows = []
    for _, ep in episodes.iterrows():
        stats: dict[str, dict[str, Any]] = {}
        for c in stat_cols:
            _, feat, name = c.split("/", 2)
            if name in ("min", "max", "mean", "std", "count"):
                stats.setdefault(feat, {})[name] = _tolist(ep[c])
        rows.append({"episode_index": int(ep["episode_index"]), "stats": stats})
    _write_jsonl(dst / "meta" / "episodes_stats.jsonl", rows)

    stats = _gr00t_stats(tables, info["features"])
    v3_stats_path = src / "meta" / "stats.json"
    v3_stats = json.loads(v3_stats_path.read_text()) if v3_stats_path.is_file() else {}
    for key in video_keys:
        if key in v3_stats and all(s in v3_stats[key] for s in GR00T_STATS):
            stats[key] = {s: v3_stats[key][s] for s in GR00T_STATS}
    (dst / "meta" / "stats.json").write_text(json.dumps(stats, indent=4, sort_keys=True))
    for f in sorted((src / "meta").iterdir()):
        if f.is_file() and f.name not in _V3_ONLY_META:
            shutil.copy2(f, dst / "meta" / f.name)
    return dst
