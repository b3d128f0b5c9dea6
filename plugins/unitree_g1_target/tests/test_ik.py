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
    lo, hi = ik.solver.lower, ik.solver.upper
    assert np.all(res.q >= lo - 1e-12) and np.all(res.q <= hi + 1e-12)


def test_closed_loop_step_converges_and_smooths():
    _, pos, quat = _targets(2, seed=2)
    ik = DlsArmIK(DlsArmIKConfig())
    ik.reset(2)
    first = ik.step(pos, quat)
    assert np.all(np.abs(first) < np.abs(ik.solver.q).max() + 1e-9)  # filter lags the raw solution
    for _ in range(60):
        out = ik.step(pos, quat)
    dp, dr = ik.solver.errors(pos, quat_to_rot(quat))
    assert dp.max() < 1e-3 and np.degrees(dr.max()) < 0.5
    assert np.allclose(out, ik.solver.q, atol=1e-4)  # steady state: filter output = solution


def test_state_is_per_environment():
    _, pos, quat = _targets(2, seed=3)
    ik = DlsArmIK(DlsArmIKConfig())
    ik.reset(2)
    both = pos.copy(), quat.copy()
    ik.step(*both)
    q0 = ik.solver.q[0].copy()
    moved = pos.copy()
    moved[1] += 0.05  # only env 1's target changes
    ik2 = DlsArmIK(DlsArmIKConfig())
    ik2.reset(2)
    ik2.step(moved, quat)
    assert np.allclose(ik2.solver.q[0], q0)
    assert not np.allclose(ik2.solver.q[1], ik.solver.q[1])


def test_unreachable_target_stays_within_limits_and_reports():
    _, pos, quat = _targets(1, seed=4)
    pos[0, 0] += [2.0, 0, 0]  # 2 m in front: out of reach
    ik = DlsArmIK(DlsArmIKConfig(restarts=1, max_iterations=40))
    ik.reset(1)
    res = ik.solve(pos, quat)
    assert not res.converged[0] and res.pos_err[0, 0] > 1.0
    s = ik.solver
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


def test_batched_jacobian_matches_pinocchio_frame_jacobian():
    import pinocchio as pin

    from trajbooster_g1.ik import BatchedArmSolver

    for joints in (names.ARM_JOINTS, names.ARM_JOINTS + names.WAIST_JOINTS):
        s = BatchedArmSolver(3, joints, np.zeros(len(joints)))
        s.q[:] = np.random.default_rng(5).uniform(s.lower, s.upper, s.q.shape)
        pos, rot, jw = s._kinematics(np.arange(3))
        for i in range(3):
            d = s.model.createData()   # Pinocchio's own numbers, from scratch
            pin.computeJointJacobians(s.model, d, s.q_full[i])
            pin.updateFramePlacements(s.model, d)
            for h, fid in enumerate(s.ee_frame_ids):
                ref = pin.getFrameJacobian(s.model, d, fid, pin.LOCAL_WORLD_ALIGNED)[:, s.iv]
                ang = jw[i, 3:] * s.supports[h]
                lin = jw[i, :3] * s.supports[h] + np.cross(ang, pos[i, h], axis=0)
                assert np.allclose(np.vstack([lin, ang]), ref, atol=1e-12)
                assert np.allclose(pos[i, h], d.oMf[fid].translation)


def test_batch_rows_do_not_mix():
    """Each environment's solution equals the one of a solver that holds only that environment."""
    _, pos, quat = _targets(4, seed=6, frac=1.0)
    pos[2, 1] += [0.0, -0.6, 0.0]  # one unreachable row, pushing joints onto their limits
    ik = DlsArmIK(DlsArmIKConfig())
    ik.reset(4)
    for _ in range(5):
        out = ik.step(pos, quat)
    for i in range(4):
        alone = DlsArmIK(DlsArmIKConfig())
        alone.reset(1)
        for _ in range(5):
            ref = alone.step(pos[i:i + 1], quat[i:i + 1])
        assert np.allclose(out[i], ref[0], atol=1e-12)


def test_held_joints_stay_where_they_are_per_environment():
    _, pos, quat = _targets(2, seed=7)
    ik = DlsArmIK(DlsArmIKConfig(waist="all"))
    ik.reset(2)
    hold = np.zeros((2, len(ik.joint_names)), bool)
    hold[0, -2:] = True  # env 0 holds waist roll and pitch
    q0 = ik.solver.q.copy()
    for _ in range(10):
        ik.step(pos, quat, hold=hold)
    assert np.array_equal(ik.solver.q[0, -2:], q0[0, -2:])
    assert not np.allclose(ik.solver.q[1, -2:], q0[1, -2:])  # env 1 solves its waist
    with pytest.raises(ValueError, match="hold must be"):
        ik.step(pos, quat, hold=hold[:1])


def test_targets_reached_with_joints_on_their_limits_do_not_stall():
    """Targets reached by configurations with one joint per arm 5 mrad inside a limit (40 seeded rows, 30
    iterations, no restarts): the active set re-solves the other joints when one is frozen at its bound, so
    33 of 40 converge (plain clamping of the step, measured: 21)."""
    robot = G1Pinocchio()
    iq = robot.q_index(names.ARM_JOINTS)
    lo, hi = robot.model.lowerPositionLimit[iq], robot.model.upperPositionLimit[iq]
    rng = np.random.default_rng(0)
    n = 40
    qs = rng.uniform(lo + 0.2 * (hi - lo), hi - 0.2 * (hi - lo), (n, 14))
    for i in range(n):
        for j in (rng.integers(0, 7), 7 + rng.integers(0, 7)):
            qs[i, j] = hi[j] - 0.005 if rng.random() < 0.5 else lo[j] + 0.005
    pos, quat = np.empty((n, 2, 3)), np.empty((n, 2, 4))
    for i, q in enumerate(qs):
        p, r = robot.ee_poses(robot.make_q(dict(zip(names.ARM_JOINTS, q, strict=True))))
        pos[i], quat[i] = p, matrix_to_quat(r)
    ik = DlsArmIK(DlsArmIKConfig(restarts=0, max_iterations=30))
    ik.reset(n)
    res = ik.solve(pos, quat)
    assert res.converged.sum() >= 30
    assert np.all(res.q >= ik.solver.lower - 1e-12) and np.all(res.q <= ik.solver.upper + 1e-12)
