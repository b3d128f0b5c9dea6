"""Whole-body tracking of the G1 hierarchical model: the paper's Table I, measured here.

Every learned-manager variant is trained with the same budget (iterations x envs x T manager steps) by
:class:`trajbooster_g1.training.ManagerTrainer`, then all methods (and the offline ``planner``) track the
same held-out references (generated from seeds never used in training) with the real ``model_based``
worker. Ep = mean over both hands of ``|p - p*|`` (cm), Er = mean over both hands of
``2 acos |<q, q*>|`` (deg), over every control step after the blend until the reference ends or the robot
falls (the fall rate is reported beside). Mobile references need a worker that walks; with a worker
without the ``walk`` capability the mobile columns are reported as null. ``--walking`` trains with and
evaluates the mobile set on the model-based worker's walking mode (``walking=True``; training then mixes
static and mobile references half and half); the static columns are always tracked by the standing worker,
and ``--walking`` adds ``static_walking_ep_cm`` / ``_er_deg`` / ``_fall_rate``: the static set on the walking
worker.
Mobile references keep the pelvis at >= 0.70 m (``TrajectoryConfig.mobile_min_height``: the worker does not
walk crouched), and their base stands for 0.5 s after the blend before it moves (``mobile_still_s``): the
walking worker takes no step in the first 0.8 s after a reset, and paths that moved from the end of the 0.5 s
blend left every method 10-20 cm behind for the first 1-2 s.

``online_dagger_m10_planner`` (not in the paper) is M = 10 trained on the offline planner's commands
instead of the heuristic labels (``TrainConfig.expert``); ``online_dagger_m10_gate`` is M = 10 with a walk /
stand output (``LearnedManagerConfig.walk_gate``); ``online_dagger_m10_planner_2s`` uses the planner's labels
and wrist targets up to 2 s ahead (``LearnedManagerConfig.future_s``). ``heuristic_labels`` is no manager: the
heuristic labels themselves (privileged: they read the reference's base path) command the worker, the teacher
every heuristic-label variant imitates, so its row bounds what imitation alone can reach.
``online_dagger_m10_lookahead`` is M = 10 on labels that take the path's motion 0.3 s ahead
(``TrainConfig.label_lookahead_s``), ``heuristic_labels_lookahead`` those labels commanding the worker.

Seed split: the references of ``derive_seed(seed, "tracking-heldout")`` are held out from training but were
used to choose defaults (the default manager, planner gains, training budgets, the walking worker's settings
tracked here): they are the *tuning* references, reported in the main columns as before. The references of
``derive_seed(seed, "tracking-untouched")`` (:data:`UNTOUCHED_KEY`) were never looked at to choose anything;
every method is tracked on them too (``untouched_*`` keys, second table) unless ``--no-untouched``.

Training runs live under ``--runs`` and resume: a finished run only re-evaluates.

    python benchmarks/tracking.py                   # quick: 10 iterations, 16 envs
    python benchmarks/tracking.py --iterations 30 --num-envs 32 --eval-envs 32   # longer
    python benchmarks/tracking.py --save-default    # also copy the M = 10 manager to the package checkpoint
                                                    # (with --walking: to the packaged "walking" checkpoint)
    python benchmarks/tracking.py --methods ppo --merge   # add one method to an existing results file
    python benchmarks/tracking.py --iterations 20 --eval-envs 32 --long-duration 60   # results/tracking.json
    python benchmarks/tracking.py --walking --iterations 20 --eval-envs 32 --out <results>/tracking_walking.json
    python benchmarks/tracking.py --walking --iterations 80 --eval-envs 32 --methods online_dagger_m10 \
        online_dagger_m1 standard_dagger online_learning --out <results>/tracking_walking_80it.json   # ~35 min
    python benchmarks/tracking.py --walking --iterations 160 --eval-envs 32 --methods online_dagger_m10 \
        online_dagger_m1 standard_dagger online_learning ppo planner heuristic_labels \
        --out <results>/tracking_walking_160it.json   # ~75 min (before the counter-rotation, see below)
    python benchmarks/tracking.py --walking --iterations 160 --eval-envs 32 --methods online_dagger_m10 \
        --save-default --out <results>/tracking_walking_160it_m10.json   # the packaged "walking" checkpoint
    python benchmarks/tracking.py --walking --iterations 20 --eval-envs 32 --stand-deadband 0.1 0.08 0.2 \
        --out <results>/tracking_walking_stand_deadband.json   # the managers played with a stand deadband

The 80- and 160-iteration and the stand-deadband tables were measured before the walking worker's pelvis
counter-rotation; add ``--walking-worker '{"counter_rotation_gain": 0}'`` to their commands to reproduce them.
"""

