"""The g1_hierarchical retarget model on a welded pelvis: output layout, accuracy, validity, determinism."""

from __future__ import annotations

import numpy as np
import pytest
from test_retarget_support import FIXED, registry, wrist_reference

from trajbooster.core.errors import EpisodeError
from trajbooster.core.types import JointTrajectory
from trajbooster_g1.robot import names


@pytest.fixture(scope="module")
def model():
    return registry().create("retarget", {"type": "g1_hierarchical", "num_envs": 2, "sim": FIXED,
                                          "worker": {"type": "test_stand_still"}, "hold_s": 0.2, "blend_s": 0.3})


def _hands(ep, value=0.0):
    return JointTrajectory(names.HAND_JOINTS, np.full((ep.num_frames, 14), value))


def _distinct_hands(ep):
    """Hand targets with a different value per joint (and per hand), inside the Dex-3 limits: a swapped or
    shuffled column shows."""
    from trajbooster_g1.robot import assets

    info = assets.joint_info()
    lo = np.array([info[n].lower for n in names.HAND_JOINTS])
    hi = np.array([info[n].upper for n in names.HAND_JOINTS])
    frac = 0.2 + 0.04 * np.arange(14)  # 0.20 .. 0.72 of the way from the lower to the upper limit
    return JointTrajectory(names.HAND_JOINTS, np.repeat((lo + frac * (hi - lo))[None], ep.num_frames, 0))


def test_contract_episode_is_tracked_at_the_source_rate(model):
    ep = model.contract_episode()
    hands = _distinct_hands(ep)
    out = model.retarget([ep], [hands], [3])[0]
    assert out.ok and out.reason is None
    np.testing.assert_array_equal(out.timestamps, ep.timestamps)
    assert out.state.shape == (ep.num_frames, 47) and out.state.dtype == np.float32
    assert out.action.shape == (ep.num_frames, 32) and out.action.dtype == np.float32
    assert out.action_layout.group("base").names == ("vx", "vy", "vyaw", "height")
    assert [g.name for g in out.state_layout.groups] == ["left_arm", "right_arm", "left_hand", "right_hand",
                                                         "legs", "base_pose"]
    np.testing.assert_allclose(out.ee_target_pos, ep.ee_pos, atol=1e-9)
    assert out.pos_err.mean() < 0.01 and out.pos_err.max() < 0.02
    assert np.rad2deg(out.rot_err.mean()) < 2.0
    # achieved wrist = FK of the recorded state: pos_err is the distance to the target
    np.testing.assert_allclose(out.pos_err, np.linalg.norm(out.ee_pos - out.ee_target_pos, axis=-1), atol=1e-12)
    # every hand target reaches the action column of its own name
    for j, name in enumerate(names.HAND_JOINTS):
        assert out.action[-1, out.action_layout.index(name)] == pytest.approx(hands.positions[-1, j], abs=1e-6), name
    # arm targets sit in the columns of their names: the measured joints of those names (state, read from the
    # simulator by name) follow them, while the two arms' targets differ by far more than that
    arm = names.ARM_JOINTS
    target = out.action[-10:, out.action_layout.indices(arm)]
    measured = out.state[-10:, out.state_layout.indices(arm)]
    assert np.abs(target - measured).max() < 0.04  # 0.021 rad measured
    left, right = target[:, :7], target[:, 7:]
    assert np.abs(left - right).max() > 0.1  # 0.199 rad: swapped columns would break the bound above
    pose = out.state[:, out.state_layout.slice("base_pose")]
    np.testing.assert_allclose(pose[:, :3], [[0, 0, names.NOMINAL_PELVIS_HEIGHT]] * ep.num_frames, atol=1e-6)


def test_batched_equals_alone_and_seeded(model):
    ep = model.contract_episode()
    ep2 = ep.replace(episode_id="other", ee_pos=ep.ee_pos + [0.02, 0.0, -0.02])
    both = model.retarget([ep, ep2], [_hands(ep), _hands(ep2)], [5, 6])
    alone = model.retarget([ep2], [_hands(ep2)], [6])[0]
    assert [o.episode_id for o in both] == [ep.episode_id, "other"]
    np.testing.assert_allclose(both[1].state, alone.state, atol=1e-6)
    np.testing.assert_allclose(both[1].pos_err, alone.pos_err, atol=1e-9)


