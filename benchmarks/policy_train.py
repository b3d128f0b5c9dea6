"""Training speed of the gr00t_flow policy (tiny preset): each change on its own, idle and beside a CPU hog.

Every row trains the same job (the demo's post-train settings by default: the shipped G1 demonstrations,
64 x 64 images, batch 16) in a fresh process, once on an otherwise idle machine and once beside a second
CPU-bound process (a pure-Python busy loop, started just before and killed just after), back to back. Rows
add one change at a time:

* ``old code``: the plugin as it was before these changes (``--old-rev``, exported with ``git archive`` and
  put first on ``PYTHONPATH``): per-sample augmentation, decoding video on every visit, for-loop AdamW;
* ``batched``: this code with the old settings (``cache: false``, ``optimizer: for_loop``, OpenMP's default
  wait policy): one augmentation call per batch;
* ``+ cache``, ``+ fused``, ``+ passive`` (= the defaults), then ``defaults + 1 worker`` and ``defaults,
  1 thread`` as alternatives.

``samples_per_s`` is the trainer's own rate over its optimiser steps; ``e2e_samples_per_s`` also counts
the data set-up (the cache fill); ``cpu_ms_per_sample`` is the process CPU time per sample (threads that
spin burn it without doing work); ``contended_over_idle`` is the issue's ratio (target >= 0.4). The
machine may be shared: compare rows of one run only.

Usage::

    .venv/bin/python benchmarks/policy_train.py                 # all rows, about 10 minutes on 2 cores
    .venv/bin/python benchmarks/policy_train.py --steps 100 --rows defaults "old code"

Writes ``benchmarks/results/policy_train.json``.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from _results import write_json  # benchmarks/ is on sys.path when a benchmark runs as a script

REPO = Path(__file__).resolve().parents[1]
RESULTS = Path(__file__).parent / "results" / "policy_train.json"
DEMOS = REPO / "plugins/unitree_g1_target/trajbooster_g1/demos/data/g1_sim_demos"
OLD = {"cache": False, "optimizer": "for_loop", "wait": "default"}
ROWS = {  # name -> (old code?, settings); settings not known to the old code are left out for it
    "old code": (True, {"wait": "default"}),
    "batched": (False, OLD),
    "+ cache": (False, {**OLD, "cache": True}),
    "+ fused": (False, {**OLD, "cache": True, "optimizer": "fused"}),
    "+ passive (defaults)": (False, {}),
    "defaults + 1 worker": (False, {"num_workers": 1}),
    "defaults, 1 thread": (False, {"threads": 1}),
}


def worker(spec: dict) -> None:
    """One training run in this process; prints one JSON line."""
    if spec["wait"] == "default":  # torch (OpenMP) loads before trajbooster can set its default
        os.environ.pop("OMP_WAIT_POLICY", None)
        import torch  # noqa: F401
    else:
        os.environ["OMP_WAIT_POLICY"] = spec["wait"]
    os.environ.setdefault("HF_HUB_OFFLINE", "1")
    from trajbooster.core.plugins import get_registry

    stage = {"steps": spec["steps"], "batch_size": spec["batch"], "lr": 5e-4, "log_every": 10,
             "episodes": spec["episodes"], **spec["stage"]}
    cfg = {"type": "gr00t_flow", "preset": "tiny", "device": "cpu", "image_size": spec["image"], "ppt": stage,
           **spec["policy"]}
    pol = get_registry().create("policy", cfg)
    t = time.perf_counter()
    rep = pol.train(Path(spec["dataset"]), stage="ppt", output_dir=Path(spec["out"]))
    wall = time.perf_counter() - t
    m = rep.metrics
    samples = spec["steps"] * spec["batch"]
    print(json.dumps({"samples_per_s": m["samples_per_s"], "train_seconds": m["seconds"],
                      "data_setup_seconds": m.get("data_setup_seconds", 0.0), "stage_wall_seconds": wall,
                      "e2e_samples_per_s": samples / (m["seconds"] + m.get("data_setup_seconds", 0.0)),
                      "cpu_ms_per_sample": 1e3 * m["cpu_seconds"] / samples if "cpu_seconds" in m else None,
                      "final_loss": rep.final_loss, "steps": rep.steps}))


def export_old(rev: str, dest: Path) -> Path | None:
    """The gr00t plugin package at ``rev`` (``git archive``), or None when git does not know ``rev``."""
    res = subprocess.run(["git", "-C", str(REPO), "archive", rev, "plugins/gr00t_policy/trajbooster_gr00t"],
                         capture_output=True)
    if res.returncode:
        print(f"old code at {rev!r} not available: {res.stderr.decode().strip()}")
        return None
    dest.mkdir(parents=True, exist_ok=True)
    subprocess.run(["tar", "-x", "-C", str(dest)], input=res.stdout, check=True)
    return dest / "plugins" / "gr00t_policy"


def run_row(old: bool, settings: dict, args, old_path: Path | None, out: Path, hog: bool) -> dict:
    stage = {k: settings[k] for k in ("cache", "optimizer", "num_workers") if k in settings}
    policy = {k: settings[k] for k in ("threads",) if k in settings}
    spec = {"wait": settings.get("wait", "PASSIVE"), "steps": args.steps, "batch": args.batch,
            "image": list(args.image), "episodes": args.episodes, "dataset": str(args.dataset), "out": str(out),
            "stage": stage, "policy": policy}
    env = {k: v for k, v in os.environ.items() if k not in ("OMP_WAIT_POLICY", "OMP_NUM_THREADS")}
    if old:
        env["PYTHONPATH"] = os.pathsep.join([str(old_path), env.get("PYTHONPATH", "")]).rstrip(os.pathsep)
    cmd = [sys.executable, __file__, "--worker", json.dumps(spec)]
    busy = subprocess.Popen([sys.executable, "-c", "while True: pass"]) if hog else None
    try:
        res = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=args.timeout)
    except subprocess.TimeoutExpired:
        return {"error": f"timed out after {args.timeout} s"}
    finally:
        if busy is not None:
            busy.kill()
            busy.wait()
    if res.returncode:
        return {"error": res.stderr.strip().splitlines()[-1] if res.stderr.strip() else f"exit {res.returncode}"}
    return json.loads(res.stdout.strip().splitlines()[-1])


def main() -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--worker", default=None, help=argparse.SUPPRESS)
    ap.add_argument("--dataset", type=Path, default=DEMOS, help="LeRobot v3 dataset (default: the shipped demos)")
    ap.add_argument("--episodes", type=int, nargs="*", default=[0, 1, 3, 4, 6, 7, 9, 10],
                    help="training episodes (default: the demo's post-train episodes)")
    ap.add_argument("--steps", type=int, default=60)
    ap.add_argument("--batch", type=int, default=16)
    ap.add_argument("--image", type=int, nargs=2, default=(64, 64), help="backbone image size (H, W)")
    ap.add_argument("--rows", nargs="*", default=list(ROWS), help=f"rows to run, of: {', '.join(ROWS)}")
    ap.add_argument("--old-rev", default="8f4d6af", help="git revision of the 'old code' row (before these changes)")
    ap.add_argument("--timeout", type=float, default=900.0, help="seconds per run before it is recorded as failed")
    ap.add_argument("--out", type=Path, default=RESULTS)
    args = ap.parse_args()
    if args.worker:
        worker(json.loads(args.worker))
        return {}
    unknown = [r for r in args.rows if r not in ROWS]
    if unknown:
        ap.error(f"unknown rows {unknown}; rows: {', '.join(ROWS)}")
    work = Path(tempfile.mkdtemp(prefix="gr00t_speed_"))
    old_path = export_old(args.old_rev, work / "old") if any(ROWS[r][0] for r in args.rows) else None
    rows = []
    for name in args.rows:
        old, settings = ROWS[name]
        if old and old_path is None:
            continue
        row = {"row": name, "settings": settings}
        for cond, hog in (("idle", False), ("contended", True)):
            r = run_row(old, settings, args, old_path, work / f"{len(rows)}_{cond}", hog)
            row[cond] = r
            print(f"  {name:24s} {cond:9s} " + (f"{r['samples_per_s']:7.1f} samples/s" if "error" not in r
                                                  else r["error"]), flush=True)
        if "error" not in row["idle"] and "error" not in row["contended"]:
            row["contended_over_idle"] = row["contended"]["samples_per_s"] / row["idle"]["samples_per_s"]
        rows.append(row)
    base = next((r for r in rows if "error" not in r.get("idle", {"error": 1})), None)
    print(f"\n{'row':24s} {'idle s/s':>9s} {'e2e s/s':>8s} {'cpu ms/s':>9s} {'contended':>10s} {'ratio':>6s} "
          f"{'x old idle':>10s}")
    for r in rows:
        i, c = r["idle"], r["contended"]
        if "error" in i or "error" in c:
            print(f"{r['row']:24s} failed: {i.get('error') or c.get('error')}")
            continue
        cpu = f"{i['cpu_ms_per_sample']:9.1f}" if i["cpu_ms_per_sample"] is not None else f"{'-':>9s}"
        print(f"{r['row']:24s} {i['samples_per_s']:9.1f} {i['e2e_samples_per_s']:8.1f} {cpu} "
              f"{c['samples_per_s']:10.1f} {r['contended_over_idle']:6.2f} "
              f"{i['samples_per_s'] / base['idle']['samples_per_s']:10.2f}")
    load = os.getloadavg()
    res = {"rows": rows, "steps": args.steps, "batch": args.batch, "image": list(args.image),
           "dataset": str(args.dataset.relative_to(REPO) if args.dataset.is_relative_to(REPO) else args.dataset),
           "episodes": args.episodes, "old_rev": args.old_rev, "cores": len(os.sched_getaffinity(0)),
           "load_average_at_end": list(load), "hog": "one pure-Python busy loop (python -c 'while True: pass')"}
    write_json(res, args.out)
    return res


if __name__ == "__main__":
    main()
