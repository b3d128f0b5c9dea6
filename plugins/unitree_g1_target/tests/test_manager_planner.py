"""The planner manager: stays put for reachable targets, squats for low ones, walks and turns for far ones."""

from __future__ import annotations

import numpy as np
import pytest
from test_retarget_support import wrist_reference

from trajbooster_g1.managers import PlannerManager, PlannerManagerConfig
from trajbooster_g1.managers.base import heading
from trajbooster_g1.retarget.reference import Reference, yaw_quat
from trajbooster_g1.sim import VecSim
from trajbooster_g1.workers.base import CommandLimits

LIMITS = CommandLimits(vx=(-0.8, 1.2), vy=(-0.5, 0.5), vyaw=(-1.0, 1.0), height=(0.3, 0.76))
HOME = np.array([[0.30, 0.15, 0.90], [0.30, -0.15, 0.90]])


def _ref(pos: np.ndarray, yaw: np.ndarray | None = None) -> Reference:
    k = pos.shape[0]
    q = np.repeat(yaw_quat(np.zeros(k) if yaw is None else yaw)[:, None], 2, 1)
    return wrist_reference(pos, q)


def _ramp(delta: np.ndarray, k: int = 300) -> np.ndarray:
    s = np.clip(np.linspace(-0.2, 1.2, k), 0, 1)[:, None, None]
    return HOME[None] + s * delta


@pytest.fixture(scope="module")
def obs():
    return VecSim(1).observe()


def _plan(obs, pos, yaw=None, **cfg):
    m = PlannerManager(PlannerManagerConfig(**cfg))
    m.reset(1, [0], [_ref(pos, yaw)], obs, LIMITS)
    return m, m.plans[0]


def test_reachable_targets_keep_the_base_still(obs):
    _, plan = _plan(obs, _ramp(np.array([0.08, 0.0, 0.05])))
    np.testing.assert_allclose(plan[:, :3], 0.0, atol=1e-9)
    np.testing.assert_allclose(plan[:, 3], LIMITS.height[1])


def test_low_targets_squat_by_what_the_arms_cannot_cover(obs):
    _, plan = _plan(obs, _ramp(np.array([0.0, 0.0, -0.4])), smooth_s=0.0)
    cfg = PlannerManagerConfig()
    expect = 0.50 - cfg.comfort_dz + cfg.height_band
    assert plan[-1, 3] == pytest.approx(expect)
    assert np.all(np.diff(plan[:, 3]) <= 1e-12)


def test_far_targets_walk_the_base_with_a_leash(obs):
    """A task the wide leash would move the base for is followed on the tight one (``follow_band``)."""
    m, plan = _plan(obs, _ramp(np.array([1.0, 0.0, 0.0])), smooth_s=0.0)
    cfg = m.config
    assert plan[-1, 0] == pytest.approx(HOME[0, 0] + 1.0 - cfg.comfort_x - cfg.follow_band)
    _, wide = _plan(obs, _ramp(np.array([1.0, 0.0, 0.0])), smooth_s=0.0, follow_band=None)
    assert wide[-1, 0] == pytest.approx(HOME[0, 0] + 1.0 - cfg.comfort_x - cfg.reach_band)
    _, short = _plan(obs, _ramp(np.array([0.35, 0.0, 0.0])), smooth_s=0.0, move_threshold=0.5)
    assert short[-1, 0] == pytest.approx(HOME[0, 0] + 0.35 - cfg.comfort_x - cfg.reach_band)  # not "moving"
    assert np.abs(plan[:, 1]).max() < 1e-9
    cmd = m.act(np.array([150]), obs)
    assert cmd[0, 0] > 0.1 and abs(cmd[0, 1]) < 1e-6


def test_turned_hands_turn_the_heading(obs):
    k = 300
    yaw = np.clip(np.linspace(-0.2, 1.2, k), 0, 1) * np.pi / 2
    c, s = np.cos(yaw), np.sin(yaw)
    pos = np.empty((k, 2, 3))
    for h, side in enumerate((0.15, -0.15)):  # rotate the home wrists about the pelvis
        pos[:, h] = np.c_[0.3 * c - side * s, 0.3 * s + side * c, np.full(k, 0.90)]
    m, plan = _plan(obs, pos, yaw, smooth_s=0.0)
    assert plan[-1, 2] == pytest.approx(np.pi / 2 - m.config.yaw_band, abs=1e-6)
    assert heading(obs.base_quat)[0] == pytest.approx(0.0, abs=1e-6)


def test_commands_are_clipped_and_rate_checked(obs):
    m, _ = _plan(obs, _ramp(np.array([3.0, 0.0, 0.0]), k=60), smooth_s=0.0)
    cmd = m.act(np.array([30]), obs)
    assert LIMITS.vx[0] <= cmd[0, 0] <= LIMITS.vx[1]
    assert m.decimation(0.02) == 5
    with pytest.raises(ValueError, match="whole fraction"):
        PlannerManager(PlannerManagerConfig(rate_hz=7.0)).decimation(0.02)
    with pytest.raises(RuntimeError, match="reset"):
        PlannerManager(PlannerManagerConfig()).act(np.array([0]), obs)


def test_posture_shifting_the_pelvis_over_planted_feet_commands_no_step(obs):
    """A squat moves the pelvis back over planted feet: the feedback follows the feet, so nothing moves."""
    import dataclasses

    m, _ = _plan(obs, _ramp(np.array([0.08, 0.0, 0.05])))
    squat = dataclasses.replace(obs, base_pos=obs.base_pos + [-0.10, 0.03, -0.2])
    np.testing.assert_allclose(m.act(np.array([100]), squat)[0, :3], 0.0, atol=1e-12)
    stepped = dataclasses.replace(obs, foot_pos=obs.foot_pos + [-0.10, 0.0, 0.0])  # the feet did move back
    assert m.act(np.array([100]), stepped)[0, 0] > 0.04
    small = dataclasses.replace(obs, foot_pos=obs.foot_pos + [-0.03, 0.0, 0.0])  # inside the dead zone
    np.testing.assert_allclose(m.act(np.array([100]), small)[0, :3], 0.0, atol=1e-12)


def test_walking_height_rule_raises_the_plan_where_it_moves_and_holds_squats_still(obs):
    limits = CommandLimits(vx=(-0.8, 1.2), vy=(-0.5, 0.5), vyaw=(-1.0, 1.0), height=(0.3, 0.76), walk_height=0.7)
    low_and_far = _ramp(np.array([1.0, 0.0, -0.35]))  # the wrists go low while moving away
    m = PlannerManager(PlannerManagerConfig())
    m.reset(1, [0], [_ref(low_and_far)], obs, limits)
    plan = m.plans[0]
    speed = np.abs(np.gradient(plan[:, :3], 0.02, axis=0)).max(axis=1)
    assert speed.max() > 0.1 and np.all(plan[speed > 0.02, 3] >= 0.7 - 1e-9)
    squat = _ramp(np.array([0.0, 0.0, -0.4]))  # low, reachable: squat and stand still
    m.reset(1, [0], [_ref(squat)], obs, limits)
    assert m.plans[0][-1, 3] < 0.6
    import dataclasses
    drifted = dataclasses.replace(obs, foot_pos=obs.foot_pos + [-0.2, 0.0, 0.0])  # feedback would step
    np.testing.assert_allclose(m.act(np.array([290]), drifted)[0, :3], 0.0)
