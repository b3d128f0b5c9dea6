"""Walking of the model_based worker (experimental, ``walking=True``): preview control, gait plan, short walks."""

import numpy as np
import pytest

from trajbooster_g1.robot import names
from trajbooster_g1.sim import VecSim
from trajbooster_g1.workers.base import CommandError, WorkerBase
from trajbooster_g1.workers.model_based import ModelBasedConfig, ModelBasedWorker
from trajbooster_g1.workers.model_based.gait import EnvGait, GaitParams
from trajbooster_g1.workers.model_based.preview import momentum_acceleration, preview_gains, preview_step
from trajbooster_g1.workers.model_based.walking import clip_zmp

FEET = np.array([[0.0, 0.1185, 0.0], [0.0, -0.1185, 0.0]])


def test_preview_control_tracks_a_zmp_ramp():
    g = preview_gains(0.65, 0.02, 80)
    ref = np.clip((np.arange(400) * 0.02 - 2.0) * 0.25, 0.0, 0.1)   # ZMP ramps 0 -> 0.1 m over 0.4 s
    ref = np.concatenate([ref, np.full(80, 0.1)])
    x = np.zeros(3)
    zmp_err = []
    for k in range(400):
        x = preview_step(g, x, ref[k + 1:k + 81])
        zmp_err.append(g.c @ x - ref[k + 1])
    assert np.abs(zmp_err).max() < 0.01
    assert x[0] == pytest.approx(0.1, abs=1e-3) and abs(x[1]) < 1e-3
    assert x[0] > 0.0 and np.all(np.isfinite(x))


def test_gait_plans_steps_and_stops():
    g = EnvGait.standing(GaitParams(), FEET.copy())
    for _ in range(100):                      # 2 s at 0.2 m/s
        g.advance(np.array([0.2, 0.0, 0.0]))
    assert g.walking and g.feet[:, 0].max() > 0.15
    for _ in range(150):                      # zero command: feet side by side, then standing
        g.advance(np.zeros(3))
    assert not g.walking
    assert g.feet[0, 0] == pytest.approx(g.feet[1, 0], abs=1e-9)
    assert g.feet[0, 1] - g.feet[1, 1] == pytest.approx(2 * 0.1185, abs=1e-9)
    assert np.allclose(g.support, 0.5) and np.allclose(g.lift, 0.0)
    assert np.allclose(g.zmp_preview()[0], g.feet[:, :2].mean(axis=0))


def test_gait_turns_and_keeps_width():
    g = EnvGait.standing(GaitParams(), FEET.copy())
    for _ in range(200):
        g.advance(np.array([0.0, 0.0, 0.4]))
    yaw = g.center[2]
    assert 0.4 * 2.0 < yaw < 0.4 * 4.0
    rel = np.array([[np.cos(yaw), np.sin(yaw)], [-np.sin(yaw), np.cos(yaw)]]) @ (g.feet[0, :2] - g.feet[1, :2])
    assert rel[1] >= GaitParams().min_width - 1e-9


def test_clip_zmp_keeps_it_under_the_stance_foot():
    feet = FEET[None].copy()
    p = clip_zmp(np.array([[0.5, 0.5]]), feet, np.array([[1.0, 0.0]]))
    assert np.allclose(p, [[0.08, 0.1185 + 0.03]])
    p = clip_zmp(np.array([[0.0, 0.0]]), feet, np.array([[0.5, 0.5]]))   # inside double support: unchanged
    assert np.allclose(p, 0.0)


def test_walking_capabilities_and_limits():
    worker = ModelBasedWorker(ModelBasedConfig(walking=True))
    assert {"walk", "turn", "squat"} <= worker.capabilities
    WorkerBase.check_capabilities(worker.command_limits, worker.capabilities)
    assert worker.command_limits.vx == (-0.3, 0.3) and worker.command_limits.vyaw == (-0.4, 0.4)
    with pytest.raises(CommandError, match=r"vy=0\.2 of env 0 is outside"):
        worker.check_command(np.array([[0.0, 0.2, 0.0, 0.74]]))
    with pytest.raises(CommandError, match="min_walk_height"):
        worker.check_command(np.array([[0.1, 0.0, 0.0, 0.5]]))
    assert "walk" not in ModelBasedWorker().capabilities   # off by default
    assert worker.command_limits.walk_height == 0.74 and ModelBasedWorker().command_limits.walk_height is None
    with pytest.raises(ValueError, match="walk_height 0.8 is outside"):
        _ = ModelBasedWorker(ModelBasedConfig(walking=True, min_walk_height=0.8, max_walk_height=0.8)).command_limits


