"""Retargeting on Ray against the local backend, on the same long episodes, in one run.

    .venv/bin/python benchmarks/ray_scaling.py [--episodes 64] [--duration 30] [--sweep 8]

Rows (each in a fresh run directory, timed the same way: ``Pipeline.run(["retarget"])`` from building the
components to the last record, so the mapping fit and, for Ray, starting the workers are included):

* ``local``: in this process;
* ``ray`` 1 and 2 workers: a local Ray runtime started by the run (``ray.init``), as a user gets it;
* ``cluster`` 2 workers: a two-node Ray cluster started on this machine before the row (``ray start --head
  --num-cpus 1`` and ``ray start --address ... --num-cpus 1``), the run connecting by
  ``execution.ray_address``, as on an existing cluster;
* with ``--sweep N``: ``local`` and ``ray`` 2 workers on N episodes too, for the break-even estimate
  (each backend's wall time as fixed cost + per-episode cost through its two episode counts).

The episodes are the bundled sample's, replayed back and forth to ``--duration`` seconds
(``_long_agibot.py``). Every Ray row checks that its records (timings aside) and its retargeted arrays
equal the local run's. The load average is recorded before and after each row: the machine is shared.
Writes ``benchmarks/results/ray_scaling.json``.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from _long_agibot import write_long_root
from _results import write_json

os.environ.setdefault("HF_HUB_OFFLINE", "1")
os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np  # noqa: E402

from trajbooster.core.config import load_run_config  # noqa: E402
from trajbooster.core.pipeline import Pipeline  # noqa: E402
from trajbooster.core.plugins import get_registry  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
RAY = Path(sys.executable).with_name("ray")


def outputs(run: Path) -> tuple[dict, dict]:
    """Records without their timings, and a digest of every retargeted episode's arrays."""
    recs = {}
    for line in (run / "episodes.jsonl").read_text().splitlines():
        r = json.loads(line)
        recs[r["episode_id"]] = {k: v for k, v in r.items() if k not in ("seconds", "time")}
    digests = {}
    for f in sorted((run / "retargeted").glob("*.npz")):
        with np.load(f, allow_pickle=False) as z:
            h = hashlib.sha256()
            for k in sorted(z.files):
                h.update(k.encode() + np.ascontiguousarray(z[k]).tobytes())
        digests[f.stem] = h.hexdigest()
    return recs, digests


def run(args, source: Path, episodes: int, name: str, backend: str, workers: int, workdir: Path,
        address: str | None = None) -> dict:
    out = workdir / f"{name}-{workers}-{episodes}"
    over = {"output_dir": str(out), "source.root": str(source), "source.check_video": "none",
            "execution.backend": backend, "execution.num_workers": workers, "execution.max_episodes": episodes,
            "execution.ray_address": address, "retarget.num_envs": args.num_envs}
    cfg = load_run_config(args.config, get_registry(), over)
    pipe = Pipeline(cfg, get_registry())
    load0 = os.getloadavg()
    t0 = time.perf_counter()
    summary = pipe.run(["retarget"])
    wall = time.perf_counter() - t0
    load1 = os.getloadavg()
    frames = summary["throughput"]["frames"]
    row = {"name": name, "backend": backend, "workers": workers, "episodes": episodes, "wall_s": wall,
           "retarget_stage_s": pipe.timings.get("retarget"), "ray_init_s": pipe.timings.get("ray_init"),
           "ray_workers_wait_s": pipe.timings.get("ray_workers_wait"), "frames": frames, "frames_per_s": frames / wall,
           "ok": summary["episodes"]["ok"], "loadavg_before": list(load0), "loadavg_after": list(load1)}
    print(f"{name:8} {workers:7d} {episodes:8d} {wall:8.1f} {frames:7d} {frames / wall:9.1f} {row['ok']:4d} "
          f"{load0[0]:6.2f} {load1[0]:6.2f}", flush=True)
    return row | {"_out": out}


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("", 0))
        return s.getsockname()[1]


