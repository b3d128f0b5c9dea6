"""End-to-end retargeting throughput of ``g1_hierarchical`` on one core, against MuJoCo stepping alone.

Mapped episodes (``"target_workspace"``, 30 fps, generated G1 arm motions with squats) go in, target
episodes come out, through the registered retarget model with the real ``model_based`` worker and the
default (``planner``) manager. Reported: source frames per second per core, the real-time factor (source
seconds per wall second, hold and blend included in the cost), the physics-only limit (the same number of
environments and control steps with only ``mj_step``), and the projected wall time of the paper's
35 h / 1,960 episodes on all cores of this machine (episodes split across cores, one process each).

    python benchmarks/retarget_throughput.py                          # quick: 8 episodes x 10 s
    python benchmarks/retarget_throughput.py --episodes 32 --duration 30
"""

from __future__ import annotations

import argparse
import json
import os
import time
from pathlib import Path

import mujoco
import numpy as np
import torch

from trajbooster.core.plugins import get_registry
from trajbooster.core.rotations import slerp
from trajbooster.core.types import JointTrajectory, SourceEpisode
from trajbooster_g1.retarget.contract import start_wrist_poses
from trajbooster_g1.robot import names
from trajbooster_g1.robot.pin_model import G1Pinocchio
from trajbooster_g1.sim import SimConfig, VecSim
from trajbooster_g1.training.trajectories import TrajectoryConfig, make_reference

PAPER_HOURS, PAPER_EPISODES, FPS = 35.0, 1960, 30.0


def episodes(n: int, duration: float, seed: int) -> list[SourceEpisode]:
    """``n`` mapped 30 fps episodes from generated references (static base, varying height)."""
    p0, q0 = start_wrist_poses(SimConfig())
    robot = G1Pinocchio()
    out = []
    for i in range(n):
        ref = make_reference(np.random.default_rng([seed, i]), TrajectoryConfig(duration_s=duration, blend_s=0.0),
                             p0, q0, 0.02, robot)
        t = np.arange(int(duration * FPS)) / FPS
        pos = np.stack([np.stack([np.interp(t, ref.times, ref.pos[:, h, c]) for c in range(3)], -1)
                        for h in range(2)], 1)
        quat = np.stack([slerp(ref.times, ref.quat[:, h], t) for h in range(2)], 1)
        out.append(SourceEpisode(episode_id=f"bench{i}", task_id="bench", timestamps=t, ee_pos=pos, ee_quat=quat,
                                 closure=np.zeros((t.size, 2)), instruction="", frame="target_workspace", fps=FPS))
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--episodes", type=int, default=8)
    ap.add_argument("--duration", type=float, default=10.0, help="source seconds per episode")
    ap.add_argument("--num-envs", type=int, default=8)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", type=Path, default=Path(__file__).parent / "results" / "retarget_throughput.json")
    args = ap.parse_args()
    torch.set_num_threads(1)
    reg = get_registry()
    model = reg.create("retarget", {"type": "g1_hierarchical", "num_envs": args.num_envs})
    eps = episodes(args.episodes, args.duration, args.seed)
    hands = [JointTrajectory(names.HAND_JOINTS, np.zeros((e.num_frames, 14))) for e in eps]
    model.retarget(eps[:1], hands[:1], [0])  # warm-up: model compile, caches
    t0 = time.perf_counter()
    outs = model.retarget(eps, hands, list(range(len(eps))))
    wall = time.perf_counter() - t0
    frames = sum(e.num_frames for e in eps)
    src_seconds = frames / FPS
    valid = float(np.mean([o.valid.mean() for o in outs]))
    # physics only: the same envs and control steps, constant targets, nothing else
    steps_per_ep = int(round((model.config.hold_s + model.config.blend_s + args.duration) / 0.02))
    sim = VecSim(args.num_envs, SimConfig())
    batches = int(np.ceil(args.episodes / args.num_envs))
    t1 = time.perf_counter()
    for _ in range(batches):
        sim.reset()
        for _ in range(steps_per_ep):
            for d in sim.datas:
                mujoco.mj_step(sim.model, d, nstep=sim.substeps)
    phys_wall = time.perf_counter() - t1
    phys_frames = batches * args.num_envs * args.duration * FPS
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
           "valid_fraction": valid, "manager": model.config.manager.type, "worker": model.config.worker.type}
    print(f"{'metric':38s} value")
    for k, v in res.items():
        print(f"{k:38s} {v:.4g}" if isinstance(v, float) else f"{k:38s} {v}")
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(res, indent=1))
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
