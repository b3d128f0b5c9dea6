"""Vectorised simulation: independence, reset, observations, fall detection."""

import numpy as np
import pytest

from trajbooster_g1.robot import names
from trajbooster_g1.robot.mj_model import MjModelOptions
from trajbooster_g1.sim import SimConfig, VecSim


@pytest.fixture(scope="module")
def sim():
    return VecSim(3)


def test_reset_stands_on_soles(sim):
    obs = sim.reset(seeds=[0, 1, 2])
    assert np.allclose(obs.base_pos[:, 2], names.NOMINAL_PELVIS_HEIGHT, atol=1e-3)
    assert np.allclose(obs.foot_pos[:, :, 2], 0.0, atol=1e-6)
    assert np.allclose(obs.projected_gravity, [0, 0, -1])
    assert np.allclose(obs.q(names.LEG_JOINTS), names.default_pose(names.LEG_JOINTS))
    assert obs.ee_pos.shape == (3, 2, 3) and obs.ee_quat.shape == (3, 2, 4)


def test_envs_are_independent(sim):
    sim.reset()
    sim.push([1], np.array([[0.0, 1.5, 0.0]]))
    for _ in range(10):
        obs = sim.step()
    assert np.allclose(obs.base_pos[0], obs.base_pos[2])  # untouched envs evolve identically
    assert abs(obs.base_pos[1, 1] - obs.base_pos[0, 1]) > 0.05
    assert obs.time[0] == pytest.approx(10 * 0.02)


def test_pd_alone_falls_and_is_detected(sim):
    sim.reset()
    fallen = np.zeros(3, bool)
    for _ in range(150):
        obs = sim.step()
        f, reasons = sim.fallen(obs)
        fallen |= f
    assert fallen.all() and all(r is not None for r in reasons)
    assert obs.foot_contact.shape == (3, 2)


def test_feedforward_and_targets_validation(sim):
    sim.reset()
    with pytest.raises(ValueError, match="q_target must be"):
        sim.set_targets(np.zeros((3, 5)), joint_names=names.LEG_JOINTS)
    with pytest.raises(KeyError, match="not in the G1 sim"):
        sim.set_targets(np.zeros((3, 1)), joint_names=["no_such_joint"])
    sim.set_targets(np.zeros((3, 1)), joint_names=["left_elbow_joint"], tau_ff=np.full((3, 1), 2.0))
    col = sim.joint_index(["left_elbow_joint"])[0]
    assert sim.datas[0].ctrl.shape == (43,)
    sim.step()
    assert sim.datas[0].ctrl[col] == pytest.approx(2.0 / sim.kp[col])


def test_fixed_base_and_contact_options():
    fixed = VecSim(1, SimConfig(model=MjModelOptions(fixed_base=True)))
    for _ in range(20):
        obs = fixed.step()
    assert np.allclose(obs.base_pos[0], [0, 0, names.NOMINAL_PELVIS_HEIGHT], atol=1e-3)
    with pytest.raises(ValueError, match="not a multiple"):
        _ = SimConfig(control_dt=0.013).substeps


def _foot_forces(sim: VecSim, i: int) -> np.ndarray:
    """``(2,)`` normal floor forces on the feet of env ``i`` from MuJoCo's per-contact ``mj_contactForce``."""
    import mujoco

    force6, ref = np.zeros(6), np.zeros(2)
    floor = sim.model.geom("floor").id
    feet = [sim.model.body(b).id for b in names.FOOT_BODIES]
    d = sim.datas[i]
    for c in range(d.ncon):
        g1, g2 = d.contact.geom[c]
        if floor not in (g1, g2):
            continue
        body = sim.model.geom_bodyid[g2 if g1 == floor else g1]
        if body in feet:
            mujoco.mj_contactForce(sim.model, d, c, force6)
            ref[feet.index(body)] += abs(force6[0])
    return ref