class _Walker:
    """``n`` simulated G1s on a walking ``model_based`` worker, stepped in closed loop by :meth:`run`."""

    def __init__(self, n: int = 1, seeds=None, **config):
        self.sim = VecSim(n)
        self.obs = self.sim.reset(seeds=seeds)
        self.worker = ModelBasedWorker(ModelBasedConfig(walking=True, **config))
        self.worker.reset(n, obs=self.obs)
        self.fell = np.zeros(n, bool)

    def restart(self, seeds) -> None:
        self.obs = self.sim.reset(seeds=seeds)
        self.worker.reset(self.sim.num_envs, obs=self.obs)

    def run(self, seconds: float, command, each=None) -> None:
        """Step for ``seconds``; ``command`` is an ``(n, 4)`` array or ``t -> (n, 4)``; ``each(t)`` after every
        step (``t`` the time at its start, from 0)."""
        sim, w = self.sim, self.worker
        for k in range(int(seconds / sim.dt)):
            t = k * sim.dt
            cmd = np.atleast_2d(command(t) if callable(command) else command)
            out = w.act(self.obs, cmd, sim.dt)
            sim.set_targets(out.q_target, joint_names=w.joint_names, tau_ff=out.tau_ff)
            self.obs = sim.step()
            self.fell |= sim.fallen(self.obs)[0]
            if each is not None:
                each(t)


def test_walks_forward_then_stands_still():
    r = _Walker()
    seen = {}

    def at_six(t):
        if abs(t - 6.0) < 1e-9:
            seen["feet"] = r.obs.foot_pos[0].copy()

    r.run(7.0, lambda t: [0.2 if 1.0 <= t < 4.0 else 0.0, 0.0, 0.0, 0.74], at_six)
    obs = r.obs
    assert not r.fell.any()
    assert 0.35 < obs.base_pos[0, 0] < 0.9              # ~0.2 m/s for 3 s, then stops
    assert not r.worker.loco.walking[0]
    assert np.allclose(obs.foot_pos[0], seen["feet"], atol=2e-3)   # standing still: the feet no longer move
    assert abs(obs.base_pos[0, 2] - 0.74) < 0.01
    assert set(names.LEG_JOINTS) == set(r.worker.joint_names)


def test_steps_stay_below_max_walk_height_and_rise_once_standing():
    """A height command above ``max_walk_height`` with a velocity: the pelvis walks at the limit (higher,
    walking fell in 72 % of mobile retargeting episodes) and rises to the command once the feet stand."""
    r = _Walker()
    w = r.worker
    stepping_h = []
    r.run(6.0, lambda t: [0.2 if 0.5 <= t < 3.0 else 0.0, 0.0, 0.0, 0.76],
          lambda t: stepping_h.append(w.h_ref[0]) if w.stepping(1)[0] else None)
    assert not r.fell.any()
    assert stepping_h and 0.74 <= max(stepping_h) <= w.config.max_walk_height + 1e-9
    assert not w.stepping(1)[0] and w.h_ref[0] == pytest.approx(0.76)
    with pytest.raises(ValueError, match="max_walk_height"):
        ModelBasedWorker(ModelBasedConfig(walking=True, min_walk_height=0.75, max_walk_height=0.74))


@pytest.mark.parametrize("pause", [0.3, 0.7])
def test_walking_again_while_stopping(pause):
    """A short zero command at 0.1 m/s makes the gait plan its stop. After 0.3 s the command is back during the
    stopping step: walking resumes at its touchdown with the slow first weight shift of a start (with the
    normal 0.1 s one it fell ~1.5 s later, for pauses of 0.2-0.6 s at 0.1 m/s and 0.8-1.0 s at 0.2 m/s).
    After 0.7 s it is back in the final double support: the steps go on alternating from the current ZMP
    (restarting like from standing swung the foot that had just landed, and fell)."""
    r = _Walker()
    stopped, x_back = [], []

    def watch(t):
        if 3.0 < t < 3.0 + pause and r.worker.walk_cmd[0, 0] == 0.0:
            stopped.append(t)
        if abs(t - (3.0 + pause)) < 1e-9:
            x_back.append(r.obs.base_pos[0, 0])

    r.run(6.0, lambda t: [0.1 if 1.0 <= t < 3.0 or t >= 3.0 + pause else 0.0, 0.0, 0.0, 0.74], watch)
    assert stopped                                  # the velocity did reach zero: a stop was planned
    assert not r.fell.any() and r.worker.loco.walking[0]
    assert r.obs.base_pos[0, 0] - x_back[0] > 0.1    # and it walked on afterwards


