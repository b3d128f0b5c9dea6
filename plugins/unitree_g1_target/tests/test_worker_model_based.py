"""The model_based worker: standing, height tracking, joint limits, feed-forward, refusals, per-env state."""

import numpy as np
import pytest

from trajbooster.core.plugins import get_registry
from trajbooster_g1.robot import names
from trajbooster_g1.sim import VecSim
from trajbooster_g1.workers.base import CommandError, WorkerBase
from trajbooster_g1.workers.model_based import ModelBasedConfig, ModelBasedWorker
from trajbooster_g1.workers.model_based.arm_motion import RandomArmTargets, sine_arm_targets


def _run(sim, worker, obs, seconds, height, arms=None, on_step=None):
    """Closed loop; returns (fallen per env, (T, N) measured pelvis heights, last obs)."""
    n = sim.num_envs
    heights = np.atleast_1d(height)
    cmd = np.zeros((n, 4))
    fallen = np.zeros(n, bool)
    zs = []
    for k in range(int(round(seconds / sim.dt))):
        t = k * sim.dt
        if arms is not None:
            sim.set_targets(arms(t), joint_names=names.ARM_JOINTS)
        cmd[:, 3] = heights if heights.ndim == 1 else heights[k]
        if on_step:
            on_step(k)
        out = worker.act(obs, cmd, sim.dt)
        sim.set_targets(out.q_target, joint_names=worker.joint_names, tau_ff=out.tau_ff)
        obs = sim.step()
        fallen |= sim.fallen(obs)[0]
        zs.append(obs.base_pos[:, 2].copy())
    return fallen, np.array(zs), obs


def test_registered_and_limits_consistent():
    worker = get_registry().create("g1.worker", {"type": "model_based"})
    assert isinstance(worker, ModelBasedWorker)
    WorkerBase.check_capabilities(worker.command_limits, worker.capabilities)
    assert worker.command_limits.vx == (0.0, 0.0) and "walk" not in worker.capabilities
    assert worker.command_limits.height == (0.30, 0.76)
    with pytest.raises(ValueError, match="min_height"):
        ModelBasedWorker(ModelBasedConfig(min_height=0.6, max_height=0.5))


def test_stands_3s_with_moving_arms():
    sim = VecSim(1)
    obs = sim.reset()
    worker = ModelBasedWorker()
    worker.reset(1, obs=obs)
    fallen, z, obs = _run(sim, worker, obs, 3.0, 0.74, arms=lambda t: sine_arm_targets(t))
    assert not fallen.any()
    assert np.abs(z[50:, 0] - 0.74).max() < 0.01
    com_over_feet = obs.com_pos[0, :2] - obs.foot_pos[0, :, :2].mean(axis=0)
    assert np.linalg.norm(com_over_feet) < 0.03


def test_tracks_height_step_and_reaches_ankle_limit():
    sim = VecSim(1)
    obs = sim.reset()
    worker = ModelBasedWorker()
    worker.reset(1, obs=obs)
    fallen, z, obs = _run(sim, worker, obs, 2.5, 0.45)   # step command, followed at height_rate 0.5 m/s
    assert not fallen.any()
    assert abs(z[-1, 0] - 0.45) < 0.01
    assert np.abs(z[-25:, 0] - 0.45).max() < 0.01
    # deep squat: ankle pitch at its lower limit, IK stays inside limits, pelvis pitched forward
    q_leg = worker.ik.q[0, worker.ik.leg_q]
    assert np.all(q_leg >= worker.ik.lower - 1e-9) and np.all(q_leg <= worker.ik.upper + 1e-9)
    ankles = [names.LEG_JOINTS.index(f"{s}_ankle_pitch_joint") for s in names.SIDES]
    assert worker.ik.at_limit[0, ankles].all()
    pitch = np.arcsin(obs.projected_gravity[0, 0])
    assert np.deg2rad(4) < pitch < np.deg2rad(20)


def test_feedforward_removes_sag():
    sims = VecSim(1), VecSim(1)
    errs = []
    for sim, ff in zip(sims, (True, False), strict=True):
        obs = sim.reset()
        worker = ModelBasedWorker(ModelBasedConfig(feedforward=ff, height_ki=0.0))
        worker.reset(1, obs=obs)
        _, z, _ = _run(sim, worker, obs, 2.0, 0.6)
        errs.append(abs(z[-1, 0] - 0.6))
    assert errs[0] < 0.006 < errs[1]


def test_refuses_velocity_and_out_of_range_commands():
    sim = VecSim(1)
    obs = sim.reset()
    worker = ModelBasedWorker()
    worker.reset(1, obs=obs)
    with pytest.raises(CommandError, match=r"vx=0\.2.*capability 'walk'"):
        worker.act(obs, np.array([[0.2, 0.0, 0.0, 0.7]]), sim.dt)
    with pytest.raises(CommandError, match=r"vyaw=0\.3.*capability 'turn'"):
        worker.act(obs, np.array([[0.0, 0.0, 0.3, 0.7]]), sim.dt)
    with pytest.raises(CommandError, match=r"height=0\.1 of env 0"):
        worker.act(obs, np.array([[0.0, 0.0, 0.0, 0.1]]), sim.dt)
    with pytest.raises(RuntimeError, match="reset for 1 environments"):
        worker.act(VecSim(2).observe(), np.tile([0.0, 0.0, 0.0, 0.7], (2, 1)), sim.dt)