from __future__ import annotations

import argparse
import json
import logging
import shutil
import time
from pathlib import Path

import numpy as np
from _results import write_json

from trajbooster.core.plugins import get_registry
from trajbooster.core.seeding import derive_seed
from trajbooster_g1.managers.learned import ARCHITECTURE_FIELDS, packaged_checkpoint
from trajbooster_g1.retarget.env import HierarchicalEnv
from trajbooster_g1.robot.pin_model import G1Pinocchio
from trajbooster_g1.training import ManagerTrainer, TrainConfig
from trajbooster_g1.training.ppo import PPOConfig, PPOTrainer
from trajbooster_g1.training.rollout import collect, make_references
from trajbooster_g1.training.trainer import plot_curves
from trajbooster_g1.training.trajectories import TrajectoryConfig

TUNING_KEY = "tracking-heldout"
"""Seed key of the references defaults were chosen on (held out from training only)."""
UNTOUCHED_KEY = "tracking-untouched"
"""Seed key of the references no setting was chosen on."""

PAPER = {  # Table I of the paper: mobile Ep (cm), mobile Er (deg), static Ep (cm), static Er (deg)
    "ppo": (14.326, 11.853, 7.964, 9.160),
    "standard_dagger": (4.596, 9.225, 2.008, 5.310),
    "online_learning": (3.764, 8.085, 2.073, 5.365),
    "online_dagger_m1": (3.358, 7.165, 2.025, 5.327),
    "online_dagger_m10": (2.851, 6.231, 1.893, 5.331),
    "planner": (None, None, None, None),
    "online_dagger_m10_planner": (None, None, None, None),
    "online_dagger_m10_gate": (None, None, None, None),
    "online_dagger_m10_planner_2s": (None, None, None, None),
    "heuristic_labels": (None, None, None, None),
    "online_dagger_m10_lookahead": (None, None, None, None),
    "heuristic_labels_lookahead": (None, None, None, None),
}
VARIANTS = {
    "online_dagger_m10": {"variant": "online_dagger", "aggregate_every": 10},
    "online_dagger_m1": {"variant": "online_dagger", "aggregate_every": 1},
    "standard_dagger": {"variant": "standard_dagger"},
    "online_learning": {"variant": "online_learning"},
    # not in the paper: M = 10 with the offline planner's commands as labels instead of the heuristic ones
    "online_dagger_m10_planner": {"variant": "online_dagger", "aggregate_every": 10, "expert": "planner"},
    # not in the paper: M = 10 whose MLP also decides walk / stand (LearnedManagerConfig.walk_gate)
    "online_dagger_m10_gate": {"variant": "online_dagger", "aggregate_every": 10,
                               "manager": {"type": "learned", "init": "random", "walk_gate": True}},
    # not in the paper: planner labels and wrist targets up to 2 s ahead (the default looks 1 s ahead)
    "online_dagger_m10_planner_2s": {"variant": "online_dagger", "aggregate_every": 10, "expert": "planner",
                                     "manager": {"type": "learned", "init": "random",
                                                 "future_s": (0.2, 0.4, 0.6, 1.0, 1.5, 2.0)}},
    # not in the paper: labels that take the path's motion 0.3 s ahead (the walking worker answers late)
    "online_dagger_m10_lookahead": {"variant": "online_dagger", "aggregate_every": 10, "label_lookahead_s": 0.3},
}
LABEL_ROWS = {"heuristic_labels": {}, "heuristic_labels_lookahead": {"label_lookahead_s": 0.3}}
"""Rows without a manager: the heuristic labels (with these ``TrainConfig`` label settings) command the worker."""
ARM_IK = {"type": "dls", "iterations_per_step": 1, "waist": "all"}
MOBILE_SPEED = (0.25, 0.1, 0.3)
"""Largest |vx|, |vy|, |vyaw| of the mobile references (inside the walking worker's 0.3 / 0.15 / 0.4)."""


