"""Benchmark of the G1 arm IK on targets sampled by forward kinematics.

Targets: random arm configurations (both arms, 14 joints) drawn uniformly from the central ``--range-frac`` of
each joint's range, pushed through Pinocchio forward kinematics, so every target is reachable. The solver
starts from its posture (a cold start) and iterates to convergence (``solve``). Also timed: one closed-loop
control step (``step``, warm started, 3 iterations) and, as the baseline measured in the same run, one bare
forward-kinematics + Jacobian evaluation. All targets form one batch (one environment each, solved together as
in the closed loop); times are CPU seconds of this single-threaded process.

Writes benchmarks/results/g1_ik.json with solves_per_s, pos_err_mm_max, rot_err_deg_max (top level).
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_var] = "1"

import argparse  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402
import pinocchio as pin  # noqa: E402
from _results import emit  # noqa: E402  (benchmarks/ is on sys.path when a benchmark runs as a script)

from trajbooster.core.rotations import matrix_to_quat  # noqa: E402
from trajbooster_g1.ik import DlsArmIK, DlsArmIKConfig  # noqa: E402
from trajbooster_g1.robot import names  # noqa: E402
from trajbooster_g1.robot.pin_model import G1Pinocchio  # noqa: E402


def sample_targets(n: int, frac: float, seed: int) -> tuple[np.ndarray, np.ndarray]:
    robot = G1Pinocchio()
    iq = robot.q_index(names.ARM_JOINTS)
    lo, hi = robot.model.lowerPositionLimit[iq], robot.model.upperPositionLimit[iq]
    mid, half = (lo + hi) / 2, (hi - lo) / 2 * frac
    rng = np.random.default_rng(seed)
    pos, quat = np.empty((n, 2, 3)), np.empty((n, 2, 4))
    for i in range(n):
        q = rng.uniform(mid - half, mid + half)
        p, r = robot.ee_poses(robot.make_q(dict(zip(names.ARM_JOINTS, q, strict=True))))
        pos[i], quat[i] = p, matrix_to_quat(r)
    return pos, quat


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--targets", type=int, default=100, help="number of random target pairs (long: 1000)")
    ap.add_argument("--range-frac", type=float, default=0.6, help="fraction of each joint range sampled")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", type=Path, default=Path(__file__).parent / "results" / "g1_ik.json")
    args = ap.parse_args()

    pos, quat = sample_targets(args.targets, args.range_frac, args.seed)
    ik = DlsArmIK(DlsArmIKConfig())
    ik.reset(args.targets)
    t0 = time.process_time()
    res = ik.solve(pos, quat)
    solve_s = time.process_time() - t0

    # closed-loop step on slightly moved targets (warm start), and the FK+Jacobian baseline
    steps = 20
    t0 = time.process_time()
    for k in range(steps):
        ik.step(pos + 0.001 * k, quat)
    step_s = (time.process_time() - t0) / (steps * args.targets)
    robot = G1Pinocchio()
    q = robot.make_q()
    t0 = time.process_time()
    for _ in range(2000):
        pin.computeJointJacobians(robot.model, robot.data, q)
        pin.updateFramePlacements(robot.model, robot.data)
        for f in robot.ee_frame_ids:
            pin.getFrameJacobian(robot.model, robot.data, f, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
    fk_s = (time.process_time() - t0) / 2000

    out = {
        "solves_per_s": args.targets / solve_s,
        "pos_err_mm_max": float(res.pos_err.max() * 1e3),
        "rot_err_deg_max": float(np.degrees(res.rot_err.max())),
        "converged_fraction": float(res.converged.mean()),
        "iterations_mean": float(res.iterations.mean()),
        "step_us": step_s * 1e6,
        "fk_jacobian_us": fk_s * 1e6,
        "step_over_fk_ratio": step_s / fk_s,
        "targets": args.targets,
        "range_frac": args.range_frac,
    }
    emit(out, args.out)


if __name__ == "__main__":
    main()
