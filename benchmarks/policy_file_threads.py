"""Retarget stage of the bundled sample with an ONNX ``policy_file`` worker: one inference thread vs onnxruntime's
default (one per core).

The worker is a HOMIE-layout network built here (456 -> 512 -> 256 -> 128 -> 12, ELU, the size of common
rsl_rl actors; random weights). Random weights do not stand, and a fallen robot ends its episode after about
one second, which would leave almost nothing to time; so the pelvis is welded (``sim.model.fixed_base``) and
every episode runs to its end with the worker, arm IK and physics doing their full per-step work. Each setting
runs ``--repeats`` times, alternating, as ``trajbooster run configs/default.yaml --stage retarget`` in its own
process; ``retarget_s_*`` is the pipeline's own retarget stage time (median), ``ratio_default_over_1`` how much
slower the default is, ``identical`` whether both settings wrote the same retargeted episodes.

Usage::

    .venv/bin/python benchmarks/policy_file_threads.py            # 2 repeats each
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
from _results import emit  # benchmarks/ is on sys.path when a benchmark runs as a script

REPO = Path(__file__).resolve().parents[1]
RESULTS = Path(__file__).parent / "results" / "policy_file_threads.json"
EXE = str(Path(sys.executable).with_name("trajbooster"))


def build_worker(path: Path) -> Path:
    """The HOMIE-layout ONNX file (input "input" [B, 456], output "output" [B, 12])."""
    import torch

    torch.manual_seed(0)
    net = torch.nn.Sequential(torch.nn.Linear(456, 512), torch.nn.ELU(), torch.nn.Linear(512, 256), torch.nn.ELU(),
                              torch.nn.Linear(256, 128), torch.nn.ELU(), torch.nn.Linear(128, 12)).eval()
    torch.onnx.export(net, (torch.zeros(1, 456),), str(path), input_names=["input"], output_names=["output"],
                      dynamic_axes={"input": {0: "batch"}, "output": {0: "batch"}}, dynamo=False)
    return path


def run(onnx: Path, threads: int, out: Path) -> tuple[float, dict]:
    """One retarget stage; returns its seconds and the run's episode counts and throughput."""
    worker = f"{{type: policy_file, path: {onnx}, threads: {threads}}}"
    cmd = [EXE, "run", str(REPO / "configs" / "default.yaml"), "--stage", "retarget", "--force",
           "--set", f"output_dir={out}", "--set", f"retarget.worker={worker}",
           "--set", "retarget.sim={model: {fixed_base: true}}"]
    env = {**os.environ, "HF_HUB_OFFLINE": "1", "MUJOCO_GL": "egl"}
    res = subprocess.run(cmd, cwd=REPO, env=env, capture_output=True, text=True)
    if res.returncode:
        raise RuntimeError(res.stderr[-3000:])
    summary = json.loads((out / "summary.json").read_text())
    return float(summary["stage_seconds"]["retarget"]), {"episodes": summary["episodes"],
                                                         "throughput": summary.get("throughput")}


def same_episodes(a: Path, b: Path) -> bool:
    """Both runs wrote the same retargeted arrays."""
    fa, fb = sorted((a / "retargeted").glob("*.npz")), sorted((b / "retargeted").glob("*.npz"))
    if [f.name for f in fa] != [f.name for f in fb] or not fa:
        return False
    for x, y in zip(fa, fb, strict=True):
        with np.load(x, allow_pickle=False) as p, np.load(y, allow_pickle=False) as q:
            for k in p.files:
                if p[k].dtype.kind in "fiub" and not np.array_equal(p[k], q[k]):
                    return False
    return True


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--repeats", type=int, default=2)
    parser.add_argument("--out", type=Path, default=RESULTS)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        onnx = build_worker(tmp / "homie_layout.onnx")
        times: dict[int, list[float]] = {1: [], 0: []}
        for r in range(args.repeats):
            for t in (1, 0):
                seconds, work = run(onnx, t, tmp / f"run_{t}")
                times[t].append(seconds)
                print(f"repeat {r}: threads {t or 'default'}: {times[t][-1]:.1f} s", flush=True)
        identical = same_episodes(tmp / "run_1", tmp / "run_0")
        episodes = len(list((tmp / "run_1" / "retargeted").glob("*.npz")))
    one, default = float(np.median(times[1])), float(np.median(times[0]))
    emit({"cores": os.cpu_count(), "retarget_s_threads_1": one, "retarget_s_threads_default": default,
          "ratio_default_over_1": default / one, "retarget_s_all_threads_1": times[1],
          "retarget_s_all_threads_default": times[0], "identical": identical, "episodes": episodes, "work": work,
          "worker": "HOMIE-layout ONNX 456-512-256-128-12, random weights, pelvis welded"}, args.out)


if __name__ == "__main__":
    main()
