"""Manager training: labels, bounded D, every variant runs, exact resume, logs and curves."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from safetensors.torch import load_file
from test_retarget_support import FIXED, registry

from trajbooster_g1.retarget.reference import yaw_quat
from trajbooster_g1.robot.pin_model import G1Pinocchio
from trajbooster_g1.sim import VecSim
from trajbooster_g1.training import ManagerTrainer, TrainConfig
from trajbooster_g1.training.buffer import RingBuffer
from trajbooster_g1.training.labels import heuristic_labels
from trajbooster_g1.training.trajectories import TrajectoryConfig, make_reference
from trajbooster_g1.workers.base import CommandLimits

TINY = dict(num_envs=2, rollout_steps=3, stage1_rollouts=1, stage1_updates=3, da_updates=2, da_batch=16,
            epochs=1, minibatches=2, buffer_size=20, worker={"type": "test_stand_still"}, sim=FIXED,
            trajectories=TrajectoryConfig(duration_s=1.0, blend_s=0.1),
            manager={"type": "learned", "init": "random", "hidden": [16]})


def _cfg(**kw):
    registry()
    return TrainConfig(**{**TINY, **kw})


def test_mobile_reference_and_real_velocity_labels():
    obs = VecSim(1).observe()
    cfg = TrajectoryConfig(mobile=True, duration_s=8.0)
    ref = make_reference(np.random.default_rng(3), cfg, obs.ee_pos[0], obs.ee_quat[0], 0.02, G1Pinocchio())
    assert ref.base is not None and np.linalg.norm(ref.base[-1, :2]) > 0.3
    assert np.all((ref.pos[..., 2] >= 0.15) & (ref.pos[..., 2] <= 1.25))
    k = ref.traj_start + 200
    lim = CommandLimits(vx=(-0.8, 1.2), vy=(-0.5, 0.5), vyaw=(-1.0, 1.0), height=(0.3, 0.76))
    # a robot standing exactly on the path: the label is the path's own velocity over the next second
    obs_on = VecSim(1).observe()
    c, s = np.cos(ref.base[k, 2] / 2), np.sin(ref.base[k, 2] / 2)
    obs_on = obs_on.__class__(**{**obs_on.__dict__, "base_pos": np.r_[ref.base[k, :2], 0.7][None],
                                 "base_quat": np.array([[c, 0, 0, s]])})
    y = heuristic_labels([ref], np.array([k]), obs_on, 50, lim)[0]
    d = ref.base[k + 50, :2] - ref.base[k, :2]
    yaw = ref.base[k, 2]
    fwd = np.cos(yaw) * d[0] + np.sin(yaw) * d[1]
    assert y[0] == pytest.approx(np.clip(fwd, -0.8, 1.2), abs=1e-9)
    assert y[2] == pytest.approx(np.clip(ref.base[k + 50, 2] - yaw, -1, 1), abs=1e-9)
    assert y[3] == pytest.approx(ref.base[k, 3])
    # a worker that cannot walk gets zero velocity labels
    assert np.all(heuristic_labels([ref], np.array([k]), obs_on, 50, CommandLimits(height=(0.3, 0.76)))[0, :3] == 0)
    # on this moving path the drift dead zone is off: 3 cm of drift are corrected over the horizon
    assert np.hypot(*d) > 0.05
    behind = ref.base[k:k + 1, :2] - 0.03 * np.array([[np.cos(yaw), np.sin(yaw)]])
    y_behind = heuristic_labels([ref], np.array([k]), obs_on, 50, lim, behind, deadband=0.05)[0]
    assert y_behind[0] - y[0] == pytest.approx(0.03, abs=1e-9)



def test_mobile_base_paths_stand_still_first_then_start_smoothly():
    obs = VecSim(1).observe()
    cfg = TrajectoryConfig(mobile=True, duration_s=6.0, mobile_still_s=0.5)
    ref = make_reference(np.random.default_rng(5), cfg, obs.ee_pos[0], obs.ee_quat[0], 0.02, G1Pinocchio())
    still = ref.traj_start + int(round(0.5 / 0.02))
    np.testing.assert_array_equal(ref.base[:still + 1, :3], np.zeros((still + 1, 3)))  # blend + lead-in: no motion
    v = np.diff(ref.base[:, :2], axis=0) / 0.02
    assert np.abs(v[still:still + 5]).max() < 0.01        # it starts from rest (no velocity step)
    assert np.linalg.norm(ref.base[-1, :2]) > 0.2


def test_moving_path_labels_measure_the_pelvis_still_path_labels_the_feet():
    obs = VecSim(1).observe()
    lim = CommandLimits(vx=(-0.8, 1.2), vy=(-0.5, 0.5), vyaw=(-1.0, 1.0), height=(0.3, 0.76))
    moving = make_reference(np.random.default_rng(3), TrajectoryConfig(mobile=True, duration_s=8.0), obs.ee_pos[0],
                            obs.ee_quat[0], 0.02, G1Pinocchio())
    k = np.array([moving.traj_start + 200])
    yaw = moving.base[k[0], 2]
    on = dataclasses.replace(obs, base_quat=yaw_quat(np.array([yaw])))
    feet = moving.base[k, :2]                                              # the feet midpoint is on the path
    pelvis = feet - 0.04 * np.array([[np.cos(yaw), np.sin(yaw)]])          # the pelvis trails it by 4 cm
    y_feet = heuristic_labels([moving], k, on, 50, lim, feet, 0.05)[0]
    y_pelvis = heuristic_labels([moving], k, on, 50, lim, feet, 0.05, moving_xy=pelvis)[0]
    assert y_pelvis[0] - y_feet[0] == pytest.approx(0.04, abs=1e-9)     # the pelvis' lag is walked off in 1 s
    assert y_pelvis[1] == pytest.approx(y_feet[1], abs=1e-9)
    # on a still path the feet (with their dead zone) stay the measure: a pelvis off by posture is no step
    still = make_reference(np.random.default_rng(4), TrajectoryConfig(duration_s=4.0), obs.ee_pos[0],
                           obs.ee_quat[0], 0.02, G1Pinocchio())
    k = np.array([still.traj_start + 50])
    y = heuristic_labels([still], k, obs, 50, lim, still.base[:1, :2], 0.05, moving_xy=still.base[:1, :2] - 0.2)[0]
    np.testing.assert_allclose(y[:2], 0.0, atol=1e-12)


def test_label_lookahead_takes_the_paths_motion_from_further_ahead():
    obs = VecSim(1).observe()
    lim = CommandLimits(vx=(-0.8, 1.2), vy=(-0.5, 0.5), vyaw=(-1.0, 1.0), height=(0.3, 0.76))
    ref = make_reference(np.random.default_rng(3), TrajectoryConfig(mobile=True, duration_s=8.0), obs.ee_pos[0],
                         obs.ee_quat[0], 0.02, G1Pinocchio())
    k = ref.traj_start + 100
    on = ref.base[k:k + 1, :2]                                             # the robot is on the path (yaw 0)
    y0 = heuristic_labels([ref], np.array([k]), obs, 50, lim, on, 0.05)[0]
    y15 = heuristic_labels([ref], np.array([k]), obs, 50, lim, on, 0.05, lookahead_steps=15)[0]
    np.testing.assert_allclose(y0[:2], ref.base[k + 50, :2] - ref.base[k, :2], atol=1e-12)
    np.testing.assert_allclose(y15[:2], ref.base[k + 65, :2] - ref.base[k + 15, :2], atol=1e-12)
    turn = ref.base[k + 65, 2] - ref.base[k + 15, 2] + ref.base[k, 2]     # the turn ahead + the heading error now
    assert y15[2] == pytest.approx(turn, abs=1e-9)
    assert y15[3] == y0[3] == pytest.approx(ref.base[k, 3])                # the height label stays the current one


def test_labels_on_the_stance_ignore_posture_and_small_drift():
    obs = VecSim(1).observe()
    ref = make_reference(np.random.default_rng(4), TrajectoryConfig(duration_s=4.0), obs.ee_pos[0], obs.ee_quat[0],
                         0.02, G1Pinocchio())  # static: the base path stays at its start
    lim = CommandLimits(vx=(-0.8, 1.2), vy=(-0.5, 0.5), vyaw=(-1.0, 1.0), height=(0.3, 0.76))
    squat = obs.__class__(**{**obs.__dict__, "base_pos": obs.base_pos + [-0.10, 0.02, -0.2]})
    k = np.array([ref.traj_start + 50])
    assert np.abs(heuristic_labels([ref], k, squat, 50, lim)[0, :2]).max() > 0.05  # pelvis: would step
    stance = ref.base[:1, :2] + [[0.03, 0.0]]  # the feet drifted 3 cm: inside the dead zone
    np.testing.assert_allclose(heuristic_labels([ref], k, squat, 50, lim, stance, 0.05)[0, :2], 0.0, atol=1e-12)
    far = ref.base[:1, :2] + [[-0.15, 0.0]]
    assert heuristic_labels([ref], k, squat, 50, lim, far, 0.05)[0, 0] == pytest.approx(0.10, abs=1e-9)
    # heading noise of a standing robot is no turn label; a heading error beyond the dead zone is, less the zone
    turned = lambda yaw: obs.__class__(**{**obs.__dict__, "base_quat": np.array([[np.cos(yaw / 2), 0, 0, np.sin(yaw / 2)]])})  # noqa: E731
    assert heuristic_labels([ref], k, turned(0.06), 50, lim)[0, 2] == pytest.approx(-0.06, abs=1e-9)
    assert heuristic_labels([ref], k, turned(0.06), 50, lim, yaw_deadband=0.1)[0, 2] == 0.0
    assert heuristic_labels([ref], k, turned(0.3), 50, lim, yaw_deadband=0.1)[0, 2] == pytest.approx(-0.2, abs=1e-9)

def test_ring_buffer_is_bounded_and_round_trips(tmp_path):
    b = RingBuffer(5, 2)
    b.add(np.arange(14, dtype=np.float32).reshape(7, 2), np.zeros((7, 4), np.float32))
    assert b.size == 5 and set(b.arrays()[0][:, 0]) == {4, 6, 8, 10, 12}
    b.save(tmp_path / "d.npz")
    c = RingBuffer.load(tmp_path / "d.npz", 2)
    np.testing.assert_array_equal(c.arrays()[0], b.arrays()[0])
    assert c.head == b.head


@pytest.mark.parametrize(("variant", "m"), [("online_dagger", 2), ("standard_dagger", 1), ("online_learning", 1)])
def test_variants_aggregate_as_specified(tmp_path, variant, m):
    tr = ManagerTrainer(_cfg(variant=variant, aggregate_every=m, iterations=2), tmp_path)
    tr.run()
    rows = tr.rows
    agg = [r["iteration"] for r in rows[1:] if r["loss_da"] == r["loss_da"]]
    online = [r["iteration"] for r in rows[1:] if r["loss_rollout"] == r["loss_rollout"]]
    expect_agg = {"online_dagger": [2], "standard_dagger": [1, 2], "online_learning": []}[variant]
    assert agg == expect_agg
    assert online == ([] if variant == "standard_dagger" else [1, 2])
    assert rows[-1]["buffer"] <= 20
    for f in ("log.csv", "curves.png", "manager.safetensors", "checkpoint/buffer.npz", "config.json"):
        assert (tmp_path / f).is_file(), f


def test_mobile_references_must_stay_inside_the_workers_velocity_limits(tmp_path):
    from trajbooster_g1.training.trainer import check_mobile_speeds

    walk = CommandLimits(vx=(-0.3, 0.3), vy=(-0.15, 0.15), vyaw=(-0.4, 0.4), height=(0.3, 0.76))
    check_mobile_speeds(TrajectoryConfig(), walk)             # the default speeds fit the walking worker
    with pytest.raises(ValueError, match=r"max_speed: \|vy\| 0.25 .* limit 0.15"):
        check_mobile_speeds(TrajectoryConfig(max_speed=(0.25, 0.25, 0.3)), walk)
    # a worker that cannot walk gets no mobile references at all
    with pytest.raises(ValueError, match=r"\|vx\| 0.25 .* limit 0.0"):
        ManagerTrainer(_cfg(mobile_fraction=1.0), tmp_path)
    ManagerTrainer(_cfg(mobile_fraction=0.0), tmp_path)


def test_walk_gate_is_trained_on_whether_the_label_walks(tmp_path):
    tr = ManagerTrainer(_cfg(manager={"type": "learned", "init": "random", "hidden": [16], "walk_gate": True}),
                        tmp_path)
    x = np.random.default_rng(0).normal(size=(6, tr.manager.in_dim)).astype(np.float32)
    y = np.tile([0.0, 0.0, 0.0, 0.6], (6, 1)).astype(np.float32)
    y[:3, 0] = 0.2                                        # three walking labels, three standing ones
    plain = TrainConfig(**{**TINY, "gate_weight": 0.0})
    with_gate = tr._loss(x, y).item()
    tr.config = plain
    assert with_gate > tr._loss(x, y).item()              # the gate's cross-entropy is in the loss
    tr.config = _cfg(manager={"type": "learned", "init": "random", "hidden": [16], "walk_gate": True})
    for _ in range(200):
        tr._step(x, y)
    assert np.array_equal(tr.manager.predict(x.astype(np.float64))[:, 0] != 0, y[:, 0] != 0)
    from trajbooster_g1.training.ppo import PPOConfig, PPOTrainer

    with pytest.raises(ValueError, match="walk_gate"):
        PPOTrainer(PPOConfig(**{**TINY, "manager": {"type": "learned", "init": "random", "walk_gate": True}}),
                   tmp_path / "ppo")


def test_planner_expert_labels_are_the_planners_commands(tmp_path, monkeypatch):
    """With ``expert: planner`` the labels are what the planner would command in the visited states."""
    from trajbooster_g1.managers.planner import PlannerManager

    tr = ManagerTrainer(_cfg(expert="planner", iterations=1), tmp_path)
    sent = []
    act = PlannerManager.act

    def recording(self, step, obs):
        out = act(self, step, obs)
        sent.append(out.copy())
        return out

    with monkeypatch.context() as m:
        m.setattr(PlannerManager, "act", recording)
        r = tr.rollout("probe", "learner")
    assert sent and len(r.y) == sum(len(c) for c in sent)
    np.testing.assert_array_equal(r.y, np.concatenate(sent).astype(np.float32))
    tr.run()
    assert (tmp_path / "manager.safetensors").is_file()


def test_resume_reproduces_an_uninterrupted_run(tmp_path):
    full = ManagerTrainer(_cfg(iterations=3, aggregate_every=2), tmp_path / "a")
    full.run()
    part = ManagerTrainer(_cfg(iterations=1, aggregate_every=2), tmp_path / "b")
    part.run()
    resumed = ManagerTrainer(_cfg(iterations=3, aggregate_every=2), tmp_path / "b")
    resumed.run()
    assert [r["iteration"] for r in resumed.rows] == [0, 1, 2, 3]
    wa, wb = load_file(tmp_path / "a/manager.safetensors"), load_file(tmp_path / "b/manager.safetensors")
    for k in wa:
        np.testing.assert_array_equal(wa[k].numpy(), wb[k].numpy(), err_msg=k)
    assert [r["ep_cm"] for r in full.rows] == [r["ep_cm"] for r in resumed.rows]


def test_ppo_baseline_trains_resumes_and_exports_the_actor(tmp_path):
    from trajbooster_g1.managers.learned import LearnedManager, LearnedManagerConfig
    from trajbooster_g1.training.ppo import PPOConfig, PPOTrainer

    registry()
    cfg = PPOConfig(**{**TINY, "iterations": 2, "ppo_minibatches": 1})
    PPOTrainer(cfg.model_copy(update={"iterations": 1}), tmp_path / "b").run()
    resumed = PPOTrainer(cfg, tmp_path / "b")
    final = resumed.run()
    full = PPOTrainer(cfg, tmp_path / "a")
    full.run()
    assert [r["ep_cm"] for r in full.rows] == [r["ep_cm"] for r in resumed.rows]
    m = LearnedManager(LearnedManagerConfig(checkpoint=final, hidden=(16,)))
    x = np.random.default_rng(0).normal(size=(2, m.in_dim))
    import torch

    with torch.no_grad():
        xn = ((torch.from_numpy(x) - m.net.obs_mean) / m.net.obs_std).float()
        mean = resumed.policy.act_inference(xn).double().numpy()
    np.testing.assert_allclose(m.predict(x), [0.2, 0.0, 0.0, 0.55] + np.array([1.0, 0.5, 1.0, 0.25]) * mean, atol=1e-5)


def _tiny_g1_dataset(root, names_in_info=True):
    import json

    import pandas as pd

    from trajbooster_g1.robot import names

    order = list(names.HAND_JOINTS) + list(names.ARM_JOINTS)[::-1]  # not the arm order: match by name
    rows = []
    for ep in range(2):
        for f in range(40):
            q = {n: 0.0 for n in order}
            q["left_elbow_joint"] = 0.01 * f
            q["right_shoulder_pitch_joint"] = -0.3 - 0.005 * f * (ep + 1)
            rows.append({"episode_index": ep, "frame_index": f, "observation.state": [q[n] for n in order]})
    (root / "meta").mkdir(parents=True)
    (root / "data/chunk-000").mkdir(parents=True)
    feat = {"dtype": "float32", "shape": [28]} | ({"names": order} if names_in_info else {})
    (root / "meta/info.json").write_text(json.dumps({"fps": 30, "features": {"observation.state": feat}}))
    pd.DataFrame(rows).to_parquet(root / "data/chunk-000/file-000.parquet")


def test_seed_motions_from_a_g1_lerobot_dataset(tmp_path):
    from trajbooster.core.errors import EpisodeError
    from trajbooster_g1.robot import names
    from trajbooster_g1.training.seed_data import load_arm_motions

    _tiny_g1_dataset(tmp_path / "ds")
    motions, fps = load_arm_motions(tmp_path / "ds")
    assert fps == 30 and len(motions) == 2 and motions[0].shape == (40, 14)
    np.testing.assert_allclose(motions[0][:, names.ARM_JOINTS.index("left_elbow_joint")], 0.01 * np.arange(40))
    obs = VecSim(1).observe()
    cfg = TrajectoryConfig(duration_s=1.0, stand_prob=1.0, seed_dataset=tmp_path / "ds")
    robot = G1Pinocchio()
    ref = make_reference(np.random.default_rng(0), cfg, obs.ee_pos[0], obs.ee_quat[0], 0.02, robot, (motions, fps))
    # standing path: the wrists are the recorded arm poses on a pelvis at stand height
    k = ref.traj_start
    z = ref.pos[k:, :, 2] - cfg.stand_height
    lo, hi = [], []
    for m in motions:
        q = robot.make_q({n: m[0, i] for i, n in enumerate(names.ARM_JOINTS)})
        lo.append(robot.ee_poses(q)[0][:, 2])
        q = robot.make_q({n: m[-1, i] for i, n in enumerate(names.ARM_JOINTS)})
        hi.append(robot.ee_poses(q)[0][:, 2])
    assert np.min(lo + hi) - 1e-6 <= z.min() and z.max() <= np.max(lo + hi) + 1e-6
    with pytest.raises(EpisodeError, match="info.json"):
        load_arm_motions(tmp_path / "missing")