def test_restart_mid_step_stands_again():
    """Resetting an environment while it walks (a batch of retargeting episodes ending) starts it standing:
    both feet loaded, no CoM velocity reference (before, every episode after a walking one fell at ~1 s)."""
    r = _Walker(2, seeds=[0, 1])
    r.run(2.3, np.array([[0.2, 0.0, 0.0, 0.74]] * 2))
    assert not r.fell.any()
    assert r.worker.loco.walking.all() and (r.worker.support.min(axis=1) < 1e-3).any()   # a foot is in the air
    r.restart([2, 3])
    np.testing.assert_array_equal(r.worker.support, 0.5)
    r.run(2.5, np.array([[0.0, 0.0, 0.0, 0.74]] * 2))
    assert not r.fell.any()


def test_squat_command_waits_until_the_last_step_has_ended():
    """A zero-velocity squat command arriving mid-walk: the feet finish their steps at the walking height
    (squatting on one foot fell in 5 of 32 static retargeting episodes), then the pelvis goes down."""
    r = _Walker()
    w = r.worker
    assert not w.stepping(1).any() and not ModelBasedWorker().stepping(3).any()
    after = []

    def check(t):
        np.testing.assert_array_equal(w.stepping(1), w.loco.walking)
        if t >= 2.5 and w.stepping(1)[0]:
            after.append(w.h_ref[0])

    r.run(6.0, lambda t: [0.2 if 1.0 <= t < 2.5 else 0.0, 0.0, 0.0, 0.74 if t < 2.5 else 0.5], check)
    assert not r.fell.any()
    assert len(after) > 5                              # the gait did run on after the command went to zero
    assert min(after) >= 0.74 - 1e-9                   # no lowering while the feet still step
    assert not w.stepping(1)[0]
    assert abs(r.obs.base_pos[0, 2] - 0.5) < 0.03       # and the squat followed once it stood


def _rel(yaw, v):
    c, s = np.cos(yaw), np.sin(yaw)
    return np.array([c * v[0] + s * v[1], -s * v[0] + c * v[1]])


def test_lateral_steps_never_bring_the_feet_closer_than_min_width():
    params = GaitParams(single_support=0.5, min_width=0.16)   # nominal narrow width at vy 0.15 would be 0.147
    g = EnvGait.standing(params, FEET.copy())
    widths = []
    for _ in range(300):
        g.advance(np.array([0.0, 0.15, 0.0]))
        if g.touchdown is not None:
            widths.append(_rel(g.center[2], g.feet[0, :2] - g.feet[1, :2])[1])
            g.replan(np.array([0.0, 0.15, 0.0]))
    assert len(widths) >= 8
    assert min(widths) >= 0.16 - 1e-9
    assert g.center[1] > 0.6                  # still walks left at ~0.15 m/s (6 s)


def test_turning_centre_follows_the_arc():
    # (vx, vyaw) constant: each step moves the centre by vx T along its end-of-step heading, so the centres
    # lie on the circle of radius vx / vyaw whose tangent at the start is turned by half a step's turn
    params = GaitParams()
    g = EnvGait.standing(params, FEET.copy())
    cmd = np.array([0.3, 0.0, 0.4])
    g.start(cmd)
    c0 = g.center.copy()
    for _ in range(400):
        g.advance(cmd)
        if g.touchdown is not None:
            g.replan(cmd)
    c, yaw = g.center, g.center[2] - c0[2]
    half = 0.5 * 0.4 * params.step_period
    radius = 0.3 * params.step_period / (2.0 * np.sin(half))      # circumscribed circle of the step polygon
    arc = radius * np.array([np.sin(yaw), 1.0 - np.cos(yaw)])
    exact = c0[:2] + np.array([[np.cos(half), -np.sin(half)], [np.sin(half), np.cos(half)]]) @ arc
    assert yaw > 2.0
    assert np.linalg.norm(c[:2] - exact) < 0.01


