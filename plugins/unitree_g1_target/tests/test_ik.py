"""Arm IK: reachable targets converge, joint limits hold, solver state is per environment."""

import numpy as np
import pytest

from trajbooster.core.rotations import matrix_to_quat
from trajbooster_g1.ik import DlsArmIK, DlsArmIKConfig
from trajbooster_g1.robot import names
from trajbooster_g1.robot.pin_model import G1Pinocchio


def _targets(n, seed, frac=0.6):
    robot = G1Pinocchio()
    iq = robot.q_index(names.ARM_JOINTS)
    lo, hi = robot.model.lowerPositionLimit[iq], robot.model.upperPositionLimit[iq]
    mid, half = (lo + hi) / 2, (hi - lo) / 2 * frac
    rng = np.random.default_rng(seed)
    qs = rng.uniform(mid - half, mid + half, (n, len(iq)))
    pos, quat = np.empty((n, 2, 3)), np.empty((n, 2, 4))
    for i, q in enumerate(qs):
        p, r = robot.ee_poses(robot.make_q(dict(zip(names.ARM_JOINTS, q, strict=True))))
        pos[i], quat[i] = p, matrix_to_quat(r)
    return qs, pos, quat


def test_reachable_targets_converge():
    _, pos, quat = _targets(12, seed=1)
    ik = DlsArmIK(DlsArmIKConfig())
    ik.reset(12)
    res = ik.solve(pos, quat)
    assert res.converged.all()
    assert res.pos_err.max() < 1e-3 and np.degrees(res.rot_err.max()) < 0.5
    lo, hi = ik.solvers[0].lower, ik.solvers[0].upper
    assert np.all(res.q >= lo - 1e-12) and np.all(res.q <= hi + 1e-12)


def test_closed_loop_step_converges_and_smooths():
    _, pos, quat = _targets(2, seed=2)
    ik = DlsArmIK(DlsArmIKConfig())
    ik.reset(2)
    first = ik.step(pos, quat)
    assert np.all(np.abs(first) < np.abs(ik.solvers[0].q).max() + 1e-9)  # filter lags the raw solution
    for _ in range(60):
        out = ik.step(pos, quat)
    for i, s in enumerate(ik.solvers):
        dp, dr = s.errors(pos[i], quat_to_rot(quat[i]))
        assert dp.max() < 1e-3 and np.degrees(dr.max()) < 0.5
        assert np.allclose(out[i], s.q, atol=1e-4)  # steady state: filter output = solution


def test_state_is_per_environment():
    _, pos, quat = _targets(2, seed=3)
    ik = DlsArmIK(DlsArmIKConfig())
    ik.reset(2)
    both = pos.copy(), quat.copy()
    ik.step(*both)
    q0 = ik.solvers[0].q.copy()
    moved = pos.copy()
    moved[1] += 0.05  # only env 1's target changes
    ik2 = DlsArmIK(DlsArmIKConfig())
    ik2.reset(2)
    ik2.step(moved, quat)
    assert np.allclose(ik2.solvers[0].q, q0)
    assert not np.allclose(ik2.solvers[1].q, ik.solvers[1].q)
    assert ik.solvers[0].robot.data is not ik.solvers[1].robot.data


def test_unreachable_target_stays_within_limits_and_reports():
    _, pos, quat = _targets(1, seed=4)
    pos[0, 0] += [2.0, 0, 0]  # 2 m in front: out of reach
    ik = DlsArmIK(DlsArmIKConfig(restarts=1, max_iterations=40))
    ik.reset(1)
    res = ik.solve(pos, quat)
    assert not res.converged[0] and res.pos_err[0, 0] > 1.0
    s = ik.solvers[0]
    assert np.all(res.q[0] >= s.lower - 1e-12) and np.all(res.q[0] <= s.upper + 1e-12)


def test_bad_inputs():
    ik = DlsArmIK(DlsArmIKConfig(waist="yaw"))
    assert ik.joint_names[-1] == "waist_yaw_joint" and len(ik.joint_names) == 15
    with pytest.raises(RuntimeError, match="reset"):
        ik.step(np.zeros((1, 2, 3)), np.tile([1.0, 0, 0, 0], (1, 2, 1)))
    ik.reset(1)
    with pytest.raises(ValueError, match="targets must be"):
        ik.step(np.zeros((2, 2, 3)), np.zeros((2, 2, 4)))
    with pytest.raises(ValueError, match="posture"):
        DlsArmIK(DlsArmIKConfig(posture={"left_knee_joint": 0.1}))


def quat_to_rot(q):
    from trajbooster.core.rotations import quat_to_matrix
    return quat_to_matrix(q)