def test_vectorised_observation_matches_mujoco_per_contact_and_per_site_calls(sim):
    """Foot forces, end-effector quaternions and the CoM velocity equal MuJoCo's own per-call answers."""
    import mujoco

    for _ in range(30):  # standing, then starting to tip over: changing contact sets
        obs = sim.step()
    for i, d in enumerate(sim.datas):
        ref = _foot_forces(sim, i)
        assert np.allclose(obs.foot_force[i], ref, atol=1e-9) and ref.sum() > 100.0
        for h, site in enumerate(names.EE_SITES):
            q = np.zeros(4)
            mujoco.mju_mat2Quat(q, d.site(site).xmat)
            assert np.allclose(obs.ee_quat[i, h], q, atol=1e-12)
        mujoco.mj_subtreeVel(sim.model, d)
        assert np.allclose(obs.com_vel[i], d.subtree_linvel[1], atol=1e-12)


def test_skipped_environments_are_left_as_they_are():
    sim = VecSim(2)
    sim.reset(seeds=[0, 1])
    before = sim.datas[1].qpos.copy()
    for _ in range(5):
        obs = sim.step(skip=np.array([False, True]))
    assert np.array_equal(sim.datas[1].qpos, before) and obs.time[1] == 0.0
    assert obs.time[0] == pytest.approx(5 * sim.dt)


def test_foot_forces_with_an_airborne_env_whose_joint_limits_have_constraint_rows():
    """An env without contacts but with constraint rows (a joint at its limit) before a standing one: the
    standing env's forces are still read from its own rows (regression: they were read at a shifted offset)."""
    sim = VecSim(2)
    sim.reset()
    d = sim.datas[0]
    d.qpos[2] += 1.0                                    # env 0 in the air
    knee = sim.model.joint("left_knee_joint")
    d.qpos[knee.qposadr[0]] = knee.range[1] + 0.2        # and past a joint limit
    for _ in range(3):
        obs = sim.step()
    assert sim.datas[0].ncon == 0 and len(sim.datas[0].efc_force) > 0
    assert np.all(obs.foot_force[0] == 0.0) and not obs.foot_contact[0].any()
    ref = _foot_forces(sim, 1)
    assert ref.sum() > 100.0 and np.allclose(obs.foot_force[1], ref, atol=1e-9)


def test_observation_reports_the_targets_in_force(sim):
    obs = sim.reset(seeds=[0, 1, 2])
    assert np.allclose(obs.joint_target, obs.joint_pos)          # a reset holds the reset pose
    arm = names.default_pose(names.ARM_JOINTS) + 0.3
    sim.set_targets(np.tile(arm, (3, 1)), joint_names=names.ARM_JOINTS)
    obs = sim.step()
    cols = sim.joint_index(names.ARM_JOINTS)
    assert np.allclose(obs.joint_target[:, cols], arm)
    assert not np.allclose(obs.joint_pos[:, cols], arm)          # the arms are still on their way
    obs.joint_target[:] = 0.0                                     # a copy: the sim's targets stay
    assert np.allclose(sim.q_target[:, cols], arm)


def test_bias_forces_are_each_envs_own_rne():
    """``bias_forces`` row i is MuJoCo's inverse dynamics at zero acceleration (``mj_rne``) of environment i."""
    import mujoco

    sim = VecSim(3)
    sim.reset()
    sim.push([1, 2], np.array([[0.5, 0.0, 0.0], [0.0, -0.8, 0.0]]))   # three different states
    sim.step()
    for d in sim.datas:   # bring qfrc_bias and the kinematics to the stepped state (mj_step left both behind)
        mujoco.mj_forward(sim.model, d)
    got = sim.bias_forces()
    for i, d in enumerate(sim.datas):
        ref = np.zeros(sim.model.nv)
        mujoco.mj_rne(sim.model, d, 0, ref)
        assert np.allclose(got[i], ref, atol=1e-9)
    assert not np.allclose(got[0], got[1]) and not np.allclose(got[0], got[2])