def test_capture_step_moves_the_real_landing_not_the_plan():
    params = GaitParams()
    g = EnvGait.standing(params, FEET.copy())
    cmd = np.array([0.2, 0.0, 0.0])
    g.start(cmd)
    while g.swing_phase() is None:                 # first double support
        g.advance(cmd)
    side = g.swing_phase()[0]
    planned = g.phases[0].target.copy()
    while g.touchdown is None:
        g.steer(np.array([0.0, 0.06 if side == 0 else -0.06]))  # lateral DCM error towards the swing side
        g.advance(cmd)
    moved = g.feet[side, :2] - planned[:2]
    # 6 cm error, 2 cm left to the ankles -> about 4 cm wider (low-passed, frozen for the last 15 % of the swing)
    assert 0.03 < abs(moved[1]) < 0.04 + 1e-9 and abs(moved[0]) < 1e-9
    assert np.sign(moved[1]) == (1 if side == 0 else -1)
    assert np.allclose(g.offset[side], moved)
    g.replan(cmd)
    # the next double support moves the planned ZMP onto the *planned* landing, not the real one
    ds = g.phases[0]
    assert ds.swing is None and np.allclose(ds.zmp1, planned[:2])
    assert np.allclose(g.planned_feet()[side, :2], planned[:2])
    g.steer(np.array([1.0, 1.0]))                  # no swing in progress: ignored
    assert np.allclose(g._adjust, 0.0)


def test_capture_step_is_clipped():
    g = EnvGait.standing(GaitParams(), FEET.copy())
    cmd = np.array([0.1, 0.0, 0.0])
    g.start(cmd)
    while g.swing_phase() is None:
        g.advance(cmd)
    side = g.swing_phase()[0]
    planned = g.phases[0].target.copy()
    while g.touchdown is None:
        g.steer(np.array([1.0, 0.0]))
        g.advance(cmd)
    assert g.feet[side, 0] - planned[0] == pytest.approx(GaitParams().max_adjust[0], abs=2e-3)


def test_swing_path_is_min_jerk_with_a_fixed_landing_and_smooth_when_re_aimed():
    from trajbooster_g1.workers.model_based.swing import SwingPath

    dt, start, landing = 0.02, np.zeros(3), np.array([0.3, 0.05, 0.2])
    path = SwingPath(start, 0.04, 0.36)
    for k in range(1, 21):
        pos = path.advance(dt, landing)
        s = min(max((k * dt - 0.04) / 0.32, 0.0), 1.0)
        assert np.allclose(pos, start + s ** 3 * (10 - 15 * s + 6 * s * s) * landing, atol=1e-9)
    # a landing that moves mid-swing: position, velocity and acceleration stay continuous
    path = SwingPath(start, 0.04, 0.36)
    acc = []
    for k in range(1, 21):
        path.advance(dt, landing + (np.array([0.0, 0.05, 0.0]) if k >= 8 else 0.0))
        acc.append(path.acc.copy())
    assert np.allclose(path.pos, landing + [0.0, 0.05, 0.0]) and np.allclose(path.vel, 0.0)
    # per tick the acceleration changes by jerk * dt only (~3.5 m/s^2 here); moving the end of a min-jerk
    # profile instead would jump the position by ~1 cm in one tick (acceleration ~50 m/s^2)
    assert np.abs(np.diff(np.array(acc)[:17, 1])).max() < 5.0


