"""Post-pre-training (PPT) study: with PPT vs without PPT at equal post-training steps.

Arms (gr00t_flow, tiny preset unless ``--preset``):

* ``ppt``: PPT on ``--ppt-dataset`` (retargeted triplets), then ``post_train`` from that checkpoint;
* ``no_ppt``: ``post_train`` from scratch for the same number of steps;
* ``no_ppt_long`` (with ``--long-factor K > 1``): from scratch for K times the steps (the paper's 10K baseline).

Post-training uses the episodes of ``--post-dataset`` (target-domain data) of every task except the
zero-shot task, minus a held-out fraction per task. Each arm is evaluated on the held-out episodes of the
seen tasks and on all post-dataset episodes of the zero-shot task (present in the PPT data, never in
post-training; the paper's "Pass the Water"): normalised action MSE, the mean-prediction baseline and DTW.

Usage::

    python benchmarks/ppt_study.py                                   # the demo run's datasets
    python benchmarks/ppt_study.py --ppt-dataset A --post-dataset B --zero-shot-task "pass the water"
    python benchmarks/ppt_study.py --synthetic                       # generated datasets (quick check)
    python benchmarks/ppt_study.py --ppt-steps 3000 --post-steps 600 --long-factor 3   # longer version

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

    def cfg(post_steps: int) -> dict:
        stage = {"batch_size": args.batch, "log_every": 25, "cache": not args.no_cache}
        return {"type": "gr00t_flow", "preset": args.preset, "device": args.device, "image_size": list(args.image),
                "eval_stride": 2, "ppt": {**stage, "steps": args.ppt_steps, "lr": 2e-3},
                "post_train": {**stage, "steps": post_steps, "lr": 1e-3, "episodes": train_eps}}

    reg = get_registry()
    results: dict[str, dict] = {}
    t0 = time.perf_counter()
    ppt_pol = reg.create("policy", cfg(args.post_steps))
    ppt_rep = ppt_pol.train(ppt_root, stage="ppt", output_dir=work / "ppt")
    arms = {"ppt": (args.post_steps, Path(ppt_rep.checkpoint)), "no_ppt": (args.post_steps, None)}
    if args.long_factor > 1:
        arms["no_ppt_long"] = (args.post_steps * args.long_factor, None)
    for arm, (steps, init) in arms.items():
        pol = reg.create("policy", cfg(steps))
        rep = pol.train(post_root, stage="post_train", output_dir=work / arm, init_from=init)
        seen, zs = pol.evaluate(post_root, seen_eps), pol.evaluate(post_root, zs_eps)
        results[arm] = {"post_steps": steps, "final_loss": rep.final_loss, "seen_mse": seen["mse"],
                        "seen_baseline_mse": seen["mean_baseline_mse"], "seen_dtw": seen["dtw"],
                        "zeroshot_mse": zs["mse"], "zeroshot_baseline_mse": zs["mean_baseline_mse"],
                        "zeroshot_dtw": zs["dtw"]}
    flat = {f"{arm}_{k}": float(v) for arm, r in results.items() for k, v in r.items()}
    flat["seen_mse_ratio_ppt_vs_no_ppt"] = results["ppt"]["seen_mse"] / results["no_ppt"]["seen_mse"]
    flat["zeroshot_mse_ratio_ppt_vs_no_ppt"] = results["ppt"]["zeroshot_mse"] / results["no_ppt"]["zeroshot_mse"]
    flat["ppt_final_loss"] = ppt_rep.final_loss
    flat["seconds"] = time.perf_counter() - t0
    out = {**flat, "zero_shot_task": zero_shot, "post_train_episodes": train_eps, "seen_heldout_episodes": seen_eps,
           "zeroshot_episodes": zs_eps, "ppt_dataset": "synthetic" if args.synthetic else str(ppt_root),
           "post_dataset": "synthetic" if args.synthetic else str(post_root), "ppt_steps": args.ppt_steps,
           "preset": args.preset}
    cols = ("post_steps", "seen_mse", "seen_baseline_mse", "seen_dtw", "zeroshot_mse", "zeroshot_baseline_mse",
            "zeroshot_dtw")
    print(f"{'arm':<12}" + "".join(f"{c:>22}" for c in cols))
    for arm, r in results.items():
        print(f"{arm:<12}" + "".join(f"{r[c]:>22.4f}" for c in cols))
    print(f"zero-shot task: {zero_shot!r}; seen-task MSE ratio ppt/no_ppt "
          f"{flat['seen_mse_ratio_ppt_vs_no_ppt']:.3f}, zero-shot {flat['zeroshot_mse_ratio_ppt_vs_no_ppt']:.3f}")
    write_json(out, args.out)
    return out


if __name__ == "__main__":
    main()
