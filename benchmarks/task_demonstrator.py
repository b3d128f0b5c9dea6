"""The G1 task suite's scripted demonstrator on training layouts: success, and why each failure failed.

Runs the demonstrator (the code path of ``trajbooster g1-make-task-demos``, no rendering) on the first
``--layouts`` training layouts of each task and prints one row per episode: support height, hand, object
position, success, lifted, fell, the largest wrist tracking error and the first time it passed 4 cm, when the
carton first tilted past 30 deg, and where it ended relative to the goal. Table and JSON
(``benchmarks/results/task_demonstrator.json``); see ``docs/experiments/task_suite_demonstrator.md``.

    python benchmarks/task_demonstrator.py --layouts 40 [--task pick_place] [--retarget '{"arm_ik": {...}}']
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

TILT = 30.0
"""Tilt (deg) from which the carton counts as tipping over."""
TRACK = 0.04
"""Wrist tracking error (m) whose first crossing is reported."""


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--layouts", type=int, default=40, help="training layouts per task")
    ap.add_argument("--task", action="append", help="only these tasks (repeatable)")
    ap.add_argument("--seed", type=int, default=0, help="layout seed")
    ap.add_argument("--retarget", type=json.loads, default=None, help="overrides of the demonstrator's model (JSON)")
    ap.add_argument("--out", type=Path, default=Path(__file__).resolve().parent / "results" / "task_demonstrator.json")
    args = ap.parse_args()

    import numpy as np

    from trajbooster.core.plugins import get_registry
    from trajbooster_g1.tasksuite import demonstrator
    from trajbooster_g1.tasksuite.layout import TASKS, draw_layouts
    from trajbooster_g1.tasksuite.scene import SceneState, task_model

    reg = get_registry()
    model = demonstrator.make_model(reg, args.retarget)
    hands = reg.create("ee_mapper", {"type": "dex3"})
    obj_q = SceneState(task_model()).obj_q
    summary, rows = {}, []
    for task in args.task or list(TASKS):
        layouts = draw_layouts(task, args.layouts, args.seed, "train")
        t0 = time.perf_counter()
        results = demonstrator.demonstrate(layouts, model, hands)
        wall = time.perf_counter() - t0
        print(f"\n{task}: {'surface':>7s} {'hand':4s} {'x':>5s} {'y':>6s} ok lift fell {'max err':>7s} "
              f"{'t>4cm':>6s} {'t tilt':>6s} {'end dx,dy cm':>13s} {'tilt':>4s}")
        for lay, r in zip(layouts, results, strict=True):
            j, ep, h = r.judgement, r.episode, lay.hand
            err = ep.pos_err[:, h]
            over = np.flatnonzero(err > TRACK)
            track = r.qpos[:, obj_q:obj_q + 7]
            tilt = np.degrees(np.arccos(np.clip(1 - 2 * (track[:, 4] ** 2 + track[:, 5] ** 2), -1, 1)))
            tipped = np.flatnonzero(tilt > TILT)
            row = {"task": task, "seed": lay.seed, "bucket": lay.bucket, "surface_m": lay.surface,
                   "hand": "left" if h == 0 else "right", "obj": list(lay.obj), "success": j.success,
                   "lifted": j.lifted, "fell": j.fell, "max_wrist_err_cm": float(err.max() * 100),
                   "first_err_over_4cm_s": float(ep.timestamps[over[0]]) if over.size else None,
                   "first_tilt_over_30deg_s": float(tipped[0] * r.dt - r.t0) if tipped.size else None,
                   "end_offset_cm": [float((track[-1, i] - lay.goal[i]) * 100) for i in range(2)],
                   "end_tilt_deg": float(tilt[-1])}
            rows.append(row)
            fmt = lambda v: f"{v:6.1f}" if v is not None else "     -"  # noqa: E731
            print(f"{'':{len(task) + 1}s} {lay.surface:7.2f} {row['hand'][0].upper():4s} {lay.obj[0]:5.2f} "
                  f"{lay.obj[1]:+6.2f} {int(j.success):2d} {int(j.lifted):4d} {int(j.fell):4d} "
                  f"{row['max_wrist_err_cm']:7.1f} {fmt(row['first_err_over_4cm_s'])} "
                  f"{fmt(row['first_tilt_over_30deg_s'])} {row['end_offset_cm'][0]:+6.1f},{row['end_offset_cm'][1]:+6.1f} "
                  f"{row['end_tilt_deg']:4.0f}")
        k = sum(r.judgement.success for r in results)
        summary[task] = {"layouts": len(results), "successes": k, "falls": sum(r.judgement.fell for r in results),
                         "wall_s": wall}
        print(f"{task}: {k} / {len(results)} succeeded, {summary[task]['falls']} falls, {wall:.0f} s")
    write_json({"settings": {"layouts": args.layouts, "seed": args.seed, "retarget": args.retarget,
                             "command": " ".join(["python", "benchmarks/task_demonstrator.py", *sys.argv[1:]])},
                "summary": summary, "rows": rows}, args.out)


if __name__ == "__main__":
    main()