def test_momentum_term_keeps_the_zmp_under_the_com_when_an_arm_accelerates():
    """The CoM-acceleration shift of ``momentum_gain`` (:func:`momentum_acceleration`) takes the angular-momentum
    part out of the ZMP of the inverse-dynamics wrench of a standing robot whose shoulder accelerates: what is
    left is the linear part, ``c - (z / g) c''`` with the CoM acceleration the arm causes."""
    import pinocchio as pin

    from trajbooster_g1.workers.model_based.leg_ik import LegIK

    ik = LegIK(1, np.ones(18))
    m = ik.model
    shoulder = m.joints[m.getJointId("left_shoulder_pitch_joint")].idx_v
    ik.a[0, shoulder] = 30.0                 # rad/s^2, from rest
    q = ik.q[0]
    dl = ik.angular_momentum_rate(np.array([0]))[0]
    com = pin.centerOfMass(m, ik.data, q)
    floor = min(pin.updateFramePlacement(m, ik.data, f).translation[2] for f in ik.sole_ids)
    z = com[2] - floor
    assert abs(dl[1]) > 1.0                  # the arm's pitch swing is a real moment (Nm)

    def zmp(acc_xy):
        grav = m.gravity.linear.copy()
        m.gravity.linear = grav - np.array([acc_xy[0], acc_xy[1], 0.0])
        try:
            tau = pin.rnea(m, ik.data, q, np.zeros(m.nv), ik.a[0])
        finally:
            m.gravity.linear = grav
        f, n = tau[:3], tau[3:6]              # base wrench (the base frame is aligned with the world here)
        o = q[:3] - np.array([0.0, 0.0, floor])
        return np.array([o[0] - (n[1] + o[2] * f[0]) / f[2], o[1] + (n[0] - o[2] * f[1]) / f[2]])

    com_acc = ik.data.dhg.linear / ik.mass                          # left by angular_momentum_rate
    linear = com[:2] - z / 9.81 * com_acc[:2]
    shift = momentum_acceleration(dl[None], ik.mass, np.array([z]))[0]
    moment_part = np.linalg.norm(zmp(np.zeros(2)) - linear)
    assert moment_part > 0.005                                          # the swing's moment moves the ZMP
    # what is left comes from the vertical CoM acceleration (f_z is not m g) the linear ZMP leaves out
    assert np.linalg.norm(zmp(shift) - linear) < 0.2 * moment_part
    assert np.linalg.norm(zmp(-shift) - linear) > 1.8 * moment_part     # the opposite sign doubles it


def test_walks_with_upper_body_dynamics_and_fast_arm_motion():
    from trajbooster_g1.workers.model_based.arm_motion import RandomArmTargets

    r = _Walker(seeds=[3], upper_body_dynamics=True, momentum_gain=0.5)
    arms = RandomArmTargets([3], period=1.0, fraction=0.5)
    moved = []

    def each(t):
        r.sim.set_targets(arms(t + r.sim.dt), joint_names=names.ARM_JOINTS)
        v = r.worker.ik.v[0, [r.worker.ik.model.joints[r.worker.ik.model.getJointId(n)].idx_v
                              for n in names.ARM_JOINTS]]
        moved.append(np.abs(v).max())

    r.run(5.0, lambda t: [0.2 if t >= 1.0 else 0.0, 0.0, 0.0, 0.74], each)
    assert not r.fell.any()
    assert r.obs.base_pos[0, 0] > 0.4
    assert max(moved) > 0.5                 # the feed-forward saw the arms move (rad/s)


def test_walking_ik_takes_the_upper_body_from_the_targets():
    import dataclasses

    r = _Walker()
    cmd = np.array([[0.2, 0.0, 0.0, 0.74]])
    r.run(2.0, cmd)
    w, obs = r.worker, r.obs
    assert w.loco.walking[0]
    cols = r.sim.joint_index(names.ARM_JOINTS)
    target = obs.joint_target.copy()
    target[:, cols] += 0.4
    ik_cols = w.ik.q_index(names.ARM_JOINTS)
    for _ in range(40):                                  # the low-pass (upper_body_filter) settles
        w.act(dataclasses.replace(obs, joint_target=target), cmd, r.sim.dt)
    assert np.allclose(w.ik.q[0, ik_cols], target[0, cols], atol=1e-3)
    assert not np.allclose(w.ik.q[0, ik_cols], obs.joint_pos[0, cols], atol=0.1)
    with pytest.raises(ValueError, match="joint_target"):
        w.act(dataclasses.replace(obs, joint_target=None), cmd, r.sim.dt)
    m = _Walker(upper_body_input="measured")
    m.run(2.0, cmd)
    for _ in range(40):
        m.worker.act(dataclasses.replace(m.obs, joint_target=None), cmd, m.sim.dt)
    assert np.allclose(m.worker.ik.q[0, ik_cols], m.obs.joint_pos[0, cols], atol=1e-3)


def test_attitude_feedback_turns_only_the_supporting_hip():
    import dataclasses

    import pinocchio as pin

    from trajbooster.core.rotations import matrix_to_quat
    from trajbooster_g1.workers.model_based.leg_ik import rot_z

    r = _Walker()
    r.run(2.0, np.array([[0.2, 0.0, 0.0, 0.74]]))
    w = r.worker
    assert w.config.attitude_feedback and w.loco.walking[0]
    # the measured pelvis pitched 0.1 rad further than the IK's
    r_ik = pin.XYZQUATToSE3(w.ik.q[0, :7]).rotation
    heading = rot_z(w.heading[0])
    pitch = heading @ pin.exp3(np.array([0.0, 0.1, 0.0])) @ heading.T
    obs = dataclasses.replace(r.obs, base_quat=matrix_to_quat(pitch @ r_ik)[None])
    out = w._attitude_correction(obs, np.array([[True, False]]))
    hip_pitch = [names.LEG_JOINTS.index(f"{s}_hip_pitch_joint") for s in names.SIDES]
    assert out[0, hip_pitch[0]] == pytest.approx(w.config.attitude_gain * 0.1, abs=1e-6)
    assert np.allclose(out[0, 6:], 0.0)                     # the swing leg is left alone