def test_unreachable_target_is_invalid_with_a_reason(model):
    ep = model.contract_episode()
    far = ep.ee_pos.copy()
    far[10:, 0] += [0.5, 0.3, 0.0]  # left wrist 58 cm away: beyond the arm, base welded
    out = model.retarget([ep.replace(ee_pos=far)], [_hands(ep)], [1])[0]
    assert not out.ok and not out.valid[-1] and out.valid[0]
    assert "left wrist" in out.reason and ("target too far" in out.reason or "joint limits" in out.reason)
    # the reason gives the clip's own time and frame (the first frame out of reach), not the simulation time,
    # which also counts the 0.5 s hold and blend before the clip
    first = int(np.argmax(~out.valid))
    assert first >= 10
    clip_t = float(ep.timestamps[first] - ep.timestamps[0])
    assert f"at clip time {clip_t:.2f} s, frame {first} " in out.reason, out.reason


def test_fall_reason_gives_clip_and_simulation_time():
    from trajbooster_g1.retarget.env import HierarchicalEnv

    class Ref:
        source_times = np.array([0.5, 0.6])

    env = HierarchicalEnv.__new__(HierarchicalEnv)
    env.sim = type("S", (), {"dt": 0.02})()
    env.k, env.refs = np.array([40]), [Ref()]
    assert env.when(0) == "clip time 0.30 s (simulation time 0.80 s)"
    env.k = np.array([10])
    assert "during the hold and blend" in env.when(0)


@pytest.mark.parametrize("drift", [(0.0, 0.8, 0.0), (0.0, 0.0, 0.8)], ids=["left", "up"])
def test_invalid_reason_says_joint_limits_exactly_when_an_arm_target_is_at_one(model, drift):
    """The left wrist target drifts 0.8 m away over the episode (to the left: the shoulder roll runs into its
    limit; upwards: the arm is just too short). The reason names joint limits exactly when, at the first invalid
    frame, an arm target of the action (by name) is within the model's limit_tolerance of its URDF limit."""
    from trajbooster_g1.robot import assets

    ep = model.contract_episode()
    far = ep.ee_pos.copy()
    far[:, 0] += np.linspace(0.0, 1.0, ep.num_frames)[:, None] * np.array(drift)
    out = model.retarget([ep.replace(ee_pos=far)], [_hands(ep)], [1])[0]
    assert not out.ok
    i = int(np.argmax(~out.valid))
    info = assets.joint_info()
    arm = out.action[i, out.action_layout.indices(names.ARM_JOINTS)]
    margin = np.minimum(arm - [info[n].lower for n in names.ARM_JOINTS], [info[n].upper for n in names.ARM_JOINTS] - arm)
    at_limit = bool(margin.min() < model.config.limit_tolerance)
    assert at_limit == (drift[1] > 0)  # the two cases do differ
    assert out.reason.startswith("joint limits" if at_limit else "target too far"), out.reason


def test_bad_episode_raises_naming_the_field(model):
    ep = model.contract_episode()
    bad = ep.ee_quat.copy()
    bad[3, 1] = [2.0, 0, 0, 0]
    with pytest.raises(EpisodeError) as err:
        model.retarget([ep.replace(ee_quat=bad)], [_hands(ep)], [0])
    assert err.value.field == "ee_quat" and err.value.episode == ep.episode_id
    with pytest.raises(EpisodeError, match="hands"):
        model.retarget([ep], [JointTrajectory(names.HAND_JOINTS, np.zeros((3, 14)))], [0])


def test_config_defaults_and_registry():
    from trajbooster_g1.retarget import G1HierarchicalConfig

    cfg = registry().parse_config("retarget", {"type": "g1_hierarchical", "worker": {"type": "test_stand_still"}})
    assert isinstance(cfg, G1HierarchicalConfig) and cfg.manager.type == "planner"
    with pytest.raises(ValueError, match="known"):
        registry().parse_config("retarget", {"type": "g1_hierarchical", "manager": {"type": "nope"},
                                             "worker": {"type": "test_stand_still"}})


def test_render_replays_the_episode(model):
    ep = model.contract_episode()
    ep = ep.replace(timestamps=ep.timestamps[:3], ee_pos=ep.ee_pos[:3], ee_quat=ep.ee_quat[:3],
                    closure=ep.closure[:3], clipped=ep.clipped[:3])
    out = model.retarget([ep], [_hands(ep)], [0])[0]
    frames = model.render(out, height=48, width=64)
    assert frames.shape == (3, 48, 64, 3) and frames.dtype == np.uint8 and frames.std() > 1.0


