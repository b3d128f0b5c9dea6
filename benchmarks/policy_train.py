"""Training throughput and held-out accuracy of the gr00t_flow policy (tiny preset) on a triplet dataset.

Trains one ``ppt`` stage on the training episodes and evaluates on held-out ones. The baseline,
measured in the same run, is a constant prediction of the training data's mean action
(``mean_baseline_mse``); ``mse_ratio = heldout_mse / mean_baseline_mse`` (< 1 means the policy learned
more than the mean).

Usage::

    python benchmarks/policy_train.py                       # quick: synthetic dataset, a few minutes on CPU
    python benchmarks/policy_train.py --dataset runs/default/dataset --heldout 0.2 --steps 3000

Writes ``benchmarks/results/policy_train.json`` with ``samples_per_s``, ``heldout_mse``,
``mean_baseline_mse``.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

from _results import write_json

os.environ.setdefault("HF_HUB_OFFLINE", "1")
RESULTS = Path(__file__).parent / "results" / "policy_train.json"


def split_episodes(total: int, heldout: float) -> tuple[list[int], list[int]]:
    """Last ``heldout`` fraction of the episodes (at least one) held out."""
    n_test = max(1, int(round(total * heldout)))
    return list(range(total - n_test)), list(range(total - n_test, total))


def main() -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--dataset", type=Path, default=None, help="LeRobot v3 dataset (default: a synthetic one)")
    ap.add_argument("--episodes", type=int, default=12, help="synthetic episodes to write")
    ap.add_argument("--heldout", type=float, default=0.25, help="fraction of episodes held out")
    ap.add_argument("--steps", type=int, default=400)
    ap.add_argument("--batch", type=int, default=32)
    ap.add_argument("--lr", type=float, default=2e-3)
    ap.add_argument("--preset", default="tiny", choices=["tiny", "n1_5"])
    ap.add_argument("--image", type=int, nargs=2, default=(32, 32), help="backbone image size (H, W)")
    ap.add_argument("--threads", type=int, default=1, help="torch threads (0: torch default; 1 is fastest on a shared machine)")
    ap.add_argument("--workers", type=int, default=0, help="DataLoader workers")
    ap.add_argument("--no-cache", action="store_true", help="decode video every epoch (for datasets beyond RAM)")
    ap.add_argument("--device", default="auto", choices=["auto", "cpu", "cuda"])
    ap.add_argument("--out", type=Path, default=RESULTS)
    args = ap.parse_args()
    import torch

    if args.threads:
        torch.set_num_threads(args.threads)
    from trajbooster.core.plugins import get_registry
    from trajbooster_gr00t.data import num_episodes
    from trajbooster_gr00t.synthetic import synthetic_triplets, write_dataset

    work = Path(tempfile.mkdtemp(prefix="gr00t_bench_"))
    root = args.dataset
    if root is None:
        t = time.perf_counter()
        root = write_dataset(synthetic_triplets(args.episodes, seed=1, num_frames=60), work / "triplets")
        print(f"wrote synthetic dataset {root} in {time.perf_counter() - t:.1f} s")
    train_eps, test_eps = split_episodes(num_episodes(root), args.heldout)
    cfg = {"type": "gr00t_flow", "preset": args.preset, "device": args.device, "image_size": list(args.image),
           "eval_stride": 2,
           "ppt": {"steps": args.steps, "batch_size": args.batch, "lr": args.lr, "log_every": 25,
                   "episodes": train_eps, "num_workers": args.workers, "cache": not args.no_cache}}
    pol = get_registry().create("policy", cfg)
    rep = pol.train(root, stage="ppt", output_dir=work / "ppt")
    t = time.perf_counter()
    m = pol.evaluate(root, test_eps)
    eval_s = time.perf_counter() - t
    res = {
        "samples_per_s": rep.metrics["samples_per_s"],
        "heldout_mse": m["mse"],
        "mean_baseline_mse": m["mean_baseline_mse"],
        "mse_ratio": m["mse"] / m["mean_baseline_mse"],
        "heldout_dtw": m["dtw"],
        "final_train_loss": rep.final_loss,
        "train_seconds": rep.metrics["seconds"],
        "eval_seconds": eval_s,
        **{f"heldout_{k}": v for k, v in m.items() if k.startswith("mse/")},
        "steps": args.steps, "batch": args.batch, "preset": args.preset, "train_episodes": len(train_eps),
        "heldout_episodes": len(test_eps), "dataset": str(args.dataset or "synthetic"),
        "loss_csv": rep.artifacts["loss_csv"],
    }
    print(f"{'metric':<26}{'value':>12}")
    for k, v in res.items():
        if isinstance(v, float):
            print(f"{k:<26}{v:>12.4f}")
    write_json(res, args.out)
    return res


if __name__ == "__main__":
    main()
