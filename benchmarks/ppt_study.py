"""Post-pre-training (PPT) study: with PPT vs without PPT at equal post-training steps.

Arms (gr00t_flow, tiny preset unless ``--preset``):

* ``ppt``: PPT on ``--ppt-dataset`` (retargeted triplets), then ``post_train`` from that checkpoint;
* ``no_ppt``: ``post_train`` from scratch for the same number of steps;
* ``no_ppt_long`` (with ``--long-factor K > 1``): from scratch for K times the steps (the paper's 10K baseline).

* ``ppt_only``: the PPT checkpoint itself, not post-trained (what PPT alone gives).

Post-training uses the episodes of ``--post-dataset`` (target-domain data) of every task except the
zero-shot task, minus a held-out fraction per task. Each arm is evaluated on the held-out episodes of the
seen tasks and on all post-dataset episodes of the zero-shot task (present in the PPT data, never in
post-training; the paper's "Pass the Water"): normalised action MSE (single sample and mean of samples),
DTW, and the bars from the post-training episodes only (mean, copy-current-joints, repeat-previous-action,
nearest neighbour). Every stage and arm trains in its own folder, and the optimiser steps each one actually
ran are recorded (a stage that resumed a finished state would show 0); ``--seeds N`` repeats everything
with N training seeds and reports the mean and spread per arm. This study is offline only. Closed-loop
success is measured by ``benchmarks/closed_loop.py`` in the G1 task suite, whose demonstrations carry the waist
yaw; PPT data for it must have the same channels (retarget with ``arm_ik.waist: yaw`` and ``export_waist:
true``), which the demo's triplets do not yet.

Usage::

    python benchmarks/ppt_study.py                                   # the demo run's datasets
    python benchmarks/ppt_study.py --ppt-dataset A --post-dataset B --zero-shot-task "pass the water"
    python benchmarks/ppt_study.py --synthetic                       # generated datasets (quick check)
    python benchmarks/ppt_study.py --ppt-steps 3000 --post-steps 600 --long-factor 3 --seeds 3  # longer

Writes ``benchmarks/results/ppt_study.json``.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from collections import defaultdict
from pathlib import Path

from _results import write_json

os.environ.setdefault("HF_HUB_OFFLINE", "1")
RESULTS = Path(__file__).parent / "results" / "ppt_study.json"
METRICS = ("mse", "mse_mean_of_k", "dtw", "mean_baseline_mse", "copy_state_mse", "repeat_previous_mse",
           "nearest_neighbour_mse")
DEFAULT_PPT = Path("runs/default/dataset")
DEFAULT_POST = Path("plugins/unitree_g1_target/trajbooster_g1/demos/data/g1_sim_demos")  # the simulated G1 demos
HOW_TO_MAKE = ("run `make demo` (i.e. `trajbooster run configs/default.yaml`), which writes the retargeted "
               "triplets and the target-domain dataset under runs/default/; or pass --ppt-dataset/--post-dataset; "
               "or use --synthetic for generated data")


def episode_tasks(root: Path) -> dict[int, str]:
    """Episode index -> its (first) task string, from the dataset's episode metadata."""
    from lerobot.datasets.lerobot_dataset import LeRobotDatasetMetadata

    meta = LeRobotDatasetMetadata(root.name, root=root)
    return {int(i): str(t[0]) for i, t in zip(meta.episodes["episode_index"], meta.episodes["tasks"], strict=True)}


def split(tasks: dict[int, str], zero_shot: str, heldout: float) -> tuple[list[int], list[int], list[int]]:
    """(post-train episodes, held-out episodes of seen tasks, zero-shot episodes)."""
    by_task = defaultdict(list)
    for ep, t in sorted(tasks.items()):
        by_task[t].append(ep)
    train, test = [], []
    for t, eps in sorted(by_task.items()):
        if t == zero_shot:
            continue
        n = max(1, int(round(len(eps) * heldout))) if len(eps) > 1 else 0
        train += eps[: len(eps) - n]
        test += eps[len(eps) - n:]
    return sorted(train), sorted(test), sorted(by_task.get(zero_shot, []))


