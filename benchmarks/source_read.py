"""Benchmark of the ``agibot`` source reader over the bundled sample (or any Agibot-World root).

Measures, in one run (the machine is noisy, so ratios are against baselines timed alongside):

* ``episodes_per_s`` / ``frames_per_s_proprio``: ``AgibotSource.load`` of every episode (HDF5 read,
  all checks, task_info, video header probe), against a bare ``h5py`` read of the same datasets (and
  the same load without the video probe);
* ``frames_per_s_video``: decoding the head video of every episode to RGB through the episode's camera
  stream, against a bare PyAV decode loop;
* ``*_archived``: the same load and decode with the root re-packed as ``.tar`` archives (one per layout
  folder and task, read in place), against the extracted root.

Usage: ``python benchmarks/source_read.py [--root DIR] [--repeats N]``; writes
``benchmarks/results/source_read.json``.
"""

from __future__ import annotations

import argparse
import tarfile
import tempfile
import time
from pathlib import Path

import av
import h5py
from _results import write_json
from rich.console import Console
from rich.table import Table

from trajbooster_agibot.config import AgibotSourceConfig
from trajbooster_agibot.layout import proprio_path, video_path
from trajbooster_agibot.source import AgibotSource

RESULTS = Path(__file__).parent / "results" / "source_read.json"


def _best(fn, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return min(times)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--root", type=Path, default=None, help="Agibot-World root (default: bundled sample)")
    ap.add_argument("--repeats", type=int, default=3, help="timed repetitions; the best is kept")
    ap.add_argument("--video-repeats", type=int, default=1, help="timed repetitions of the video decode")
    args = ap.parse_args()

    src = AgibotSource(AgibotSourceConfig(root=args.root))
    ids = src.episode_ids()
    pairs = [tuple(i.split("-", 1)) for i in ids]
    eps = list(src.episodes())
    frames = sum(ep.num_frames for ep in eps)

    def load_all() -> None:
        for i in ids:
            src.load(i)

    def raw_h5() -> None:
        for t, e in pairs:
            with h5py.File(proprio_path(src.root, t, e), "r") as f:
                f.visititems(lambda k, v: v[()] if isinstance(v, h5py.Dataset) else None)

    def decode_all() -> None:
        for ep in eps:
            for _ in ep.cameras["head"].iter_frames():
                pass

    def raw_av() -> None:
        for t, e in pairs:
            with av.open(str(video_path(src.root, t, e, "head_color"))) as c:
                for fr in c.decode(c.streams.video[0]):
                    fr.to_ndarray(format="rgb24")

    noprobe = AgibotSource(AgibotSourceConfig(root=args.root, check_video="none"))

    def load_no_probe() -> None:
        for i in ids:
            noprobe.load(i)

    tmp = tempfile.TemporaryDirectory()
    packed = Path(tmp.name)
    for part in ("task_info", "proprio_stats", "observations", "parameters"):
        folder = src.root / part
        if not folder.is_dir():
            continue
        (packed / part).mkdir()
        with tarfile.open(packed / part / "all.tar", "w") as tf:
            tf.add(folder, arcname=part)
    archived = AgibotSource(AgibotSourceConfig(root=packed))
    arch_eps = [archived.load(i) for i in ids]

    def load_archived() -> None:
        for i in ids:
            archived.load(i)

    def decode_archived() -> None:
        for ep in arch_eps:
            for _ in ep.cameras["head"].iter_frames():
                pass

    load_all()  # warm file caches
    t_load = _best(load_all, args.repeats)
    t_noprobe = _best(load_no_probe, args.repeats)
    t_h5 = _best(raw_h5, args.repeats)
    t_video = _best(decode_all, args.video_repeats)
    t_av = _best(raw_av, args.video_repeats)
    t_load_arch = _best(load_archived, args.repeats)
    t_video_arch = _best(decode_archived, args.video_repeats)
    tmp.cleanup()
    res = {
        "episodes": len(ids), "frames": frames,
        "episodes_per_s": len(ids) / t_load,
        "frames_per_s_proprio": frames / t_load,
        "episodes_per_s_without_video_probe": len(ids) / t_noprobe,
        "frames_per_s_proprio_raw_h5py": frames / t_h5,
        "proprio_ratio_vs_raw_h5py": t_h5 / t_load,
        "frames_per_s_video": frames / t_video,
        "frames_per_s_video_raw_pyav": frames / t_av,
        "video_ratio_vs_raw_pyav": t_av / t_video,
        "episodes_per_s_archived": len(ids) / t_load_arch,
        "load_ratio_archived_vs_extracted": t_load / t_load_arch,
        "frames_per_s_video_archived": frames / t_video_arch,
        "video_ratio_archived_vs_extracted": t_video / t_video_arch,
        "repeats": args.repeats,
        "root": str(src.root),
    }
    table = Table(title=f"agibot source read: {len(ids)} episodes, {frames} frames")
    for col in ("metric", "value", "baseline", "ratio"):
        table.add_column(col, justify="right")
    table.add_row("episodes/s (load)", f"{res['episodes_per_s']:.1f}",
                  f"{res['episodes_per_s_without_video_probe']:.1f} (no video probe)", "")
    table.add_row("frames/s proprio", f"{res['frames_per_s_proprio']:.0f}", f"{res['frames_per_s_proprio_raw_h5py']:.0f} (raw h5py)",
                  f"{res['proprio_ratio_vs_raw_h5py']:.2f}")
    table.add_row("frames/s head video", f"{res['frames_per_s_video']:.0f}", f"{res['frames_per_s_video_raw_pyav']:.0f} (raw PyAV)",
                  f"{res['video_ratio_vs_raw_pyav']:.2f}")
    table.add_row("episodes/s (load) from .tar", f"{res['episodes_per_s_archived']:.1f}",
                  f"{res['episodes_per_s']:.1f} (extracted)", f"{res['load_ratio_archived_vs_extracted']:.2f}")
    table.add_row("frames/s head video from .tar", f"{res['frames_per_s_video_archived']:.0f}",
                  f"{res['frames_per_s_video']:.0f} (extracted)", f"{res['video_ratio_archived_vs_extracted']:.2f}")
    Console().print(table)
    write_json(res, RESULTS)


if __name__ == "__main__":
    main()