def test_walking_commands_respect_the_workers_walk_height():
    from trajbooster_g1.retarget.env import HierarchicalEnv
    from trajbooster_g1.sim import SimConfig

    reg = registry()
    worker = reg.create("g1.worker", {"type": "model_based", "walking": True, "min_walk_height": 0.7})
    env = HierarchicalEnv(1, SimConfig(), reg.create("g1.arm_ik", {"type": "dls"}), worker)
    cmd = np.array([[0.2, 0.0, 0.0, 0.5], [0.01, 0.0, 0.0, 0.5], [0.0, 0.1, 0.0, 0.75]])
    out = env.feasible(cmd)
    np.testing.assert_allclose(out, [[0.2, 0.0, 0.0, 0.7], [0.0, 0.0, 0.0, 0.5], [0.0, 0.1, 0.0, 0.75]])
    worker.check_command(out)
    stand = reg.create("g1.worker", {"type": "test_stand_still"})
    env2 = HierarchicalEnv(1, SimConfig(**FIXED), reg.create("g1.arm_ik", {"type": "dls"}), stand)
    np.testing.assert_array_equal(env2.feasible(cmd), cmd)


def test_waist_roll_and_pitch_are_held_while_walking():
    from trajbooster_g1.retarget.env import HierarchicalEnv
    from trajbooster_g1.sim import SimConfig

    reg = registry()
    worker = reg.create("g1.worker", {"type": "model_based", "walking": True})
    env = HierarchicalEnv(2, SimConfig(), reg.create("g1.arm_ik", {"type": "dls", "waist": "all"}), worker)
    env.reset([0, 1], [0, 1])
    pos, quat = env.obs.ee_pos.copy(), env.obs.ee_quat.copy()
    pos[:, :, 2] -= 0.25  # low targets: a free waist bends to reach them
    ref = wrist_reference(np.repeat(pos[:, None], 50, 1)[0], np.repeat(quat[:, None], 50, 1)[0])
    env.begin([0, 1], [ref, ref])
    cols = [env.arm_ik.joint_names.index(j) for j in ("waist_roll_joint", "waist_pitch_joint")]
    start = env.arm_ik.solver.q[:, cols].copy()
    for _ in range(10):  # env 0 walks in place, env 1 stands
        env.step(np.array([[0.0, 0.0, 0.2, 0.74], [0.0, 0.0, 0.0, 0.74]]))
    q = env.arm_ik.solver.q[:, cols]
    assert np.array_equal(q[0], start[0]) and np.abs(q[1] - start[1]).max() > 1e-3


def test_waist_stays_held_while_the_worker_still_steps_after_a_zero_command():
    """The last steps after the command went to zero are still on one foot: the hold follows
    :meth:`WorkerBase.stepping`, not only the command."""
    from test_retarget_support import StandStillConfig, StandStillWorker

    from trajbooster_g1.retarget.env import HierarchicalEnv
    from trajbooster_g1.sim import SimConfig

    class StillStepping(StandStillWorker):
        def stepping(self, num_envs):
            return np.arange(num_envs) == 0      # env 0 is finishing its steps

    reg = registry()
    worker = StillStepping(StandStillConfig())
    env = HierarchicalEnv(2, SimConfig(**FIXED), reg.create("g1.arm_ik", {"type": "dls", "waist": "all"}), worker)
    env.reset([0, 1], [0, 1])
    pos, quat = env.obs.ee_pos.copy(), env.obs.ee_quat.copy()
    pos[:, :, 2] -= 0.25
    ref = wrist_reference(np.repeat(pos[:, None], 50, 1)[0], np.repeat(quat[:, None], 50, 1)[0])
    env.begin([0, 1], [ref, ref])
    cols = [env.arm_ik.joint_names.index(j) for j in ("waist_roll_joint", "waist_pitch_joint")]
    start = env.arm_ik.solver.q[:, cols].copy()
    for _ in range(10):
        env.step(np.array([[0.0, 0.0, 0.0, names.NOMINAL_PELVIS_HEIGHT]] * 2))
    q = env.arm_ik.solver.q[:, cols]
    assert np.array_equal(q[0], start[0]) and np.abs(q[1] - start[1]).max() > 1e-3