def test_state_is_per_environment():
    """Env 0 of a pair (env 1 pushed and squatting) behaves exactly like the same env run alone."""
    solo, pair = VecSim(1), VecSim(2)
    w_solo, w_pair = ModelBasedWorker(), ModelBasedWorker()
    obs = solo.reset()
    w_solo.reset(1, obs=obs)
    _, z_solo, _ = _run(solo, w_solo, obs, 1.5, 0.7, arms=RandomArmTargets([3]))
    obs = pair.reset()
    w_pair.reset(2, obs=obs)
    arms = RandomArmTargets([3, 4])
    push = lambda k: pair.push([1], np.array([[0.3, 0.2, 0.0]])) if k == 20 else None  # noqa: E731
    fallen, z_pair, _ = _run(pair, w_pair, obs, 1.5, np.array([0.7, 0.5]), arms=arms, on_step=push)
    assert not fallen.any()
    assert np.array_equal(z_solo[:, 0], z_pair[:, 0])
    assert np.abs(z_pair[:, 1] - z_pair[:, 0]).max() > 0.1


def test_reset_subset_and_without_observation():
    sim = VecSim(2)
    obs = sim.reset()
    worker = ModelBasedWorker()
    worker.reset(2)                    # nominal stance, no observation
    assert np.allclose(worker.stance_pos[:, :, 2], 0.0, atol=1e-9)
    assert np.allclose(worker.stance_pos[0], obs.foot_pos[0], atol=1e-6)
    _run(sim, worker, obs, 0.4, np.array([0.7, 0.6]))
    obs = sim.reset(env_ids=[1])
    worker.reset(2, env_ids=[1], obs=obs)
    assert worker.h_ref[1] == pytest.approx(obs.base_pos[1, 2], abs=1e-6)
    assert worker.h_ref[0] < 0.72
    fallen, z, _ = _run(sim, worker, obs, 1.5, np.array([0.7, 0.7]))
    assert not fallen.any() and np.abs(z[-1] - 0.7).max() < 0.01


def test_leg_ik_linearisation_matches_pinocchio():
    """The batched task Jacobians and errors of :class:`LegIK` equal, env by env, Pinocchio's own frame,
    joint and CoM Jacobians (local world aligned) and rotation logs; a subset of environments in another order
    gives the same rows."""
    import pinocchio as pin
    from scipy.spatial.transform import Rotation

    from trajbooster_g1.workers.model_based.leg_ik import LegIK, rot_z

    n, rng = 3, np.random.default_rng(4)
    ik = LegIK(n, np.ones(18))
    m = ik.model
    for i in range(n):
        ik.q[i] = pin.integrate(m, ik.q0, rng.normal(0.0, 0.3, m.nv))
    foot_pos, com_xy, pelvis_z = rng.normal(size=(n, 2, 3)), rng.normal(size=(n, 2)), rng.normal(size=n)
    foot_rot = Rotation.random(2 * n, random_state=5).as_matrix().reshape(n, 2, 3, 3)
    pelvis_rot = Rotation.random(n, random_state=6).as_matrix()
    jac, err = ik._linearise(np.arange(n), slice(None), foot_pos, foot_rot, com_xy, pelvis_z, pelvis_rot)
    for i in range(n):
        d = m.createData()
        pin.computeJointJacobians(m, d, ik.q[i])
        pin.framesForwardKinematics(m, d, ik.q[i])
        for s, fid in enumerate(ik.sole_ids):
            o = d.oMf[fid]
            ref = pin.getFrameJacobian(m, d, fid, pin.LOCAL_WORLD_ALIGNED)[:, ik.cols]
            assert np.allclose(jac[i, 6 * s:6 * s + 6], ref, atol=1e-12)
            assert np.allclose(err[i, 6 * s:6 * s + 3], foot_pos[i, s] - o.translation, atol=1e-12)
            assert np.allclose(err[i, 6 * s + 3:6 * s + 6], pin.log3(foot_rot[i, s] @ o.rotation.T), atol=1e-9)
        jcom = pin.jacobianCenterOfMass(m, d, ik.q[i])
        assert np.allclose(jac[i, 12:14], jcom[:2, ik.cols], atol=1e-12)
        assert np.allclose(err[i, 12:14], com_xy[i] - d.com[0][:2], atol=1e-12)
        pelvis = d.oMi[1]
        jp = pin.getJointJacobian(m, d, 1, pin.LOCAL_WORLD_ALIGNED)[:, ik.cols]
        assert np.allclose(jac[i, 14], jp[2], atol=1e-12)
        assert np.isclose(err[i, 14], pelvis_z[i] - pelvis.translation[2], atol=1e-12)
        heading = rot_z(np.arctan2(pelvis_rot[i, 1, 0], pelvis_rot[i, 0, 0])).T
        assert np.allclose(jac[i, 15:18], heading @ jp[3:], atol=1e-12)
        assert np.allclose(err[i, 15:18], heading @ pin.log3(pelvis_rot[i] @ pelvis.rotation.T), atol=1e-9)
    sub = np.array([2, 0])
    jac2, err2 = ik._linearise(sub, sub, foot_pos, foot_rot, com_xy, pelvis_z, pelvis_rot)
    assert np.allclose(jac2, jac[sub], atol=1e-12) and np.allclose(err2, err[sub], atol=1e-12)