def evaluate(manager_cfg: dict, n: int, mobile: bool, seed: int, duration: float,
             worker: dict | None = None, policy: str = "eval", labels: dict | None = None) -> dict[str, float]:
    """Track ``n`` held-out references with one manager (``policy="expert"``: with the heuristic labels, made
    with the trainer's label settings, updated by ``labels``); returns Ep (cm), Er (deg), fall rate."""
    reg, t = get_registry(), TrainConfig(**(labels or {}))
    env = HierarchicalEnv(n, t.sim, reg.create("g1.arm_ik", ARM_IK),
                          reg.create("g1.worker", worker or {"type": "model_based"}))
    manager = reg.create("g1.manager", manager_cfg)
    seeds = [derive_seed(seed, "env", i) for i in range(n)]
    obs = env.reset(list(range(n)), seeds)
    cfg = TrajectoryConfig(duration_s=duration, mobile=mobile, max_speed=MOBILE_SPEED)
    refs = make_references(env, obs, derive_seed(seed, "heldout", int(mobile)), [cfg] * n, G1Pinocchio())
    r = collect(env, manager, refs, seeds, None, policy, t.label_horizon_s, obs=obs,
                label_deadband=t.label_deadband, label_yaw_deadband=t.label_yaw_deadband,
                label_moving_base=t.label_moving_base, label_lookahead_s=t.label_lookahead_s)
    return {"ep_cm": r.ep_cm, "er_deg": r.er_deg, "fall_rate": r.fall_rate}


