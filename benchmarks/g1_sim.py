"""Speed of the G1 simulation on one core: physics alone vs the closed loop with the model-based worker.

One VecSim of ``--envs`` environments with feet-only contacts runs the closed loop (random arm motion,
model-based worker standing or squatting) for ``--seconds``. Every control step is timed in parts, on the same
states, in the same run:

* ``physics_only_steps_per_s``: env control steps per CPU second spent in ``VecSim.step`` alone (MuJoCo
  stepping at dt 0.005 x 4 and the observation);
* ``closed_loop_steps_per_s``: env control steps per CPU second of the whole loop: the arm IK
  (``trajbooster_g1.ik`` DLS, one closed-loop step per control step) on both wrist targets, the worker, setting
  targets and stepping. Generating the wrist targets (random arm joint configurations, re-drawn every second and
  interpolated, through Pinocchio forward kinematics in the pelvis frame) stands for reading a dataset and is
  timed apart (``target_gen_us_per_env_step``), outside the closed loop;
* ``closed_loop_no_arm_ik_steps_per_s``: the same loop without the arm IK's time (worker + stepping only);
* ``realtime_factor``: simulated seconds per CPU second of one environment in the closed loop.

CPU time of this process (``time.process_time``) is used, not wall time, because the machine is shared;
BLAS / OpenMP / torch threads are pinned to 1 before numpy loads, so this is one core.
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_var] = "1"

import argparse  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402
from _results import emit  # noqa: E402  (benchmarks/ is on sys.path when a benchmark runs as a script)

from trajbooster.core.rotations import matrix_to_quat  # noqa: E402
from trajbooster_g1.ik import DlsArmIK, DlsArmIKConfig  # noqa: E402
from trajbooster_g1.robot import names  # noqa: E402
from trajbooster_g1.robot.mj_model import MjModelOptions  # noqa: E402
from trajbooster_g1.robot.pin_model import G1Pinocchio  # noqa: E402
from trajbooster_g1.sim import SimConfig, VecSim  # noqa: E402
from trajbooster_g1.workers.model_based import ModelBasedWorker  # noqa: E402
from trajbooster_g1.workers.model_based.arm_motion import RandomArmTargets  # noqa: E402

RESULTS = Path(__file__).parent / "results" / "g1_sim.json"


def _pin_torch_threads() -> None:
    try:
        import torch
    except ImportError:
        return
    torch.set_num_threads(1)


class WristTargets:
    """Wrist pose targets in the pelvis frame from random arm joint motion (forward kinematics)."""

    def __init__(self, seeds: list[int]):
        self.arms = RandomArmTargets(seeds, period=1.0)
        self.robot = G1Pinocchio()

    def __call__(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """``(N, 2, 3)`` positions and ``(N, 2, 4)`` wxyz quaternions at time ``t``."""
        q_arm = self.arms(t)
        pos = np.empty((len(q_arm), 2, 3))
        quat = np.empty((len(q_arm), 2, 4))
        for i, q in enumerate(q_arm):
            p, r = self.robot.ee_poses(self.robot.make_q(dict(zip(names.ARM_JOINTS, q, strict=True))))
            pos[i], quat[i] = p, matrix_to_quat(r)
        return pos, quat


def run(envs: int, seconds: float, squat: bool) -> dict:
    """Closed loop of ``envs`` environments for ``seconds``; returns the timing table (see module doc)."""
    sim = VecSim(envs, SimConfig(model=MjModelOptions(collisions="feet")))
    seeds = list(range(envs))
    obs = sim.reset(seeds=seeds)
    worker = ModelBasedWorker()
    worker.reset(envs, obs=obs)
    arm_ik = DlsArmIK(DlsArmIKConfig())
    arm_ik.reset(envs)
    targets = WristTargets(seeds)
    steps = int(round(seconds / sim.dt))
    t_sim = t_arm = t_worker = t_gen = 0.0
    cmd = np.tile([0.0, 0.0, 0.0, 0.74], (envs, 1))
    falls = np.zeros(envs, bool)
    start = time.process_time()
    wall = time.perf_counter()
    for k in range(steps):
        t = k * sim.dt
        g = time.process_time()
        pos, quat = targets(t)
        a = time.process_time()
        sim.set_targets(arm_ik.step(pos, quat), joint_names=arm_ik.joint_names)
        b = time.process_time()
        if squat:
            cmd[:, 3] = 0.555 + 0.185 * np.cos(2 * np.pi * t / 6.0)
        out = worker.act(obs, cmd, sim.dt)
        sim.set_targets(out.q_target, joint_names=worker.joint_names, tau_ff=out.tau_ff)
        c = time.process_time()
        obs = sim.step()
        d = time.process_time()
        falls |= sim.fallen(obs)[0]
        t_gen, t_arm, t_worker, t_sim = t_gen + a - g, t_arm + b - a, t_worker + c - b, t_sim + d - c
    total = time.process_time() - start - t_gen
    wall = time.perf_counter() - wall
    n = envs * steps
    closed = n / total
    return {
        "physics_only_steps_per_s": n / t_sim,
        "closed_loop_steps_per_s": closed,
        "closed_loop_no_arm_ik_steps_per_s": n / (total - t_arm),
        "realtime_factor": closed * sim.dt,
        "closed_over_physics": closed / (n / t_sim),
        "worker_us_per_env_step": 1e6 * t_worker / n,
        "arm_ik_us_per_env_step": 1e6 * t_arm / n,
        "target_gen_us_per_env_step": 1e6 * t_gen / n,
        "physics_us_per_env_step": 1e6 * t_sim / n,
        "wall_steps_per_s_incl_target_gen": n / wall,
        "envs": envs, "seconds": seconds, "falls": int(falls.sum()), "squat": squat,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--envs", type=int, default=16, help="environments in the VecSim (the retarget default)")
    parser.add_argument("--seconds", type=float, default=6.0)
    parser.add_argument("--squat", action="store_true", help="squat 0.74 <-> 0.37 m instead of standing")
    parser.add_argument("--out", type=Path, default=RESULTS)
    args = parser.parse_args()
    _pin_torch_threads()
    res = run(args.envs, args.seconds, args.squat)
    emit(res, args.out)


if __name__ == "__main__":
    main()