def test_attitude_feedback_of_many_envs_matches_pinocchio_per_env():
    """The batched attitude correction equals, env by env, the hip offsets from Pinocchio's own rotation log of
    the measured pelvis against the IK's, in each env's heading frame; standing envs get none."""
    import dataclasses

    import pinocchio as pin

    from trajbooster.core.rotations import quat_to_matrix
    from trajbooster_g1.workers.model_based.leg_ik import rot_z

    n, rng = 4, np.random.default_rng(2)
    sim = VecSim(n)
    obs = sim.reset()
    w = ModelBasedWorker(ModelBasedConfig(walking=True))
    w.reset(n, obs=obs)
    quat = rng.normal(size=(n, 4))
    quat /= np.linalg.norm(quat, axis=1, keepdims=True)
    obs = dataclasses.replace(obs, base_quat=quat)
    for i in range(n):
        w.ik.q[i, 3:7] = pin.Quaternion(pin.exp3(rng.normal(0.0, 0.3, 3))).coeffs()   # xyzw
    w.heading[:] = rng.uniform(-np.pi, np.pi, n)
    w.loco.walking[:] = [True, False, True, True]
    on = np.array([[True, False], [True, True], [False, True], [True, True]])
    out = w._attitude_correction(obs, on)
    c = w.config
    hips = [[names.LEG_JOINTS.index(f"{s}_hip_{a}_joint") for a in ("pitch", "roll", "yaw")] for s in names.SIDES]
    for i in range(n):
        expected = np.zeros(12)
        if w.loco.walking[i]:
            r_ik = pin.XYZQUATToSE3(w.ik.q[i, :7]).rotation
            e = rot_z(w.heading[i]).T @ pin.log3(quat_to_matrix(quat[i]) @ r_ik.T)
            for s in range(2):
                expected[hips[s]] = (c.attitude_gain if on[i, s] else c.attitude_swing_gain) * e[[1, 0, 2]]
        assert np.allclose(out[i], expected, atol=1e-12), i


def test_counter_rotation_rate_and_tilt_in_the_heading_frame():
    from trajbooster_g1.workers.model_based.counter_rotation import counter_rotation_rate, tilted
    from trajbooster_g1.workers.model_based.leg_ik import rot_z

    inertia = np.tile(2.0 * np.eye(3), (2, 1, 1))
    momentum = np.array([[1.0, 0.0, 0.5], [1.0, 0.0, 0.5]])       # about world x (and z, ignored)
    rate = counter_rotation_rate(momentum, inertia, np.array([0.0, np.pi / 2]), gain=2.0)
    assert np.allclose(rate[0], [-1.0, 0.0, 0.0])                   # against the momentum, no yaw
    assert np.allclose(rate[1], [0.0, 1.0, 0.0])                    # world -x is the heading frame's +y
    heading = rot_z(np.array([0.3]))
    assert np.array_equal(tilted(heading, np.zeros((1, 3))), heading)
    rot = tilted(heading, np.array([[0.1, 0.0, 0.0]]))[0]
    assert np.degrees(np.arccos(rot[2, 2])) == pytest.approx(np.degrees(0.1))
    assert np.arctan2(rot[1, 0], rot[0, 0]) == pytest.approx(0.3)   # the heading is unchanged