def _run_dir(out: Path, cfg: TrainConfig) -> Path:
    """``out``, emptied first when it holds a run of other settings (a run of these settings resumes, or, when
    finished, is only re-evaluated)."""
    saved = out / "config.json"
    if out.exists() and (not saved.exists() or json.loads(saved.read_text()) != json.loads(cfg.model_dump_json())):
        shutil.rmtree(out)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--iterations", type=int, default=10)
    ap.add_argument("--num-envs", type=int, default=16)
    ap.add_argument("--rollout-steps", type=int, default=50)
    ap.add_argument("--eval-envs", type=int, default=16)
    ap.add_argument("--eval-duration", type=float, default=6.0)
    ap.add_argument("--long-duration", type=float, default=0.0,
                    help="also evaluate on long static references of this length (s; 0: skip)")
    ap.add_argument("--long-envs", type=int, default=8)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--runs", type=Path, default=Path("runs/tracking"))
    ap.add_argument("--methods", nargs="*", default=[*VARIANTS, "ppo", "planner", *LABEL_ROWS])
    ap.add_argument("--walking", action="store_true",
                    help="evaluate the mobile set with the model_based worker's walking mode (walking=True)")
    ap.add_argument("--merge", action="store_true", help="update the methods of an existing results file")
    ap.add_argument("--stand-deadband", type=float, nargs=3, default=None, metavar=("VX", "VY", "VYAW"),
                    help="play every manager with this ManagerConfigBase.stand_deadband (training is unchanged)")
    ap.add_argument("--walking-worker", type=json.loads, default={}, metavar="JSON",
                    help="with --walking: fields added to the walking worker's config, e.g. "
                         "'{\"counter_rotation_gain\": 0}' (the worker the tables before the counter-rotation used)")
    ap.add_argument("--save-default", action="store_true",
                    help="copy the M = 10 manager to the package's checkpoint (with --walking: the walking one)")
    ap.add_argument("--no-untouched", action="store_true",
                    help="skip the untouched references (only the tuning set, as before the split)")
    ap.add_argument("--out", type=Path, default=Path(__file__).parent / "results" / "tracking.json")
    args = ap.parse_args()
    logging.basicConfig(level=logging.WARNING)
    mobile_worker = ({"type": "model_based", "walking": True, **args.walking_worker} if args.walking
                     else {"type": "model_based"})
    walks = "walk" in get_registry().create("g1.worker", mobile_worker).capabilities
    train_worker = mobile_worker  # with --walking the managers learn from static and mobile references
    eval_seed = derive_seed(args.seed, TUNING_KEY)
    untouched_seed = derive_seed(args.seed, UNTOUCHED_KEY)
    results: dict[str, dict] = {}
    curves = {}
    for name in args.methods:
        t0 = time.perf_counter()
        info: dict = {}
        policy, labels = "eval", None
        if name == "planner":
            mcfg: dict = {"type": "planner"}
        elif name in LABEL_ROWS:   # the manager only builds the (unused) features
            mcfg, policy, labels = {"type": "learned"}, "expert", LABEL_ROWS[name]
        elif name == "ppo":
            pcfg = PPOConfig(iterations=args.iterations, num_envs=args.num_envs, rollout_steps=args.rollout_steps,
                             seed=args.seed, arm_ik=ARM_IK, worker=train_worker)
            trainer = PPOTrainer(pcfg, _run_dir(args.runs / name, pcfg))
            weights = trainer.run()
            curves[name] = trainer.rows
            info = {"env_steps": trainer.env_steps, "iterations": args.iterations, "num_envs": args.num_envs,
                    "rollout_steps": args.rollout_steps, "train_final_ep_cm": trainer.rows[-1]["ep_cm"]}
            mcfg = {"type": "learned", "checkpoint": str(weights)}
        elif name in VARIANTS:
            tcfg = TrainConfig(iterations=args.iterations, num_envs=args.num_envs, rollout_steps=args.rollout_steps,
                               seed=args.seed, arm_ik=ARM_IK, worker=train_worker, **VARIANTS[name])
            trainer = ManagerTrainer(tcfg, _run_dir(args.runs / name, tcfg))
            weights = trainer.run()
            curves[name] = trainer.rows
            info = {"env_steps": trainer.env_steps, "iterations": args.iterations, "num_envs": args.num_envs,
                    "rollout_steps": args.rollout_steps, "train_final_ep_cm": trainer.rows[-1]["ep_cm"]}
            arch = tcfg.manager.model_dump(include=set(ARCHITECTURE_FIELDS))
            mcfg = {"type": "learned", "checkpoint": str(weights), **arch}
            if name == "online_dagger_m10" and args.save_default:
                shutil.copy(weights, packaged_checkpoint("walking" if args.walking else "default"))
        else:
            raise SystemExit(f"unknown method {name!r}; known: {[*VARIANTS, 'ppo', 'planner', *LABEL_ROWS]}")
        if args.stand_deadband is not None:
            mcfg["stand_deadband"] = tuple(args.stand_deadband)
        static = evaluate(mcfg, args.eval_envs, False, eval_seed, args.eval_duration, policy=policy, labels=labels)
        mobile = (evaluate(mcfg, args.eval_envs, True, eval_seed, args.eval_duration, mobile_worker, policy, labels)
                  if walks else None)
        # the static set once more on the walking worker: does a worker that can step cost static tasks?
        static_w = (evaluate(mcfg, args.eval_envs, False, eval_seed, args.eval_duration, mobile_worker, policy,
                             labels) if args.walking and walks else None)
        long = (evaluate(mcfg, args.long_envs, False, eval_seed, args.long_duration, policy=policy, labels=labels)
                if args.long_duration > 0 else None)
        results[name] = {"static_ep_cm": static["ep_cm"], "static_er_deg": static["er_deg"],
                         "static_fall_rate": static["fall_rate"],
                         "static_long_ep_cm": long["ep_cm"] if long else None,
                         "static_long_er_deg": long["er_deg"] if long else None,
                         "static_long_fall_rate": long["fall_rate"] if long else None,
                         "mobile_ep_cm": mobile["ep_cm"] if mobile else None,
                         "mobile_er_deg": mobile["er_deg"] if mobile else None,
                         "mobile_fall_rate": mobile["fall_rate"] if mobile else None,
                         **({f"static_walking_{k}": v for k, v in static_w.items()} if static_w else {})}
        if not args.no_untouched:
            u_static = evaluate(mcfg, args.eval_envs, False, untouched_seed, args.eval_duration, policy=policy,
                                labels=labels)
            u_mobile = (evaluate(mcfg, args.eval_envs, True, untouched_seed, args.eval_duration, mobile_worker,
                                 policy, labels) if walks else None)
            for split, r in (("static", u_static), ("mobile", u_mobile)):
                for k in ("ep_cm", "er_deg", "fall_rate"):
                    results[name][f"untouched_{split}_{k}"] = r[k] if r else None
        results[name].update({"seconds": round(time.perf_counter() - t0, 1), **info})
    if args.merge and args.out.exists():  # keep other methods' results from an earlier run with the same budget
        old = json.loads(args.out.read_text())
        results = {**old["methods"], **results}
        for name in old["methods"]:  # their learning curves from the training runs' checkpoints
            state = args.runs / name / "checkpoint" / "state.json"
            if name not in curves and state.exists():
                curves[name] = json.loads(state.read_text())["rows"]
    if curves:
        args.runs.mkdir(parents=True, exist_ok=True)
        plot_curves(curves, args.runs / "curves_all.png")
    fmt = lambda v: "   n/a" if v is None else f"{v:6.2f}"  # noqa: E731
    print(f"{'method':20s} | {'mobile Ep':>9s} {'Er':>6s} | {'static Ep':>9s} {'Er':>6s} | {'paper static Ep':>15s} "
          f"{'Er':>6s} | {'paper mobile Ep':>15s} {'Er':>6s} | falls static mobile | long Ep   Er")
    for name in PAPER:   # the paper's methods in its order, then ours
        if name not in results:
            continue
        r, p = results[name], PAPER[name]
        print(f"{name:20s} | {fmt(r['mobile_ep_cm']):>9s} {fmt(r['mobile_er_deg'])} | {fmt(r['static_ep_cm']):>9s} "
              f"{fmt(r['static_er_deg'])} | {fmt(p[2]):>15s} {fmt(p[3])} | {fmt(p[0]):>15s} {fmt(p[1])} | "
              f"      {fmt(r.get('static_fall_rate'))} {fmt(r.get('mobile_fall_rate'))} | "
              f"{fmt(r.get('static_long_ep_cm'))} {fmt(r.get('static_long_er_deg'))}")
    if any("untouched_static_ep_cm" in r for r in results.values()):
        print(f"\nuntouched references (seed key {UNTOUCHED_KEY!r}, never used to choose a setting)")
        print(f"{'method':20s} | {'mobile Ep':>9s} {'Er':>6s} | {'static Ep':>9s} {'Er':>6s} | falls static mobile")
        for name, r in results.items():
            if "untouched_static_ep_cm" not in r:
                continue
            print(f"{name:20s} | {fmt(r['untouched_mobile_ep_cm']):>9s} {fmt(r['untouched_mobile_er_deg'])} | "
                  f"{fmt(r['untouched_static_ep_cm']):>9s} {fmt(r['untouched_static_er_deg'])} | "
                  f"      {fmt(r['untouched_static_fall_rate'])} {fmt(r['untouched_mobile_fall_rate'])}")
    payload = {"methods": results,
               "seed_split": {"tuning_references": f"derive_seed({args.seed}, {TUNING_KEY!r})",
                              "untouched_references": None if args.no_untouched
                              else f"derive_seed({args.seed}, {UNTOUCHED_KEY!r})",
                              "note": "main columns: references defaults were chosen on; untouched_*: never used"}, "paper": {k: dict(zip(("mobile_ep_cm", "mobile_er_deg", "static_ep_cm",
                                                          "static_er_deg"), v, strict=True)) for k, v in PAPER.items()},
               "worker": "model_based", "mobile_worker": mobile_worker if walks else None, "eval_envs": args.eval_envs,
               "eval_duration_s": args.eval_duration, "long_duration_s": args.long_duration,
               "long_envs": args.long_envs, "iterations": args.iterations, "num_envs": args.num_envs,
               "rollout_steps": args.rollout_steps, "stand_deadband": args.stand_deadband,
               # over every method in the file, so a --merge run keeps the earlier methods' time
               "seconds": round(sum(r.get("seconds", 0.0) for r in results.values()), 1),
               "note": "paper: 512 envs x 200 iterations on a GPU; here a 2-core CPU"}
    write_json(payload, args.out)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    np.set_printoptions(precision=3)
    main()
