"""Reachability of the G1 task suite's grasp poses: the demonstrator's controller holding each pose, no object.

For each training layout the picking wrist moves from the start pose to the layout's grasp pose in 2.5 s and
holds it 3 s (the idle wrist 5 cm below it, the carton moved out of the way); the steady-state wrist error
says whether the scripted demonstrator asks for poses the arm can reach. Table and JSON
(``benchmarks/results/task_reach.json``); see ``docs/experiments/task_suite_demonstrator.md``.

    python benchmarks/task_reach.py --layouts 8 [--retarget '{"arm_ik": {"type": "dls", "waist": "all"}}']
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import sys
from pathlib import Path

os.environ.setdefault("HF_HUB_OFFLINE", "1")
os.environ.setdefault("MUJOCO_GL", "egl")
sys.path.insert(0, str(Path(__file__).resolve().parent))

from _results import write_json  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--layouts", type=int, default=8)
    ap.add_argument("--task", default="pick_place")
    ap.add_argument("--retarget", type=json.loads, default=None, help="overrides of the demonstrator's model (JSON)")
    ap.add_argument("--out", type=Path, default=Path(__file__).resolve().parent / "results" / "task_reach.json")
    args = ap.parse_args()

    import numpy as np

    from trajbooster.core.plugins import get_registry
    from trajbooster_g1.demos.trajectory import Key
    from trajbooster_g1.tasksuite import demonstrator, script
    from trajbooster_g1.tasksuite.layout import draw_layouts

    reg = get_registry()
    model = demonstrator.make_model(reg, args.retarget)
    hands = reg.create("ee_mapper", {"type": "dex3"})
    layouts = draw_layouts(args.task, args.layouts, 0, "train")
    by_seed = {lay.seed: lay for lay in layouts}

    def hold_grasp(layout, home_pos, home_quat):
        lay = by_seed[layout.seed]
        h, o = lay.hand, 1 - lay.hand
        q = script.wrist_quat(0.0, script.pitch_for(lay.surface))
        grasp = tuple(float(v) for v in script.wrist_for(np.asarray(lay.obj), q, h))
        home = [tuple(map(float, p)) for p in home_pos]
        hq = [tuple(map(float, x)) for x in home_quat]
        idle = (home[o][0], home[o][1], grasp[2] - 0.05)
        act = (Key(0.0, home[h], hq[h], 0.0), Key(2.5, grasp, q, 0.0), Key(5.5, grasp, q, 0.0))
        rest = (Key(0.0, home[o], hq[o], 0.0), Key(2.5, idle, hq[o], 0.0), Key(5.5, idle, hq[o], 0.0))
        return ((act, rest) if h == 0 else (rest, act)), [(0.0, "hold the grasp pose", "Reach")]

    script.keyframes = hold_grasp   # the demonstrator's own code path with a two-key script
    away = [dataclasses.replace(lay, obj=(2.0, 2.0, lay.obj[2])) for lay in layouts]
    results = demonstrator.demonstrate(away, model, hands)
    rows = []
    print(f"{'bucket':10s} {'hand':5s} {'surface':>8s} {'y':>6s} {'pos err cm':>10s} {'rot err deg':>11s} "
          f"{'pelvis z':>8s} fell")
    for lay, r in zip(layouts, results, strict=True):
        ep, h = r.episode, lay.hand
        row = {"bucket": lay.bucket, "hand": "left" if h == 0 else "right", "surface_m": lay.surface,
               "y_m": lay.obj[1], "pos_err_cm": float(ep.pos_err[-1, h] * 100),
               "rot_err_deg": float(np.degrees(ep.rot_err[-1, h])),
               "pelvis_z_m": float(ep.state[-1, ep.state_layout.slice("base_pose")][2]), "fell": r.judgement.fell}
        rows.append(row)
        print(f"{row['bucket']:10s} {row['hand']:5s} {row['surface_m']:8.2f} {row['y_m']:+6.2f} {row['pos_err_cm']:10.1f} "
              f"{row['rot_err_deg']:11.1f} {row['pelvis_z_m']:8.2f} {row['fell']}")
    write_json({"settings": {"layouts": args.layouts, "task": args.task, "retarget": args.retarget,
                             "command": " ".join(["python", "benchmarks/task_reach.py", *sys.argv[1:]])},
                "rows": rows}, args.out)


if __name__ == "__main__":
    main()