def test_export_waist_adds_the_solved_waist_to_state_and_action():
    model = registry().create("retarget", {"type": "g1_hierarchical", "num_envs": 1, "sim": FIXED, "export_waist": True,
                                           "worker": {"type": "test_stand_still"}, "hold_s": 0.2, "blend_s": 0.3})
    ep = model.contract_episode()
    low = ep.replace(ee_pos=ep.ee_pos + [0.0, 0.0, -0.15])  # lower wrists: the waist bends to reach them
    out = model.retarget([low], [_hands(low)], [2])[0]
    assert out.state.shape == (ep.num_frames, 50) and out.action.shape == (ep.num_frames, 35)
    assert [g.name for g in out.action_layout.groups] == ["left_arm", "right_arm", "left_hand", "right_hand",
                                                          "waist", "base"]
    assert out.state_layout == model.state_layout and out.action_layout == model.action_layout
    waist_action = out.action[:, out.action_layout.slice("waist")]
    waist_state = out.state[:, out.state_layout.slice("waist")]
    assert np.abs(waist_action[-1]).max() > 0.02  # the IK moved the waist ...
    np.testing.assert_allclose(waist_state[-1], waist_action[-1], atol=0.02)  # ... and the servos followed
    np.testing.assert_allclose(waist_state, out.extras["waist"], atol=1e-6)


def test_export_waist_puts_only_the_solved_waist_joints_in_the_action():
    """A yaw-only IK: the state holds all three waist joints, the action only the yaw it solves."""
    model = registry().create("retarget", {"type": "g1_hierarchical", "num_envs": 1, "sim": FIXED, "export_waist": True,
                                           "arm_ik": {"type": "dls", "waist": "yaw"},
                                           "worker": {"type": "test_stand_still"}, "hold_s": 0.2, "blend_s": 0.3})
    ep = model.contract_episode()
    side = ep.replace(ee_pos=ep.ee_pos + [0.0, 0.12, 0.0])  # both wrists to the left: the waist turns
    out = model.retarget([side], [_hands(side)], [2])[0]
    assert out.action.shape == (ep.num_frames, 33) and out.state.shape == (ep.num_frames, 50)
    assert list(out.action_layout.group("waist").names) == ["waist_yaw_joint"]
    assert out.action_layout == model.action_layout
    yaw_state = out.state[:, out.state_layout.index("waist_yaw_joint")]
    yaw_action = out.action[:, out.action_layout.index("waist_yaw_joint")]
    assert yaw_action[-1] > 0.02                               # turned left, towards the targets
    np.testing.assert_allclose(yaw_state[-1], yaw_action[-1], atol=0.02)


def _moving_wrist_error(velocity_feedforward: float) -> float:
    """Mean wrist error (m) over the last second of a 2 s figure the wrists draw at ~0.3 m/s (welded pelvis)."""
    from trajbooster_g1.retarget.env import HierarchicalEnv
    from trajbooster_g1.sim import SimConfig

    reg = registry()
    env = HierarchicalEnv(1, SimConfig(**FIXED), reg.create("g1.arm_ik", {"type": "dls", "iterations_per_step": 1}),
                          reg.create("g1.worker", {"type": "test_stand_still"}),
                          velocity_feedforward=velocity_feedforward)
    env.reset([0], [0])
    steps = 100
    t = np.arange(steps) * env.dt
    pos = np.repeat(env.obs.ee_pos[0][None], steps, 0)
    pos[:, :, 0] += 0.06 * np.sin(2 * np.pi * 0.8 * t)[:, None]
    pos[:, :, 2] += 0.05 * (1 - np.cos(2 * np.pi * 0.8 * t))[:, None]
    quat = np.repeat(env.obs.ee_quat[0][None], steps, 0)
    env.begin([0], [wrist_reference(pos, quat, env.dt)])
    err = []
    for k in range(steps - 1):
        obs = env.step(np.array([[0.0, 0.0, 0.0, names.NOMINAL_PELVIS_HEIGHT]]))
        if k >= steps // 2:
            err.append(np.linalg.norm(obs.ee_pos[0] - pos[env.k[0]], axis=-1).mean())
    return float(np.mean(err))