class TwoNodeCluster:
    """A head and a worker node of one CPU each on this machine, as ``ray start --block`` processes in their
    own process groups (stopped by those ids, not by ``ray stop``, which would stop every Ray on the machine)."""

    def __init__(self) -> None:
        from ray.util import get_node_ip_address

        self.port = free_port()
        self.address = f"{get_node_ip_address()}:{self.port}"
        common = ["--num-cpus", "1", "--num-gpus", "0", "--block", "--disable-usage-stats"]
        self.procs = [subprocess.Popen([str(RAY), "start", "--head", "--port", str(self.port), "--include-dashboard", "false", *common],
                                       start_new_session=True, stdout=subprocess.DEVNULL, stderr=subprocess.STDOUT)]
        self._wait(1)
        self.procs.append(subprocess.Popen([str(RAY), "start", "--address", self.address, *common],
                                           start_new_session=True, stdout=subprocess.DEVNULL,
                                           stderr=subprocess.STDOUT))
        self._wait(2)

    def _wait(self, nodes: int, timeout: float = 180.0) -> None:
        import ray

        t0 = time.time()
        while time.time() - t0 < timeout:
            try:
                ray.init(address=self.address, log_to_driver=False)
                alive = [n for n in ray.nodes() if n["Alive"]]
                cpus = ray.cluster_resources().get("CPU", 0)
                ray.shutdown()
                if len(alive) >= nodes and cpus >= nodes:
                    return
            except Exception:  # noqa: BLE001  (the head is not up yet)
                if ray.is_initialized():
                    ray.shutdown()
            time.sleep(2)
        raise RuntimeError(f"the local Ray cluster did not reach {nodes} nodes in {timeout:.0f} s")

    def close(self) -> None:
        for p in reversed(self.procs):
            if p.poll() is None:
                os.killpg(p.pid, signal.SIGTERM)
        for p in reversed(self.procs):
            try:
                p.wait(timeout=60)
            except subprocess.TimeoutExpired:
                os.killpg(p.pid, signal.SIGKILL)
        current = Path(tempfile.gettempdir()) / "ray" / "ray_current_cluster"   # `ray stop` would remove it
        if current.is_file() and current.read_text().strip() == self.address:
            current.unlink()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--config", type=Path, default=ROOT / "configs" / "default.yaml")
    ap.add_argument("--episodes", type=int, default=64)
    ap.add_argument("--duration", type=float, default=30.0, help="seconds per episode")
    ap.add_argument("--num-envs", type=int, default=16,
                    help="parallel environments per retarget call (16: four shards of the 64 episodes)")
    ap.add_argument("--sweep", type=int, default=8, help="also local and Ray 2 workers on this many episodes (0: no)")
    ap.add_argument("--no-cluster", action="store_true", help="skip the two-node cluster row")
    ap.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "results" / "ray_scaling.json")
    args = ap.parse_args()
    os.chdir(ROOT)   # the config's relative paths (the G1 statistics dataset) are relative to the repository
    print(f"{'row':8} {'workers':>7} {'episodes':>8} {'wall s':>8} {'frames':>7} {'frames/s':>9} {'ok':>4} "
          f"{'load0':>6} {'load1':>6}", flush=True)
    with tempfile.TemporaryDirectory(prefix="tb-ray-") as tmp:
        work = Path(tmp)
        source = work / "source"
        write_long_root(source, args.episodes, args.duration)
        # untimed: the driver's own imports and first model builds, which every row would otherwise share unevenly
        run(args, source, 1, "warmup", "local", 1, work)
        rows = [run(args, source, args.episodes, "local", "local", 1, work)]
        ref = outputs(rows[0]["_out"])
        rows += [run(args, source, args.episodes, "ray", "ray", w, work) for w in (1, 2)]
        if not args.no_cluster:
            cluster = TwoNodeCluster()
            try:
                rows.append(run(args, source, args.episodes, "cluster", "ray", 2, work, cluster.address))
            finally:
                cluster.close()
        for r in rows[1:]:
            r["same_as_local"] = outputs(r["_out"]) == ref
        sweep = []
        if args.sweep:
            sweep = [run(args, source, args.sweep, name, name, w, work) for name, w in (("local", 1), ("ray", 2))]
        for r in rows + sweep:
            r.pop("_out")
    by = {(r["name"], r["workers"]): r for r in rows}
    local, ray1, ray2 = by[("local", 1)], by[("ray", 1)], by[("ray", 2)]
    result = {
        "episodes": args.episodes, "duration_s": args.duration, "num_envs": args.num_envs, "cpus": os.cpu_count(),
        "ray_1_vs_local": local["wall_s"] / ray1["wall_s"],
        "speedup_2_workers": ray1["wall_s"] / ray2["wall_s"],
        "records_identical": all(r["same_as_local"] for r in rows[1:]),
        "local_wall_s": local["wall_s"], "ray_1_wall_s": ray1["wall_s"], "ray_2_wall_s": ray2["wall_s"],
    }
    if ("cluster", 2) in by:
        result["cluster_vs_one_node_2"] = by[("cluster", 2)]["wall_s"] / ray2["wall_s"]
    if sweep:   # wall = fixed + per_episode * episodes for each backend, through its two episode counts
        n0, n1 = args.sweep, args.episodes
        fit = {}
        for name, big, small in (("local", local, sweep[0]), ("ray_2", ray2, sweep[1])):
            per = (big["wall_s"] - small["wall_s"]) / (n1 - n0)
            fit[name] = {"fixed_s": small["wall_s"] - per * n0, "per_episode_s": per}
        gain = fit["local"]["per_episode_s"] - fit["ray_2"]["per_episode_s"]
        result["linear_fit"] = fit
        result["break_even_episodes_ray_2"] = ((fit["ray_2"]["fixed_s"] - fit["local"]["fixed_s"]) / gain
                                               if gain > 0 else None)
    result["runs"] = rows + sweep
    for k, v in result.items():
        if k != "runs":
            print(f"{k}: {v}")
    write_json(result, args.out)


if __name__ == "__main__":
    main()
