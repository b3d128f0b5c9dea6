"""Retargeting on Ray: wall time with 1 and 2 workers (and the local backend) on the same episodes.

    .venv/bin/python benchmarks/ray_scaling.py [--config configs/default.yaml] [--episodes 8]

Writes benchmarks/results/ray_scaling.json: ``speedup_2_workers`` (1-worker time / 2-worker time), the
wall times, and frames per second for each setting. Each setting runs in a fresh run directory and
includes Ray's start-up, as a user would experience it.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

from _results import write_json

os.environ.setdefault("HF_HUB_OFFLINE", "1")
os.environ.setdefault("MUJOCO_GL", "egl")

from trajbooster.core.config import load_run_config  # noqa: E402
from trajbooster.core.pipeline import Pipeline  # noqa: E402
from trajbooster.core.plugins import get_registry  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


def run(config: Path, episodes: int, backend: str, workers: int, workdir: Path, num_envs: int) -> dict:
    out = workdir / f"{backend}-{workers}"
    cfg = load_run_config(config, get_registry(), {
        "output_dir": str(out), "execution.backend": backend, "execution.num_workers": workers,
        "execution.max_episodes": episodes, "retarget.num_envs": num_envs})
    pipe = Pipeline(cfg, get_registry())
    t0 = time.perf_counter()
    summary = pipe.run(["retarget"])
    wall = time.perf_counter() - t0
    frames = summary["throughput"]["frames"]
    return {"backend": backend, "workers": workers, "wall_s": wall, "frames": frames,
            "frames_per_s": frames / wall, "ok": summary["episodes"]["ok"]}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--config", type=Path, default=ROOT / "configs" / "default.yaml")
    ap.add_argument("--episodes", type=int, default=13, help="episodes of the config's source (13: the sample)")
    ap.add_argument("--num-envs", type=int, default=4, help="parallel environments per retarget call")
    ap.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "results" / "ray_scaling.json")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory(prefix="tb-ray-") as tmp:
        rows = [run(args.config, args.episodes, backend, w, Path(tmp), args.num_envs)
                for backend, w in (("local", 1), ("ray", 1), ("ray", 2))]
    ray1, ray2 = rows[1], rows[2]
    result = {"speedup_2_workers": ray1["wall_s"] / ray2["wall_s"], "local_wall_s": rows[0]["wall_s"],
              "ray_1_wall_s": ray1["wall_s"], "ray_2_wall_s": ray2["wall_s"], "episodes": args.episodes, "num_envs": args.num_envs,
              "cpus": os.cpu_count(), "runs": rows}
    print(f"{'backend':8} {'workers':>7} {'wall s':>8} {'frames':>7} {'frames/s':>9} {'ok':>3}")
    for r in rows:
        print(f"{r['backend']:8} {r['workers']:7d} {r['wall_s']:8.2f} {r['frames']:7d} {r['frames_per_s']:9.1f} {r['ok']:3d}")
    print(f"speedup with 2 workers: {result['speedup_2_workers']:.2f}x")
    write_json(result, args.out)


if __name__ == "__main__":
    main()