def test_arm_velocity_feedforward_cuts_the_lag_behind_moving_targets():
    without, with_ff = _moving_wrist_error(0.0), _moving_wrist_error(0.5)
    assert with_ff < 0.85 * without, (with_ff, without)


def test_velocity_feedforward_settings_are_checked():
    from trajbooster_g1.retarget.env import HierarchicalEnv
    from trajbooster_g1.sim import SimConfig

    reg = registry()
    for kw in ({"velocity_feedforward": -0.1}, {"velocity_filter": 0.0}, {"velocity_filter": 1.5}):
        with pytest.raises(ValueError, match="velocity_"):
            HierarchicalEnv(1, SimConfig(**FIXED), reg.create("g1.arm_ik", {"type": "dls"}),
                            reg.create("g1.worker", {"type": "test_stand_still"}), **kw)


def test_targets_follow_each_reference_by_name_and_clamp_at_its_end():
    """Wrist and hand targets of three environments: a short reference that sets two hand joints, a longer one
    without hands, and none (wrists held where they are, hands kept); steps past a reference's end hold its
    last step; a new reference for an environment is picked up."""
    from trajbooster_g1.retarget.env import HierarchicalEnv
    from trajbooster_g1.retarget.reference import Reference
    from trajbooster_g1.sim import SimConfig

    reg = registry()
    env = HierarchicalEnv(3, SimConfig(**FIXED), reg.create("g1.arm_ik", {"type": "dls"}),
                          reg.create("g1.worker", {"type": "test_stand_still"}))
    env.reset([0, 1, 2], [0, 1, 2])
    rng = np.random.default_rng(0)
    hand = (names.HAND_JOINTS[3], names.HAND_JOINTS[9])
    short = Reference(dt=env.dt, pos=rng.normal(size=(5, 2, 3)), quat=rng.normal(size=(5, 2, 4)),
                      hands=rng.normal(size=(5, 2)), hand_names=hand, traj_start=0, source_times=np.zeros(5))
    long = wrist_reference(rng.normal(size=(9, 2, 3)), rng.normal(size=(9, 2, 4)), env.dt)
    env.begin([0, 1], [short, long])
    env.hand_target[:] = rng.normal(size=env.hand_target.shape)
    pos, quat, hands = env.targets(np.array([7, 7, 7]))
    assert np.array_equal(pos[0], short.pos[4]) and np.array_equal(quat[0], short.quat[4])   # clamped
    assert np.array_equal(pos[1], long.pos[7]) and np.array_equal(quat[1], long.quat[7])
    assert np.array_equal(pos[2], env.obs.ee_pos[2]) and np.array_equal(quat[2], env.obs.ee_quat[2])
    cols = [names.HAND_JOINTS.index(j) for j in hand]
    expected = env.hand_target.copy()
    expected[0, cols] = short.hands[4]
    assert np.array_equal(hands, expected)
    env.begin([0], [long])                                                                  # a new reference
    pos, _, hands = env.targets(np.array([2, 2, 2]))
    assert np.array_equal(pos[0], long.pos[2]) and np.array_equal(hands[0], env.hand_target[0])


def test_world_to_pelvis_matches_scipy_rotations():
    """Wrist poses in the pelvis frame: ``R_b^T (p - b)`` and ``R_b^-1 R``, against scipy's own composition."""
    from scipy.spatial.transform import Rotation

    from trajbooster.core.rotations import from_rotation, to_rotation
    from trajbooster_g1.retarget.env import world_to_pelvis

    rng = np.random.default_rng(3)
    n = 5
    base_pos, pos = rng.normal(size=(n, 3)), rng.normal(size=(n, 2, 3))
    base_quat = from_rotation(Rotation.random(n, random_state=1))
    quat = from_rotation(Rotation.random(2 * n, random_state=2)).reshape(n, 2, 4)
    rel, rel_q = world_to_pelvis(pos, quat, base_pos, base_quat)
    for i in range(n):
        rb = to_rotation(base_quat[i])
        for h in range(2):
            assert np.allclose(rel[i, h], rb.inv().apply(pos[i, h] - base_pos[i])[0], atol=1e-12)
            ref = (rb.inv() * to_rotation(quat[i, h])).as_matrix()[0]
            assert np.allclose(to_rotation(rel_q[i, h]).as_matrix()[0], ref, atol=1e-12)
