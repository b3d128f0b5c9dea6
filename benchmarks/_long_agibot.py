"""Long Agibot-World episodes made from the bundled sample, for benchmarks that need enough work to matter.

``write_long_root(out, n, duration_s)`` writes an Agibot-World root (``task_info/`` and ``proprio_stats/``,
no videos: read it with ``check_video: none``) of ``n`` episodes of ``duration_s`` seconds. Episode ``i``
replays sample episode ``i % 13`` forwards and backwards (a ping-pong, so the motion stays continuous and
inside the sample's workspace) with fresh 30 fps timestamps; every per-frame dataset follows the same frame
map, the other datasets are copied. One subtask spans the whole episode.
"""

from __future__ import annotations

import json
from collections import defaultdict
from pathlib import Path

import h5py
import numpy as np

FPS = 30.0


def sample_root() -> Path:
    """The bundled sample's folder."""
    import trajbooster_agibot

    return Path(trajbooster_agibot.__file__).parent / "sample_data"


def ping_pong(n: int, m: int) -> np.ndarray:
    """``m`` frame indices into ``n`` frames: 0 .. n-1 .. 0 .. n-1 ..., each end frame once per turn."""
    if n == 1:
        return np.zeros(m, dtype=np.int64)
    k = np.arange(m) % (2 * (n - 1))
    return np.where(k < n, k, 2 * (n - 1) - k)


def _copy_episode(src: Path, dst: Path, m: int, t0_ns: int) -> None:
    with h5py.File(src, "r") as f, h5py.File(dst, "w") as g:
        n = f["timestamp"].shape[0]
        idx = ping_pong(n, m)
        names: list[str] = []
        f.visititems(lambda name, obj: names.append(name) if isinstance(obj, h5py.Dataset) else None)
        index = {name.rsplit("/", 1)[0]: f[name][()] for name in names if name.endswith("/index")}
        for name in names:
            data = f[name][()]
            own = index.get(name.rsplit("/", 1)[0])
            if name == "timestamp":
                data = t0_ns + np.round(np.arange(m) / FPS * 1e9).astype(np.int64)
            elif name.endswith("/index"):   # the new frames whose source frame the group recorded
                data = np.flatnonzero(np.isin(idx, data)).astype(data.dtype)
            elif own is not None and own.size and data.ndim and data.shape[0] == own.size:
                data = data[np.searchsorted(own, idx[np.isin(idx, own)])]   # one row per recorded frame
            elif data.ndim and data.shape[0] == n:
                data = data[idx]
            g.create_dataset(name, data=data)


def write_long_root(out: Path, n: int = 64, duration_s: float = 30.0) -> list[str]:
    """Write ``n`` episodes of ``duration_s`` under ``out``; returns their ids (``<task>-<episode>``)."""
    sample = sample_root()
    infos = {p.stem.removeprefix("task_"): json.loads(p.read_text()) for p in sorted((sample / "task_info").glob("*.json"))}
    eps = [(task, e) for task, entries in infos.items() for e in entries]
    m = int(round(duration_s * FPS))
    task_info: dict[str, list] = defaultdict(list)
    ids = []
    for i in range(n):
        task, entry = eps[i % len(eps)]
        new_id = int(f"{task}9{i:04d}")
        src = sample / "proprio_stats" / task / str(entry["episode_id"]) / "proprio_stats.h5"
        dst = out / "proprio_stats" / task / str(new_id) / "proprio_stats.h5"
        dst.parent.mkdir(parents=True, exist_ok=True)
        _copy_episode(src, dst, m, 1_735_689_600_000_000_000 + i * 3_600_000_000_000)
        first = entry["label_info"]["action_config"][0]
        task_info[task].append({**entry, "episode_id": new_id, "label_info": {"action_config": [
            {**first, "start_frame": 0, "end_frame": m}]}})
        ids.append(f"{task}-{new_id}")
    (out / "task_info").mkdir(parents=True, exist_ok=True)
    for task, entries in task_info.items():
        (out / "task_info" / f"task_{task}.json").write_text(json.dumps(entries, indent=1))
    return ids
