"""Post-train a policy on the G1 task suite's physics demonstrations, for the closed-loop table.

Trains ``gr00t_flow`` (post-training stage only, from scratch) on a dataset written by
``trajbooster g1-make-task-demos``, holding out ``--heldout`` of the episodes of each task for the offline
scores (action MSE beside the bars: mean, copy-current-joints, repeat-previous-action, nearest neighbour, all
from the training episodes only). The checkpoint then goes to ``benchmarks/closed_loop.py --policy``, which
scores it in physics on unseen layouts. Writes ``benchmarks/results/task_policy.json`` (the steps actually run
included). With ``--ppt DATASET`` the policy is first post-pre-trained on retargeted triplets with the same
channels (``configs/agibot_to_g1_tasks.yaml``, stages retarget and export) for ``--ppt-steps``, then post-trained
from that checkpoint with exactly the settings of the run without it (the ``ppt_post`` arm of the table).

    trajbooster g1-make-task-demos runs/task_demos --episodes-per-task 100
    python benchmarks/task_policy.py --dataset runs/task_demos --steps 3000 --work runs/task_policy
    python benchmarks/closed_loop.py --policy post_only=runs/task_policy/seed0/checkpoint --blind runs/task_demos
    trajbooster run configs/agibot_to_g1_tasks.yaml --stage retarget --stage export \
        --set training.post_train_dataset=runs/task_demos
    python benchmarks/task_policy.py --dataset runs/task_demos --steps 3000 --work runs/task_policy_ppt \
        --ppt runs/agibot_to_g1_tasks/dataset --out benchmarks/results/task_policy_ppt.json
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from collections import defaultdict
from collections.abc import Mapping
from pathlib import Path

os.environ.setdefault("HF_HUB_OFFLINE", "1")
sys.path.insert(0, str(Path(__file__).resolve().parent))

from _results import write_json  # noqa: E402

METRICS = ("mse", "mse_mean_of_k", "mean_baseline_mse", "copy_state_mse", "repeat_previous_mse",
           "nearest_neighbour_mse")


def corrective_start(root: Path) -> int:
    """Index of a DAgger dataset's first corrective episode (its demonstrations come first); a large number
    for a plain demonstration dataset."""
    import json

    from trajbooster_g1.tasksuite.dagger import DAGGER_FILE

    side = root / DAGGER_FILE
    return int(json.loads(side.read_text())["demo_episodes"]) if side.is_file() else 10 ** 9


def split_episodes(task_of: Mapping[int, str], heldout: float, n_demo: int = 10 ** 9) -> tuple[list[int], list[int]]:
    """Training and held-out episode indices: the last ``heldout`` share of each task's demonstrations (at least
    one) is held out; episodes from ``n_demo`` on (a DAgger dataset's corrective ones) always train.

    Args:
        task_of: The task of each episode, by episode index.
    """
    by_task: dict[str, list[int]] = defaultdict(list)
    for i, t in sorted(task_of.items()):
        by_task[str(t)].append(int(i))
    train, test = [], []
    for _, eps in sorted(by_task.items()):
        demo = [e for e in eps if e < n_demo]
        n = max(1, int(round(len(demo) * heldout)))
        train += demo[:-n] + [e for e in eps if e >= n_demo]
        test += demo[-n:]
    return train, test


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--dataset", type=Path, required=True, help="a g1-make-task-demos dataset")
    ap.add_argument("--steps", type=int, default=3000)
    ap.add_argument("--batch", type=int, default=32)
    ap.add_argument("--lr", type=float, default=1e-3)
    ap.add_argument("--image", type=int, nargs=2, default=(64, 64))
    ap.add_argument("--heldout", type=float, default=0.1, help="held-out fraction of each task's episodes")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--state-dropout", type=float, default=0.0, help="gr00t_flow state_dropout (1: images and text only)")
    ap.add_argument("--keypoints", type=int, default=0, help="small backbone: spatial-softmax keypoint tokens per camera")
    ap.add_argument("--vision-from", type=Path, help="start the image encoder from these weights (frame0_probe.py "
                    "--save-vision) and keep it frozen")
    ap.add_argument("--clock", type=float, default=None, help="gr00t_flow clock_s: the episode clock as an input "
                    "(seconds that map to +1; the G1 demonstrations are 7.8-9 s long)")
    ap.add_argument("--clock-bands", type=int, default=0, help="gr00t_flow clock_bands: Fourier bands of the clock")
    ap.add_argument("--scene-key", help="gr00t_flow scene_key: read this episode-level feature off the first frame "
                    "(e.g. observation.scene, from scene_policy.py derive --as-column)")
    ap.add_argument("--init", type=Path, help="post-train from this checkpoint (e.g. the previous DAgger round's)")
    ap.add_argument("--work", type=Path, default=Path("runs/task_policy"))
    ap.add_argument("--ppt", type=Path, help="post-pre-train on this LeRobot dataset (retargeted triplets) first")
    ap.add_argument("--ppt-steps", type=int, default=1000)
    ap.add_argument("--out", type=Path, default=Path(__file__).resolve().parent / "results" / "task_policy.json")
    args = ap.parse_args()

    from lerobot.datasets.lerobot_dataset import LeRobotDatasetMetadata

    from trajbooster.core.plugins import get_registry

    meta = LeRobotDatasetMetadata(args.dataset.name, root=args.dataset)
    task_of = {int(i): str(t[0]) for i, t in zip(meta.episodes["episode_index"], meta.episodes["tasks"], strict=True)}
    # a DAgger dataset (g1-task-dagger) holds the demonstrations first: only they are split; its corrective
    # episodes come from training layouts and always train
    train, test = split_episodes(task_of, args.heldout, corrective_start(args.dataset))
    cfg = {"type": "gr00t_flow", "seed": args.seed, "backbone": {"type": "small", "keypoints": args.keypoints}, "state_dropout": args.state_dropout,
           "clock_s": args.clock, "clock_bands": args.clock_bands, "scene_key": args.scene_key, "image_size": list(args.image), "eval_stride": 4,
           "eval_samples": 4, "post_train": {"steps": args.steps, "batch_size": args.batch, "lr": args.lr,
                                             "log_every": 100, "episodes": sorted(train),
                                             "freeze": ["backbone.vision"] if args.vision_from else []},
           # a --vision-from encoder stays frozen in PPT too: PPT images are another scene's
           "ppt": {"steps": args.ppt_steps, "batch_size": args.batch, "lr": args.lr, "log_every": 100,
                   "freeze": ["backbone.vision"] if args.vision_from else []}}
    policy = get_registry().create("policy", cfg)
    if args.vision_from is not None:
        from safetensors.torch import load_file

        policy.model = policy.build_model()
        policy.model.backbone.vision.load_state_dict(load_file(str(args.vision_from)))
    out_dir = args.work / f"seed{args.seed}"
    from trajbooster.core.cli import progress_display

    t0 = time.perf_counter()
    init, ppt_report = args.init, None
    with progress_display():
        if args.ppt is not None:
            ppt = policy.train(args.ppt, stage="ppt", output_dir=out_dir / "ppt_stage")
            if ppt.steps != args.ppt_steps:
                sys.exit(f"task_policy: the PPT stage ran {ppt.steps} steps, not {args.ppt_steps}: give --work a fresh folder")
            init, ppt_report = ppt.checkpoint, {"steps_run": ppt.steps, "final_loss": ppt.final_loss,
                                                "dataset": str(args.ppt)}
        rep = policy.train(args.dataset, stage="post_train", output_dir=out_dir / "post" if init else out_dir,
                           init_from=init)
    train_s = time.perf_counter() - t0
    if rep.steps != args.steps:
        sys.exit(f"task_policy: training ran {rep.steps} steps, not {args.steps}: {out_dir} holds an earlier run; "
                 f"give --work a fresh folder")
    with progress_display():
        metrics = policy.evaluate(args.dataset, sorted(test), train_episodes=sorted(train))
    scores = {k: float(metrics[k]) for k in METRICS if k in metrics}
    print(f"trained {rep.steps} steps in {train_s:.0f} s, final loss {rep.final_loss:.4f}; checkpoint {rep.checkpoint}")
    for k, v in scores.items():
        print(f"  held-out {k:24s} {v:.4f}")
    write_json({"settings": {**cfg, "dataset": str(args.dataset), "heldout_episodes": sorted(test),
                             "command": " ".join(["python", "benchmarks/task_policy.py", *sys.argv[1:]])},
                "ppt": ppt_report, "steps_run": rep.steps, "train_seconds": train_s, "final_loss": rep.final_loss,
                "checkpoint": str(rep.checkpoint), "heldout": scores}, args.out)


if __name__ == "__main__":
    main()