def make_synthetic(work: Path) -> tuple[Path, Path]:
    """A PPT dataset (3 tasks, many episodes) and a smaller, shifted target-domain dataset."""
    import dataclasses

    from trajbooster_gr00t.synthetic import synthetic_triplets, write_dataset

    ppt = write_dataset(synthetic_triplets(18, seed=11, tasks=(0, 1, 2)), work / "ppt_triplets")
    post_eps = [dataclasses.replace(e, action=e.action * 1.05) for e in synthetic_triplets(12, seed=23, tasks=(0, 1, 2))]
    return ppt, write_dataset(post_eps, work / "post_target")


def main() -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--ppt-dataset", type=Path, default=DEFAULT_PPT)
    ap.add_argument("--post-dataset", type=Path, default=DEFAULT_POST)
    ap.add_argument("--synthetic", action="store_true", help="generate both datasets (ignores the two paths)")
    ap.add_argument("--zero-shot-task", default=None, help="task held out of post-training (default: the "
                    "post-dataset task, also in the PPT data, that sorts last)")
    ap.add_argument("--heldout", type=float, default=0.25, help="held-out fraction per seen task")
    ap.add_argument("--ppt-steps", type=int, default=300)
    ap.add_argument("--post-steps", type=int, default=150)
    ap.add_argument("--long-factor", type=int, default=1, help="> 1 adds a from-scratch arm with K x post steps")
    ap.add_argument("--seeds", type=int, default=3, help="training seeds (0 .. N-1) per arm")
    ap.add_argument("--eval-samples", type=int, default=4, help="sampled chunks per frame (mean-of-K score)")
    ap.add_argument("--batch", type=int, default=16)
    ap.add_argument("--preset", default="tiny", choices=["tiny", "n1_5"])
    ap.add_argument("--image", type=int, nargs=2, default=(32, 32))
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--no-cache", action="store_true", help="decode video every epoch (for datasets beyond RAM)")
    ap.add_argument("--device", default="auto", choices=["auto", "cpu", "cuda"])
    ap.add_argument("--work", type=Path, default=None, help="output folder (default: a temporary one)")
    ap.add_argument("--out", type=Path, default=RESULTS)
    args = ap.parse_args()
    work = args.work or Path(tempfile.mkdtemp(prefix="ppt_study_"))
    if args.synthetic:
        ppt_root, post_root = make_synthetic(work)
    else:
        ppt_root, post_root = args.ppt_dataset, args.post_dataset
        for flag, p in (("--ppt-dataset", ppt_root), ("--post-dataset", post_root)):
            if not (p / "meta" / "info.json").is_file():
                sys.exit(f"ppt_study: {flag} folder {p} is missing or is not a LeRobot dataset "
                         f"(no {p / 'meta' / 'info.json'}); {HOW_TO_MAKE}")
    import torch

    if args.threads:
        torch.set_num_threads(args.threads)
    from trajbooster.core.plugins import get_registry

    post_tasks, ppt_tasks = episode_tasks(post_root), set(episode_tasks(ppt_root).values())
    candidates = sorted(set(post_tasks.values()) & ppt_tasks)
    if args.synthetic and args.zero_shot_task is None:
        from trajbooster_gr00t.synthetic import TASKS

        args.zero_shot_task = TASKS[2]  # "pass the water bottle", after the paper's zero-shot task
    zero_shot = args.zero_shot_task or (candidates[-1] if len(candidates) > 1 else None)
    if zero_shot is None or zero_shot not in ppt_tasks or zero_shot not in post_tasks.values():
        sys.exit(f"ppt_study: the zero-shot task must be in both datasets and leave another task to post-train on; "
                 f"tasks in both: {candidates}")
    train_eps, seen_eps, zs_eps = split(post_tasks, zero_shot, args.heldout)
    if not train_eps or not seen_eps:
        sys.exit(f"ppt_study: {post_root} has too few episodes per seen task to hold any out")

    def cfg(post_steps: int, seed: int) -> dict:
        stage = {"batch_size": args.batch, "log_every": 25, "cache": not args.no_cache}
        return {"type": "gr00t_flow", "preset": args.preset, "device": args.device, "image_size": list(args.image),
                "eval_stride": 2, "eval_samples": args.eval_samples, "seed": seed, "ppt": {**stage, "steps": args.ppt_steps, "lr": 2e-3},
                "post_train": {**stage, "steps": post_steps, "lr": 1e-3, "episodes": train_eps}}

    def scores(pol, prefix: str) -> dict[str, float]:
        out = {}
        for split_name, eps in (("seen", seen_eps), ("zeroshot", zs_eps)):
            m = pol.evaluate(post_root, eps, train_episodes=train_eps)
            for key in METRICS:
                if key in m:
                    out[f"{split_name}_{key}"] = m[key]
        return {f"{prefix}{k}": v for k, v in out.items()}

    reg = get_registry()
    runs: list[dict] = []
    t0 = time.perf_counter()
    for seed in range(args.seeds):
        ppt_pol = reg.create("policy", cfg(args.post_steps, seed))
        ppt_rep = ppt_pol.train(ppt_root, stage="ppt", output_dir=work / f"seed{seed}" / "ppt_stage")
        if ppt_rep.steps != args.ppt_steps:
            sys.exit(f"ppt_study: the PPT stage ran {ppt_rep.steps} steps, not {args.ppt_steps}: "
                     f"{work} holds an earlier run; give --work a fresh folder")
        runs.append({"seed": seed, "arm": "ppt_only", "post_steps": 0, "steps_run": 0,
                     "ppt_steps_run": ppt_rep.steps, "final_loss": ppt_rep.final_loss, **scores(ppt_pol, "")})
        arms = {"ppt": (args.post_steps, Path(ppt_rep.checkpoint)), "no_ppt": (args.post_steps, None)}
        if args.long_factor > 1:
            arms["no_ppt_long"] = (args.post_steps * args.long_factor, None)
        for arm, (steps, init) in arms.items():
            pol = reg.create("policy", cfg(steps, seed))
            rep = pol.train(post_root, stage="post_train", output_dir=work / f"seed{seed}" / f"arm_{arm}",
                            init_from=init)
            if rep.steps != steps:
                sys.exit(f"ppt_study: arm {arm} ran {rep.steps} post-training steps, not {steps}: "
                         f"{work} holds an earlier run; give --work a fresh folder")
            runs.append({"seed": seed, "arm": arm, "post_steps": steps, "steps_run": rep.steps,
                         "final_loss": rep.final_loss, **scores(pol, "")})
    import numpy as np

    arms_seen = list(dict.fromkeys(r["arm"] for r in runs))
    summary: dict[str, dict[str, float]] = {}
    for arm in arms_seen:
        rows = [r for r in runs if r["arm"] == arm]
        summary[arm] = {}
        for key in rows[0]:
            if key in ("seed", "arm"):
                continue
            vals = np.array([r[key] for r in rows], dtype=float)
            summary[arm][key] = float(vals.mean())
            summary[arm][f"{key}_std"] = float(vals.std(ddof=1)) if len(vals) > 1 else 0.0
    ratio = {f"{s}_mse_ratio_ppt_vs_no_ppt": summary["ppt"][f"{s}_mse"] / summary["no_ppt"][f"{s}_mse"]
             for s in ("seen", "zeroshot")}
    out = {"arms": summary, "runs": runs, **ratio, "seconds": time.perf_counter() - t0, "seeds": args.seeds,
           "zero_shot_task": zero_shot, "post_train_episodes": train_eps, "seen_heldout_episodes": seen_eps,
           "zeroshot_episodes": zs_eps, "ppt_dataset": "synthetic" if args.synthetic else str(ppt_root),
           "post_dataset": "synthetic" if args.synthetic else str(post_root), "ppt_steps": args.ppt_steps,
           "post_steps": args.post_steps, "preset": args.preset,
           "closed_loop": "not measured here: see benchmarks/closed_loop.py (PPT data with the task suite's channels "
                          "is not generated yet)"}
    cols = ("steps_run", "seen_mse", "seen_mse_mean_of_k", "seen_copy_state_mse", "seen_nearest_neighbour_mse",
            "seen_mean_baseline_mse", "zeroshot_mse", "zeroshot_mean_baseline_mse")
    print(f"{'arm (mean of ' + str(args.seeds) + ' seeds)':<26}" + "".join(f"{c:>28}" for c in cols))
    for arm, r in summary.items():
        print(f"{arm:<26}" + "".join(f"{r.get(c, float('nan')):>20.4f} +-{r.get(c + '_std', 0):6.3f}" for c in cols))
    print(f"zero-shot task: {zero_shot!r}; MSE ratio ppt / no_ppt: seen {ratio['seen_mse_ratio_ppt_vs_no_ppt']:.3f}, "
          f"zero-shot {ratio['zeroshot_mse_ratio_ppt_vs_no_ppt']:.3f}")
    write_json(out, args.out)
    return out


if __name__ == "__main__":
    main()
