"""Start-up time of the ``trajbooster`` command: ``--help``, ``--version``, ``plugins`` and ``validate``.

Each command runs as a fresh process (the installed console script), ``--runs`` times after one warm-up run
(warm file cache); the table shows the median and the range of wall times, the median CPU time (user +
system of the process: what the command costs, whatever else the machine runs), and which heavy packages
each command imported (read from ``-X importtime`` of one extra run). The machine's 1-minute load average
is stored beside the numbers: on a shared machine wall time includes waiting for a core. Target (issue
26): ``--help`` under 1.5 s.

Usage::

    python benchmarks/cli_startup.py              # 7 runs each
    python benchmarks/cli_startup.py --runs 15

Writes ``benchmarks/results/cli_startup.json``.
"""

from __future__ import annotations

import argparse
import os
import resource
import statistics
import subprocess
import sys
import time
from pathlib import Path

from _results import write_json

ROOT = Path(__file__).resolve().parents[1]
RESULTS = Path(__file__).parent / "results" / "cli_startup.json"
EXE = Path(sys.executable).with_name("trajbooster")
COMMANDS = {
    "--help": ["--help"],
    "--version": ["--version"],
    "plugins": ["plugins"],
    "validate default.yaml": ["validate", str(ROOT / "configs" / "default.yaml")],
}
HEAVY = ("torch", "torchvision", "lerobot", "mujoco", "pinocchio", "numpy", "pydantic")
TARGET_HELP_S = 1.5


def run_once(args: list[str], env: dict[str, str]) -> tuple[float, float]:
    """Wall and CPU seconds (user + system, from the children's resource usage) of one run."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    proc = subprocess.run([str(EXE), *args], env=env, cwd=ROOT, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if proc.returncode != 0:
        raise SystemExit(f"trajbooster {' '.join(args)} failed ({proc.returncode}): {proc.stderr[-2000:]}")
    return wall, (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def imported(args: list[str], env: dict[str, str]) -> list[str]:
    """Top-level heavy packages the command imports (``-X importtime`` names every module imported)."""
    proc = subprocess.run([sys.executable, "-X", "importtime", str(EXE), *args], env=env, cwd=ROOT,
                          capture_output=True, text=True)
    names = {line.rsplit("|", 1)[-1].strip() for line in proc.stderr.splitlines() if line.startswith("import time:")}
    return [h for h in HEAVY if h in names]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=7, help="timed runs per command (after one warm-up)")
    args = ap.parse_args()
    env = {**os.environ, "HF_HUB_OFFLINE": "1", "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")}
    rows = {}
    for label, cmd in COMMANDS.items():
        run_once(cmd, env)  # warm-up: file cache, bytecode
        timed = [run_once(cmd, env) for _ in range(args.runs)]
        walls = [w for w, _ in timed]
        rows[label] = {"median_s": statistics.median(walls), "min_s": min(walls), "max_s": max(walls),
                       "cpu_median_s": statistics.median(c for _, c in timed), "runs": args.runs,
                       "imports": imported(cmd, env)}
    print(f"{'command':24s} {'median s':>9s} {'min s':>7s} {'max s':>7s} {'cpu s':>7s}  heavy imports")
    for label, r in rows.items():
        print(f"{label:24s} {r['median_s']:9.2f} {r['min_s']:7.2f} {r['max_s']:7.2f} {r['cpu_median_s']:7.2f}  "
              f"{', '.join(r['imports']) or '-'}")
    help_s = rows["--help"]["median_s"]
    verdict = "met" if help_s < TARGET_HELP_S else "NOT met"
    print(f"--help median {help_s:.2f} s against the {TARGET_HELP_S} s target: {verdict}")
    write_json({"commands": rows, "target_help_s": TARGET_HELP_S, "help_target_met": help_s < TARGET_HELP_S,
                "load_average_1min": os.getloadavg()[0], "cpu_count": os.cpu_count(), "python": sys.version.split()[0]},
               RESULTS)


if __name__ == "__main__":
    main()
