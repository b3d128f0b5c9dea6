"""Closed-loop success in the G1 task suite: policies, the scripted demonstrator and the blind baseline.

Every actor meets the same unseen evaluation layouts (layout seed fixed), ``--episodes-per-cell`` per task and
support-height bucket. Writes ``benchmarks/results/closed_loop.json`` (success with 95 % Wilson intervals,
falls, time to success, per-episode rows) and a video grid per actor under ``runs/closed_loop/``.

    python benchmarks/closed_loop.py --episodes-per-cell 40 \\
        --policy ppt_post=WORK/seed0/arm_ppt/checkpoint --policy post_only=WORK/seed0/arm_no_ppt/checkpoint \\
        --blind path/to/g1_task_demos

(``WORK``: the ``--work`` folder of ``benchmarks/ppt_study.py``; the blind baseline needs demonstrations of
the suite's tasks, from ``trajbooster g1-make-task-demos``.)
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

os.environ.setdefault("HF_HUB_OFFLINE", "1")
os.environ.setdefault("MUJOCO_GL", "egl")
sys.path.insert(0, str(Path(__file__).resolve().parent))

from _results import write_json  # noqa: E402

RESULTS = Path(__file__).resolve().parent / "results"


def reach_summary(episodes: dict) -> dict:
    """Per actor and task: episodes that lifted the object, and the median nearest approach of a grasp centre
    to it (cm; None for rows recorded before the suite measured it). Shows how far from a grasp a failing
    actor stays."""
    import numpy as np

    out: dict = {}
    for name, rows in episodes.items():
        for task in sorted({r["task"] for r in rows}):
            mine = [r for r in rows if r["task"] == task]
            gaps = [r["closest_hand_m"] for r in mine if r.get("closest_hand_m") is not None]
            out.setdefault(name, {})[task] = {
                "n": len(mine), "lifted": int(sum(bool(r.get("lifted")) for r in mine)),
                "median_closest_hand_cm": round(100 * float(np.median(gaps)), 1) if gaps else None}
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--episodes-per-cell", type=int, default=40, help="episodes per task and height bucket")
    ap.add_argument("--seed", type=int, default=0, help="evaluation layout seed")
    ap.add_argument("--task", action="append", help="only these tasks (repeatable)")
    ap.add_argument("--policy", action="append", default=[], metavar="NAME=CHECKPOINT",
                    help="a gr00t_flow checkpoint to score (repeatable)")
    ap.add_argument("--blind", type=Path, help="LeRobot dataset whose mean action trajectory is the blind baseline")
    ap.add_argument("--no-scripted", action="store_true", help="leave out the scripted demonstrator")
    ap.add_argument("--samples", type=int, default=1, help="execute the mean of this many sampled chunks per query")
    ap.add_argument("--video-per-task", type=int, default=8)
    ap.add_argument("--out", type=Path, default=RESULTS / "closed_loop.json")
    ap.add_argument("--merge", action="store_true",
                    help="add these actors to the rows already in --out (same --seed: the same layouts, of which "
                         "fewer episodes per cell are the first ones), replacing rows of the same name")
    ap.add_argument("--video-dir", type=Path, default=Path("runs/closed_loop"),
                    help="where the video grids (and a copy of the JSON) go; not committed")
    args = ap.parse_args()

    from trajbooster.core.closed_loop import MeanTrajectoryActor, PolicyActor, evaluate, format_table
    from trajbooster.core.plugins import get_registry

    reg = get_registry()
    suite = reg.create("task_suite", {"type": "g1_tasks"})
    actors: dict[str, object] = {} if args.no_scripted else {"scripted": "scripted"}
    for spec in args.policy:
        name, _, path = spec.partition("=")
        policy = reg.create("policy", {"type": "gr00t_flow"})
        policy.load(Path(path))
        actors[name] = PolicyActor(policy, args.seed, samples=args.samples)
    if args.blind is not None:
        actors["blind"] = MeanTrajectoryActor.from_dataset(args.blind, horizon=16)
    t0 = time.perf_counter()
    from trajbooster.core.cli import progress_display

    with progress_display():
        res = evaluate(suite, actors, args.episodes_per_cell, args.seed, out_dir=args.video_dir,
                       video_per_task=args.video_per_task, tasks=args.task)
    res["settings"]["wall_s"] = time.perf_counter() - t0
    res["settings"]["command"] = " ".join(["python", "benchmarks/closed_loop.py", *sys.argv[1:]])
    res["runs"] = {name: {"episodes_per_cell": args.episodes_per_cell, "wall_s": res["settings"]["wall_s"],
                          "command": res["settings"]["command"]} for name in actors}
    if args.merge and args.out.is_file():
        old = json.loads(args.out.read_text())
        if old["settings"]["seed"] != args.seed or old["settings"]["suite"] != res["settings"]["suite"]:
            sys.exit(f"closed_loop: {args.out} holds seed {old['settings']['seed']} ({old['settings']['suite']}); "
                     f"merging needs the same layouts")
        for key in ("actors", "episodes", "videos", "runs"):
            old.setdefault(key, {}).update(res.get(key, {}))
        res = old
    res["reach"] = reach_summary(res["episodes"])
    print(format_table(res))
    print(f"{'actor':14} {'task':11} {'lifted':>7} {'closest hand, median cm':>24}")
    for name, per_task in res["reach"].items():
        for task, r in per_task.items():
            print(f"{name:14} {task:11} {r['lifted']:>4}/{r['n']:<3} {r['median_closest_hand_cm']:>24}")
    write_json(res, args.out)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