def test_pelvis_counter_rotates_against_a_swinging_arm():
    """A shoulder swinging while walking turns the IK's pelvis the other way by ``dt * gain * I^-1 L``, the
    IK follows it, and the tilt leaks back to level once the arm is still."""
    import pinocchio as pin

    from trajbooster.core.rotations import to_heading_frame
    from trajbooster_g1.workers.model_based.leg_ik import rot_z

    r = _Walker(counter_rotation_gain=2.0)
    r.run(2.0, np.array([[0.2, 0.0, 0.0, 0.74]]))
    w, dt = r.worker, r.sim.dt
    assert w.loco.walking[0] and np.abs(w.counter_rot[0]).max() < 0.02    # arms still: nearly level
    m = w.ik.model
    shoulder = m.joints[m.getJointId("left_shoulder_pitch_joint")].idx_v
    w.ik.v[0, shoulder] = 4.0                                   # rad/s
    momentum, inertia = w.ik.upper_body_momentum(np.array([0]))
    omega = np.linalg.solve(inertia[0], momentum[0])
    before = w.counter_rot[0].copy()
    w.act(r.obs, np.array([[0.2, 0.0, 0.0, 0.74]]), dt)
    step = w.counter_rot[0] - before * (1 - dt / w.config.counter_rotation_time)
    assert np.allclose(step[:2], -dt * 2.0 * to_heading_frame(omega[:2], w.heading[0]), rtol=0.05, atol=1e-5)
    assert abs(step[1]) > 1e-3 and step[2] == 0.0               # the arm's pitch swing turns the pelvis in pitch
    w.counter_rot[0] = [0.05, 0.0, 0.0]
    w._ik_step(np.arange(1))
    w._ik_step(np.arange(1))
    rel = rot_z(w.heading[0]).T @ pin.XYZQUATToSE3(w.ik.q[0, :7]).rotation
    assert np.arctan2(rel[2, 1], rel[2, 2]) == pytest.approx(0.05, abs=0.01)   # the IK's pelvis rolls with it
    r.run(2.0, np.array([[0.0, 0.0, 0.0, 0.74]]))
    assert np.abs(w.counter_rot[0]).max() < 0.01
    r.restart([1])
    assert np.array_equal(w.counter_rot, np.zeros((1, 3)))
    plain = _Walker(counter_rotation_gain=0.0)
    plain.run(1.5, np.array([[0.2, 0.0, 0.0, 0.74]]))
    assert np.array_equal(plain.worker.counter_rot, np.zeros((1, 3)))


def test_batched_gaits_equal_one_gait_per_env():
    """Rows of :class:`Gaits` are independent: 6 environments advanced together (random commands, capture steering,
    re-anchoring at touchdowns) match six one-environment gaits exactly."""
    from trajbooster_g1.workers.model_based.gait import Gaits
    from trajbooster_g1.workers.model_based.walking import _anchor

    rng = np.random.default_rng(3)
    n, params = 6, GaitParams()
    singles = [EnvGait.standing(params, FEET + rng.normal(0.0, 0.01, (2, 3))) for _ in range(n)]
    batch = Gaits(n, params)
    for i, g in enumerate(singles):
        batch.stand(i, g.feet)
    cmd = np.zeros((n, 3))
    landed = 0
    for t in range(600):
        if t % 37 == 0:   # new commands for some envs, zero (stop) for some of them
            ch = rng.random(n) < 0.5
            cmd[ch] = rng.uniform(-1, 1, (ch.sum(), 3)) * [0.3, 0.15, 0.4] * (rng.random((ch.sum(), 1)) < 0.7)
        off = rng.normal(0.0, 0.05, (n, 2))
        swinging = np.flatnonzero(~np.isnan(batch.swing_left()))
        assert [g.swing_phase() is not None for g in singles] == list(np.isin(np.arange(n), swinging))
        batch.steer(swinging, off[swinging])
        for i in swinging:
            singles[i].steer(off[i])
        batch.advance(cmd)
        for i, g in enumerate(singles):
            g.advance(cmd[i])
            assert (g.touchdown is not None) == (batch.touchdown[i] >= 0)
            if g.touchdown is not None:
                landed += 1
                rot, shift = _anchor(g.feet[g.touchdown], g.feet[g.touchdown] + rng.normal(0.0, 0.005, 3))
                g.transform(rot, shift)
                batch.transform(i, rot, shift)
                g.replan(cmd[i])
                batch.replan(i, cmd[i])
            assert g.walking == batch.walking[i]
            for a, b in ((g.feet, batch.feet), (g.support, batch.support), (g.lift, batch.lift),
                         (g.center, batch.center), (g.offset, batch.offset)):
                np.testing.assert_array_equal(a, b[i])
            if g.walking:
                np.testing.assert_array_equal(g.zmp_preview(), batch.zmp_previews(np.array([i]))[0])
    assert landed > 20   # the envs did walk (and re-plan) many steps
