"""End-to-end retargeting throughput of ``g1_hierarchical`` on one core, against MuJoCo stepping alone.

Mapped episodes (``"target_workspace"``, 30 fps, generated G1 arm motions with squats) go in, target
episodes come out, through the registered retarget model with the real ``model_based`` worker and the
default (``planner``) manager, in the model's default number of parallel environments (128; a run of fewer
episodes retargets them in one smaller batch). Reported:
source frames per CPU second of this single-threaded process (one core; CPU time, not wall time, because
the machine is shared), the real-time factor (source seconds per CPU second, hold and blend included in the
cost), the physics-only limit (the same number of environments and control steps with only ``mj_step``,
measured in the same run, batch by batch after each retargeted batch), and the projected wall time of the
paper's 35 h / 1,960 episodes on all cores of this machine (episodes split across cores, one process each).

    python benchmarks/retarget_throughput.py                          # quick: 32 episodes x 10 s
    python benchmarks/retarget_throughput.py --episodes 64 --duration 30   # the committed JSON (one batch of 64)
    python benchmarks/retarget_throughput.py --episodes 64 --duration 30 --walking   # retarget_throughput_walking.json
    python benchmarks/retarget_throughput.py --episodes 128 --duration 30 [--walking] \
        --out results/retarget_throughput_128[_walking].json     # one full batch of the default 128

``--walking`` retargets mobile references (the base path moves, as in ``benchmarks/tracking.py --walking``)
with the worker's walking mode (``walking=True``) and the same planner manager.
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_var] = "1"

import argparse  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import mujoco  # noqa: E402
import numpy as np  # noqa: E402
import torch  # noqa: E402
from _results import emit  # noqa: E402  (benchmarks/ is on sys.path when a benchmark runs as a script)

from trajbooster.core.plugins import get_registry  # noqa: E402
from trajbooster.core.rotations import slerp  # noqa: E402
from trajbooster.core.types import JointTrajectory, SourceEpisode  # noqa: E402
from trajbooster_g1.retarget.contract import start_wrist_poses  # noqa: E402
from trajbooster_g1.robot import names  # noqa: E402
from trajbooster_g1.robot.pin_model import G1Pinocchio  # noqa: E402
from trajbooster_g1.sim import SimConfig, VecSim  # noqa: E402
from trajbooster_g1.training.trajectories import TrajectoryConfig, make_reference  # noqa: E402

PAPER_HOURS, PAPER_EPISODES, FPS = 35.0, 1960, 30.0


def episodes(n: int, duration: float, seed: int, mobile: bool = False) -> list[SourceEpisode]:
    """``n`` mapped 30 fps episodes from generated references (static base with varying height, or with
    ``mobile`` a moving base at ``TrajectoryConfig.max_speed``)."""
    p0, q0 = start_wrist_poses(SimConfig())
    robot = G1Pinocchio()
    cfg = TrajectoryConfig(duration_s=duration, blend_s=0.0, mobile=mobile)
    out = []
    for i in range(n):
        ref = make_reference(np.random.default_rng([seed, i]), cfg, p0, q0, 0.02, robot)
        t = np.arange(int(duration * FPS)) / FPS
        pos = np.stack([np.stack([np.interp(t, ref.times, ref.pos[:, h, c]) for c in range(3)], -1)
                        for h in range(2)], 1)
        quat = np.stack([slerp(ref.times, ref.quat[:, h], t) for h in range(2)], 1)
        out.append(SourceEpisode(episode_id=f"bench{i}", task_id="bench", timestamps=t, ee_pos=pos, ee_quat=quat,
                                 closure=np.zeros((t.size, 2)), instruction="", frame="target_workspace", fps=FPS))
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--episodes", type=int, default=32, help="episodes (default: 32, one batch)")
    ap.add_argument("--duration", type=float, default=10.0, help="source seconds per episode")
    ap.add_argument("--num-envs", type=int, default=None,
                    help="parallel environments per process (default: the retarget model's default, 128)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--walking", action="store_true", help="mobile references, the worker's walking mode")
    ap.add_argument("--out", type=Path, default=None,
                    help="results file (default: results/retarget_throughput.json, _walking.json with --walking)")
    args = ap.parse_args()
    if args.out is None:
        suffix = "_walking" if args.walking else ""
        args.out = Path(__file__).parent / "results" / f"retarget_throughput{suffix}.json"
    torch.set_num_threads(1)
    reg = get_registry()
    cfg = {"type": "g1_hierarchical"} | ({} if args.num_envs is None else {"num_envs": args.num_envs})
    if args.walking:
        cfg["worker"] = {"type": "model_based", "walking": True}
    model = reg.create("retarget", cfg)
    args.num_envs = model.config.num_envs
    eps = episodes(args.episodes, args.duration, args.seed, mobile=args.walking)
    hands = [JointTrajectory(names.HAND_JOINTS, np.zeros((e.num_frames, 14))) for e in eps]
    model.retarget(eps[:1], hands[:1], [0])  # warm-up: model compile, caches
    # physics only: the same envs and control steps, constant targets, nothing else
    steps_per_ep = int(round((model.config.hold_s + model.config.blend_s + args.duration) / 0.02))
    sims: dict[int, VecSim] = {}   # one per batch size: a short last batch runs in fewer environments
    # Each batch is retargeted and then its physics-only twin is stepped, so both are timed over the same
    # stretch of the run (with the physics loop after all batches, the ratio of one commit moved by a quarter
    # between runs of one session: the machine's speed drifts). CPU time of this single-threaded process:
    # one core, robust to a busy machine.
    wall = phys_wall = 0.0
    outs = []
    batches = int(np.ceil(args.episodes / args.num_envs))
    for b in range(batches):
        sl = slice(b * args.num_envs, (b + 1) * args.num_envs)
        n_batch = len(eps[sl])
        if n_batch not in sims:
            sims[n_batch] = VecSim(n_batch, SimConfig())
        sim = sims[n_batch]
        t0 = time.process_time()
        outs += model.retarget(eps[sl], hands[sl], list(range(len(eps)))[sl])
        t1 = time.process_time()
        sim.reset()
        for _ in range(steps_per_ep):
            for d in sim.datas:
                mujoco.mj_step(sim.model, d, nstep=sim.substeps)
        wall += t1 - t0
        phys_wall += time.process_time() - t1
    frames = sum(e.num_frames for e in eps)
    src_seconds = frames / FPS
    valid = float(np.mean([o.valid.mean() for o in outs]))
    phys_frames = args.episodes * args.duration * FPS
    fps_core = frames / wall
    cores = os.cpu_count() or 1
    phys_fps = phys_frames / phys_wall
    # cost per control step as measured (hold and blend included), scaled to the paper's data on all cores
    overhead_s = model.config.hold_s + model.config.blend_s
    steps_per_s = args.episodes * (overhead_s + args.duration) / 0.02 / wall
    paper_steps = (PAPER_HOURS * 3600 + PAPER_EPISODES * overhead_s) / 0.02
    paper_minutes = paper_steps / steps_per_s / cores / 60
    res = {"frames_per_s_per_core": fps_core, "realtime_factor": src_seconds / wall,
           "physics_only_frames_per_s_per_core": phys_fps, "physics_only_realtime_factor": phys_fps / FPS,
           "fraction_of_physics_limit": fps_core / phys_fps, "paper_scale_minutes": paper_minutes,
           "cores": cores, "episodes": args.episodes, "duration_s": args.duration, "num_envs": args.num_envs,
           "valid_fraction": valid, "manager": model.config.manager.type, "worker": model.config.worker.type,
           "walking": args.walking}
    emit(res, args.out)


if __name__ == "__main__":
    main()
