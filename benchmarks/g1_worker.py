"""Benchmark of the G1 ``model_based`` worker: squat with moving arms, and falls under random arm motion.

* Squat: pelvis height 0.76 -> 0.35 -> 0.76 m (cosine ramps, holds at both ends) while both arms swing;
  ``squat_height_rms_m`` / ``squat_height_max_m`` are the measured pelvis height minus the command, after a
  1 s settling period at the start.
* Random arms: ``random_arm_episodes`` environments in one VecSim, standing at ``--height`` for ``--seconds``
  while the arm targets jump to a new uniform draw across the arm joint ranges every second (interpolated
  linearly), the way trained lower-body policies are tested; ``random_arm_falls`` counts environments that fell.

Any registered worker runs with ``--worker JSON`` (a config mapping, or a JSON / YAML file holding one); the
squat then stays inside its height limits and the results go to ``results/g1_worker_<type>.json``.

Usage::

    .venv/bin/python benchmarks/g1_worker.py            # quick: 6 random-arm episodes of 10 s
    .venv/bin/python benchmarks/g1_worker.py --full     # 20 episodes of 20 s (the committed JSON)
    .venv/bin/python benchmarks/g1_worker.py --worker '{"type": "policy_file", "path": "homie.onnx"}'
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np
from _results import emit  # benchmarks/ is on sys.path when a benchmark runs as a script

from trajbooster_g1.robot import names
from trajbooster_g1.sim import SimConfig, VecSim
from trajbooster_g1.workers.base import WorkerBase
from trajbooster_g1.workers.model_based.arm_motion import RandomArmTargets, sine_arm_targets

RESULTS = Path(__file__).parent / "results" / "g1_worker.json"


def squat_profile(t: np.ndarray, top: float = 0.76, bottom: float = 0.35, hold: float = 1.5,
                  ramp: float = 4.0) -> np.ndarray:
    """Pelvis height command (m) of the squat: hold, cosine down over ``ramp`` s, hold, cosine up, hold."""
    t = np.asarray(t, dtype=float)
    h = np.full(t.shape, top)
    down = (t >= hold) & (t < hold + ramp)
    h[down] = bottom + (top - bottom) * 0.5 * (1 + np.cos(np.pi * (t[down] - hold) / ramp))
    t_up = 2 * hold + ramp
    h[(t >= hold + ramp) & (t < t_up)] = bottom
    up = (t >= t_up) & (t < t_up + ramp)
    h[up] = top - (top - bottom) * 0.5 * (1 + np.cos(np.pi * (t[up] - t_up) / ramp))
    return h


def make_worker(spec: str | None) -> WorkerBase:
    """The worker of ``--worker`` (a JSON mapping or a JSON / YAML file), or the default ``model_based``."""
    from trajbooster.core.plugins import get_registry

    if spec is None:
        return get_registry().create("g1.worker", {"type": "model_based"})
    if Path(spec).is_file():
        import yaml

        cfg = yaml.safe_load(Path(spec).read_text())
    else:
        cfg = json.loads(spec)
    return get_registry().create("g1.worker", cfg)


def sim_config(worker: WorkerBase) -> SimConfig:
    """The simulation at the worker's declared control period (the default when it has none)."""
    dt = worker.needs.control_dt
    return SimConfig() if dt is None else SimConfig(control_dt=dt)


def run_squat(worker: WorkerBase, settle: float = 1.0) -> dict:
    """One env squatting with moving arms; returns height error statistics (m) and whether it fell. The squat
    goes 0.76 -> 0.35 -> 0.76 m, or as far as the worker's height limits allow."""
    sim = VecSim(1, sim_config(worker))
    obs = sim.reset(seeds=[0])
    worker.reset(1, obs=obs)
    duration = 3 * 1.5 + 2 * 4.0
    lo, hi = worker.command_limits.height
    top, bottom = min(0.76, hi), max(0.35, lo)
    errs, fell = [], False
    for k in range(int(round(duration / sim.dt))):
        t = k * sim.dt
        h = float(squat_profile(np.array([t + sim.dt]), top=top, bottom=bottom)[0])
        sim.set_targets(sine_arm_targets(t), joint_names=names.ARM_JOINTS)
        out = worker.act(obs, np.array([[0.0, 0.0, 0.0, h]]), sim.dt)
        sim.set_targets(out.q_target, joint_names=worker.joint_names, tau_ff=out.tau_ff)
        obs = sim.step()
        if sim.fallen(obs)[0][0]:
            fell = True
            break
        if t >= settle:
            errs.append(obs.base_pos[0, 2] - h)
    e = np.abs(np.array(errs))
    return {"squat_height_rms_m": float(np.sqrt(np.mean(e ** 2))) if len(e) else None,
            "squat_height_max_m": float(e.max()) if len(e) else None, "squat_fell": fell,
            "squat_seconds": duration, "squat_range_m": [bottom, top]}


def run_random_arms(worker: WorkerBase, episodes: int, seconds: float, height: float) -> dict:
    """``episodes`` envs in one VecSim under random arm motion; returns falls and the worst height error."""
    sim = VecSim(episodes, sim_config(worker))
    seeds = list(range(1000, 1000 + episodes))
    obs = sim.reset(seeds=seeds)
    worker.reset(episodes, obs=obs)
    arms = RandomArmTargets(seeds, period=1.0)
    fallen = np.zeros(episodes, bool)
    cmd = np.tile([0.0, 0.0, 0.0, height], (episodes, 1))
    h_err = np.zeros(episodes)
    t0 = time.perf_counter()
    steps = int(round(seconds / sim.dt))
    for k in range(steps):
        sim.set_targets(arms(k * sim.dt), joint_names=names.ARM_JOINTS)
        out = worker.act(obs, cmd, sim.dt)
        sim.set_targets(out.q_target, joint_names=worker.joint_names, tau_ff=out.tau_ff)
        obs = sim.step()
        fallen |= sim.fallen(obs)[0]
        if k * sim.dt > 2.0:
            h_err = np.maximum(h_err, np.abs(obs.base_pos[:, 2] - height) * ~fallen)
    wall = time.perf_counter() - t0
    return {"random_arm_falls": int(fallen.sum()), "random_arm_episodes": episodes,
            "random_arm_seconds": seconds, "random_arm_height_max_err_m": float(h_err.max()),
            "random_arm_fallen_envs": [int(i) for i in np.flatnonzero(fallen)],
            "random_arm_env_steps_per_s": episodes * steps / wall}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--full", action="store_true", help="20 random-arm episodes of 20 s")
    parser.add_argument("--episodes", type=int, default=None)
    parser.add_argument("--seconds", type=float, default=None)
    parser.add_argument("--height", type=float, default=0.74, help="pelvis height during random arms (m)")
    parser.add_argument("--worker", default=None,
                        help="worker config as JSON (or a JSON / YAML file); default: model_based")
    parser.add_argument("--out", type=Path, default=None, help="default: results/g1_worker[_<type>].json")
    args = parser.parse_args()
    episodes = args.episodes or (20 if args.full else 6)
    seconds = args.seconds or (20.0 if args.full else 10.0)

    worker = make_worker(args.worker)
    out = args.out or (RESULTS if args.worker is None else RESULTS.with_name(f"g1_worker_{worker.config.type}.json"))
    res = {"worker": worker.config.model_dump(mode="json")} if args.worker else {}
    res.update(run_squat(worker))
    res.update(run_random_arms(worker, episodes, seconds, args.height))
    res["random_arm_height_m"] = args.height
    emit(res, out)


if __name__ == "__main__":
    main()
