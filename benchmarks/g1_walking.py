"""Walking benchmark of the G1 ``model_based`` worker (``walking=True``).

1. Command tracking: one environment per command (all in one VecSim), arms swinging; the robot stands for 1 s,
   then gets the command for ``--warmup`` + 10 s. ``achieved`` is the mean velocity over the last 10 s in the
   pelvis heading frame (``vx``, ``vy``: pelvis displacement per time, rotated into the heading at each step;
   ``vyaw``: unwrapped heading change per time).
2. Random commands: ``random_command_episodes`` environments of ``--seconds`` each; every 2 s a new command
   (each component uniform in the worker's limits, or zero with probability 1/4 for all three), random arm
   targets across the arm joint ranges every second (interpolated); counts falls (a fallen environment is
   restarted standing and counted once). Repeated with the arms still and with arm targets drawn from 30 % of
   each range around the standing pose (``random_command_falls_arms_still`` / ``_arms_30pct``), and at 30 %
   with pauses: every 0.3 s the velocity command is zero for 0.3 s with probability 0.3 (stop and restart,
   ``random_command_falls_arms_30pct_pauses``); with the full-range targets every 2 s / 4 s instead of 1 s
   (``_arm_period_2s`` / ``_4s``); at 50 % and 70 %; with a zero velocity command throughout (the worker
   stands on both feet, full-range arms: ``_standing``); without the pelvis counter-rotation
   (``counter_rotation_gain`` 0: ``_no_counter_rotation``); and with the worker as it was before it used the
   upper body's targets and motion and the pelvis attitude (``upper_body_input`` "measured", no
   ``upper_body_dynamics``, ``momentum_gain`` 0, no ``attitude_feedback``, no counter-rotation;
   ``_measured_upper_body``, full ranges and 30 %). ``--seeds K`` repeats the main run for command seeds 7 to
   ``6 + K`` (``random_command_falls_by_seed``, ``random_command_falls_all_seeds`` of
   ``random_command_episodes_all_seeds``): one seed's 20 episodes give 1-4 falls, so changes are judged on many.
   Seed split: the worker's walking defaults were tuned on command seeds 7-16 with episode (reset and arm
   target) seeds 2000-2019 (:data:`TUNING_COMMAND_SEEDS`); ``--eval-seeds K`` runs the main configuration on
   the first K of :data:`EVALUATION_COMMAND_SEEDS` with their own episode seeds, never used to choose a
   setting (``random_command_falls_eval_by_seed``, ``_eval_all_seeds`` of ``random_command_episodes_eval_all_seeds``),
   and the table reports both splits.
3. ``closed_loop_steps_per_s``: env control steps per CPU second of the random-command loop (worker + physics,
   BLAS threads pinned to 1, arm targets set directly), with ``physics_only_steps_per_s`` from the same run.
4. ``g1_walking_falls.png`` beside the JSON: pelvis attitude (measured and the IK's), CoM error and the
   supporting sole's tilt over the 2 s before each of the first falls of the main random-command run.

Any registered worker runs with ``--worker JSON`` (a config mapping, or a JSON / YAML file holding one): the
command tracking, the main random-command run and the variants that change only the arms or the commands
(the ``model_based`` variants are skipped); results go to ``results/g1_walking_<type>.json``.

Usage::

    .venv/bin/python benchmarks/g1_walking.py            # quick: 6 random episodes of 10 s
    .venv/bin/python benchmarks/g1_walking.py --worker '{"type": "policy_file", "path": "homie.onnx"}'
    .venv/bin/python benchmarks/g1_walking.py --full     # 20 random episodes of 20 s (the committed JSON)
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_var] = "1"

import argparse  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402
from _fall_traces import FallTraces  # noqa: E402
from _results import write_json  # noqa: E402
from g1_worker import make_worker, sim_config  # noqa: E402

from trajbooster_g1.managers.base import heading  # noqa: E402
from trajbooster_g1.robot import names  # noqa: E402
from trajbooster_g1.sim import VecSim  # noqa: E402
from trajbooster_g1.workers.model_based import ModelBasedConfig, ModelBasedWorker  # noqa: E402
from trajbooster_g1.workers.model_based.arm_motion import RandomArmTargets, sine_arm_targets  # noqa: E402

RESULTS = Path(__file__).parent / "results" / "g1_walking.json"
COMMAND_SEED = 7
"""Seed of the random commands of the main run (``--seeds K`` adds the K - 1 seeds after it)."""
EPISODE_SEED = 2000
"""First reset / arm-target seed of the tuning runs (episode i gets ``EPISODE_SEED + i``)."""
TUNING_COMMAND_SEEDS = tuple(range(7, 17))
"""Command seeds the walking defaults (``ModelBasedConfig``) were chosen on (``--seeds 10``), with episode
seeds 2000-2019."""
EVALUATION_COMMAND_SEEDS = tuple(range(1007, 1027))
"""Command seeds never used to choose a setting; each runs with its own episode seeds
(:func:`evaluation_episode_seed`)."""


def evaluation_episode_seed(command_seed: int) -> int:
    """First episode seed of an evaluation run: 100,000 + 100 x the command seed (disjoint from 2000-2019)."""
    return 100_000 + 100 * command_seed
COMMANDS = [(0.1, 0, 0), (0.2, 0, 0), (0.3, 0, 0), (-0.2, 0, 0), (0, 0.15, 0), (0, -0.15, 0),
            (0, 0, 0.4), (0, 0, -0.4), (0.2, 0.1, 0.3)]


WORKER: str | None = None
"""``--worker``: the worker config (JSON) every run builds instead of ``ModelBasedWorker(config)``."""


def new_worker(config: ModelBasedConfig | None):
    """The ``--worker`` worker, else the walking ``model_based`` worker with ``config``."""
    if WORKER is not None:
        return make_worker(WORKER)
    return ModelBasedWorker(config or ModelBasedConfig(walking=True))


def run_commands(height: float, warmup: float, window: float = 10.0, config: ModelBasedConfig | None = None,
                 arm_amplitude: float = 0.4) -> list[dict]:
    """Track each command of :data:`COMMANDS` in its own environment; returns the JSON rows."""
    n = len(COMMANDS)
    worker = new_worker(config)
    sim = VecSim(n, sim_config(worker))
    obs = sim.reset(seeds=list(range(n)))
    worker.reset(n, obs=obs)
    cmd = np.zeros((n, 4))
    cmd[:, 3] = height
    fallen = np.zeros(n, bool)
    start, steps = 1.0, int(round((1.0 + warmup + window) / sim.dt))
    disp = np.zeros((n, 2))
    yaw0 = yaw_prev = heading(obs.base_quat)
    turned = np.zeros(n)
    for k in range(steps):
        t = k * sim.dt
        cmd[:, :3] = np.array(COMMANDS) if t >= start else 0.0
        sim.set_targets(sine_arm_targets(t, n, amplitude=arm_amplitude), joint_names=names.ARM_JOINTS)
        out = worker.act(obs, cmd, sim.dt)
        sim.set_targets(out.q_target, joint_names=worker.joint_names, tau_ff=out.tau_ff)
        prev = obs
        obs = sim.step()
        fallen |= sim.fallen(obs)[0]
        yaw = heading(obs.base_quat)
        if t >= start + warmup:
            d = obs.base_pos[:, :2] - prev.base_pos[:, :2]
            c, s = np.cos(yaw), np.sin(yaw)
            disp += np.column_stack([c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1]])
            turned += np.angle(np.exp(1j * (yaw - yaw_prev)))
        yaw_prev = yaw
    del yaw0
    rows = []
    for i, c in enumerate(COMMANDS):
        ach = [disp[i, 0] / window, disp[i, 1] / window, turned[i] / window]
        rows.append({"cmd": list(map(float, c)), "achieved": [round(float(a), 4) for a in ach],
                     "falls": int(fallen[i])})
    return rows


def run_random(episodes: int, seconds: float, height: float, seed: int = COMMAND_SEED,
               config: ModelBasedConfig | None = None, arm_fraction: float = 1.0, moving_arms: bool = True,
               pause_share: float = 0.0, arm_period: float = 1.0, plot: Path | None = None,
               episode_seed: int = EPISODE_SEED) -> dict:
    """Random command changes every 2 s with random arm motion; returns falls and timing.

    ``pause_share``: every 0.3 s each environment's velocity command is zero for the next 0.3 s with this
    probability (stop / restart); the pauses have their own RNG, so the drawn commands are the same.
    ``plot``: draw the balance state before the first falls there (:mod:`_fall_traces`; not timed).
    ``episode_seed``: reset and arm-target seed of the first environment (the others follow it)."""
    worker = new_worker(config)
    sim = VecSim(episodes, sim_config(worker))
    seeds = list(range(episode_seed, episode_seed + episodes))
    obs = sim.reset(seeds=seeds)
    worker.reset(episodes, obs=obs)
    lim = worker.command_limits.as_array()[:3]
    rng = np.random.default_rng(seed)
    pauses = np.random.default_rng([seed, 1])
    drawn = np.zeros((episodes, 3))
    paused = np.zeros(episodes, bool)
    pause_every = int(round(0.3 / sim.dt))
    arms = RandomArmTargets(seeds, period=arm_period, fraction=arm_fraction)
    cmd = np.zeros((episodes, 4))
    cmd[:, 3] = height
    fallen = np.zeros(episodes, bool)
    fall_time = np.full(episodes, np.nan)
    traces = FallTraces(sim, worker) if plot is not None else None
    t_sim = t_trace = 0.0
    start = time.process_time()
    steps = int(round(seconds / sim.dt))
    every = int(round(2.0 / sim.dt))
    for k in range(steps):
        if k % every == 0:
            drawn = rng.uniform(lim[:, 0], lim[:, 1], (episodes, 3))
            drawn[rng.random(episodes) < 0.25] = 0.0
        if pause_share > 0 and k % pause_every == 0:
            paused = pauses.random(episodes) < pause_share
        cmd[:, :3] = np.where(paused[:, None], 0.0, drawn)
        if moving_arms:
            sim.set_targets(arms(k * sim.dt), joint_names=names.ARM_JOINTS)
        out = worker.act(obs, cmd, sim.dt)
        sim.set_targets(out.q_target, joint_names=worker.joint_names, tau_ff=out.tau_ff)
        a = time.process_time()
        obs = sim.step()
        t_sim += time.process_time() - a
        new = sim.fallen(obs)[0] & ~fallen
        if traces is not None:
            a = time.process_time()
            traces.record(obs)
            for i in np.flatnonzero(new):
                traces.keep(int(i), (k + 1) * sim.dt)
            t_trace += time.process_time() - a
        if new.any():  # count the fall, then restart that environment standing
            fall_time[new] = (k + 1) * sim.dt
            fallen |= new
            ids = np.flatnonzero(new)
            obs = sim.reset(env_ids=ids)
            worker.reset(episodes, env_ids=ids, obs=obs)
    total = time.process_time() - start - t_trace
    n = episodes * steps
    if traces is not None:
        traces.plot(plot, title="model_based walking, random commands and full-range random arm targets: "
                                "the last 2 s before each of the first falls")
    return {"random_command_falls": int(fallen.sum()), "random_command_episodes": episodes,
            "random_command_seconds": seconds, "random_command_fallen_envs": [int(i) for i in np.flatnonzero(fallen)],
            "random_command_fall_times_s": [round(float(t), 2) for t in fall_time[fallen]],
            "closed_loop_steps_per_s": n / total, "physics_only_steps_per_s": n / t_sim}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--full", action="store_true", help="20 random-command episodes of 20 s")
    parser.add_argument("--episodes", type=int, default=None)
    parser.add_argument("--seconds", type=float, default=None)
    parser.add_argument("--height", type=float, default=0.74,
                        help="pelvis height command while walking (m); below the worker's min_walk_height that "
                             "limit is lowered to it for this run")
    parser.add_argument("--warmup", type=float, default=2.0, help="seconds of each command before measuring")
    parser.add_argument("--skip-commands", action="store_true")
    parser.add_argument("--seeds", type=int, default=1,
                        help="also count the main run's falls over command seeds 7 .. 6 + SEEDS (1: seed 7 only)")
    parser.add_argument("--eval-seeds", type=int, default=0,
                        help="run the main configuration on the first EVAL_SEEDS evaluation command seeds "
                             f"({EVALUATION_COMMAND_SEEDS[0]} ..), never used for tuning")
    parser.add_argument("--no-variants", action="store_true", help="only the main random-command run")
    parser.add_argument("--worker", default=None,
                        help="worker config as JSON (or a JSON / YAML file); default: model_based walking")
    parser.add_argument("--out", type=Path, default=None, help="default: results/g1_walking[_<type>].json")
    args = parser.parse_args()
    if args.eval_seeds > len(EVALUATION_COMMAND_SEEDS):
        parser.error(f"--eval-seeds is at most {len(EVALUATION_COMMAND_SEEDS)}")
    global WORKER
    WORKER = args.worker
    if args.out is None:
        args.out = RESULTS if WORKER is None else RESULTS.with_name(f"g1_walking_{make_worker(WORKER).config.type}.json")
    episodes = args.episodes or (20 if args.full else 6)
    seconds = args.seconds or (20.0 if args.full else 10.0)
    cfg = ModelBasedConfig(walking=True, min_walk_height=min(ModelBasedConfig().min_walk_height, args.height))
    res: dict = {"height_m": args.height, "min_walk_height": cfg.min_walk_height}
    if WORKER is not None:
        res = {"height_m": args.height, "worker": make_worker(WORKER).config.model_dump(mode="json")}
    if not args.skip_commands:
        res["commands"] = run_commands(args.height, args.warmup, config=cfg)
        print(f"{'command (vx, vy, vyaw)':28s} {'achieved':28s} falls")
        for r in res["commands"]:
            print(f"{str(r['cmd']):28s} {str(r['achieved']):28s} {r['falls']}")
    plot = None if WORKER is not None else args.out.with_name(args.out.stem + "_falls.png")  # model_based internals
    res.update(run_random(episodes, seconds, args.height, config=cfg, plot=plot))
    # the worker as it was before it used the upper body's targets and dynamics and the pelvis attitude
    before = cfg.model_copy(update={"upper_body_dynamics": False, "momentum_gain": 0.0, "upper_body_input": "measured",
                                    "attitude_feedback": False, "counter_rotation_gain": 0.0})
    # the same episodes with gentler or slower arms, and with that earlier worker, to show where the falls come from
    variants = () if args.no_variants else (
                     ("arms_still", {"moving_arms": False}), ("arms_30pct", {"arm_fraction": 0.3}),
                     ("arms_30pct_pauses", {"arm_fraction": 0.3, "pause_share": 0.3}),
                     ("arms_50pct", {"arm_fraction": 0.5}), ("arms_70pct", {"arm_fraction": 0.7}),
                     ("arm_period_2s", {"arm_period": 2.0}), ("arm_period_4s", {"arm_period": 4.0}),
                     ("standing", {"pause_share": 1.0}),
                     *(() if WORKER is not None else (  # these change the model_based worker itself
                         ("no_counter_rotation", {"config": cfg.model_copy(update={"counter_rotation_gain": 0.0})}),
                         ("measured_upper_body", {"config": before}),
                         ("measured_upper_body_arms_30pct", {"config": before, "arm_fraction": 0.3}))))
    for name, kw in variants:
        r = run_random(episodes, seconds, args.height, **({"config": cfg} | kw))
        res[f"random_command_falls_{name}"] = r["random_command_falls"]
    if args.seeds > 1:
        by_seed = {COMMAND_SEED: res["random_command_falls"]}
        for seed in range(COMMAND_SEED + 1, COMMAND_SEED + args.seeds):
            by_seed[seed] = run_random(episodes, seconds, args.height, seed=seed, config=cfg)["random_command_falls"]
        res["random_command_falls_by_seed"] = by_seed
        res["random_command_falls_all_seeds"] = sum(by_seed.values())
        res["random_command_episodes_all_seeds"] = episodes * len(by_seed)
    res["seed_split"] = {"tuning_command_seeds": list(TUNING_COMMAND_SEEDS),
                         "tuning_episode_seeds": [EPISODE_SEED, EPISODE_SEED + 19],
                         "this_run_tuning_command_seeds": list(range(COMMAND_SEED, COMMAND_SEED + args.seeds)),
                         "this_run_evaluation_command_seeds": list(EVALUATION_COMMAND_SEEDS[:args.eval_seeds]),
                         "evaluation_episode_seeds": "100000 + 100 x command seed + episode index"}
    if args.eval_seeds:
        ev = {s_: run_random(episodes, seconds, args.height, seed=s_, config=cfg,
                             episode_seed=evaluation_episode_seed(s_))["random_command_falls"]
              for s_ in EVALUATION_COMMAND_SEEDS[:args.eval_seeds]}
        res["random_command_falls_eval_by_seed"] = ev
        res["random_command_falls_eval_all_seeds"] = sum(ev.values())
        res["random_command_episodes_eval_all_seeds"] = episodes * len(ev)
    for k, v in res.items():
        if k not in ("commands", "seed_split"):
            print(f"{k:32s} {v:.4g}" if isinstance(v, float) else f"{k:32s} {v}")
    tuned = res.get("random_command_falls_all_seeds", res["random_command_falls"])
    print(f"\n{'split':12s} {'command seeds':16s} {'falls':>6s} {'episodes':>9s}")
    print(f"{'tuning':12s} {f'{COMMAND_SEED}-{COMMAND_SEED + args.seeds - 1}':16s} {tuned:6d} {episodes * args.seeds:9d}")
    if args.eval_seeds:
        ev_seeds = EVALUATION_COMMAND_SEEDS[:args.eval_seeds]
        print(f"{'evaluation':12s} {f'{ev_seeds[0]}-{ev_seeds[-1]}':16s} {res['random_command_falls_eval_all_seeds']:6d} "
              f"{res['random_command_episodes_eval_all_seeds']:9d}")
    write_json(res, args.out)


if __name__ == "__main__":
    main()
