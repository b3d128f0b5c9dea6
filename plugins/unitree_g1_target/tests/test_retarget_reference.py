"""Reference timeline: hold, blend, 30 -> 50 Hz resampling with slerp, and input validation."""

from __future__ import annotations

import numpy as np
import pytest

from trajbooster.core.errors import EpisodeError
from trajbooster.core.rotations import quat_angle_error
from trajbooster.core.types import JointTrajectory, SourceEpisode
from trajbooster_g1.retarget.reference import build_reference, check_episode, yaw_quat

HANDS = ("a_joint", "b_joint")


def _episode(n=31, fps=30.0, **kw) -> SourceEpisode:
    t = np.arange(n) / fps
    pos = np.zeros((n, 2, 3))
    pos[:, 0] = np.c_[0.3 + 0.1 * t, 0.2 + 0 * t, 0.9 + 0 * t]
    pos[:, 1] = np.c_[0.3 + 0 * t, -0.2 + 0 * t, 0.8 + 0.2 * t]
    quat = np.repeat(yaw_quat(np.linspace(0, np.pi / 2, n))[:, None], 2, 1)
    base = dict(episode_id="e1", task_id="t", timestamps=t, ee_pos=pos, ee_quat=quat, closure=np.zeros((n, 2)),
                instruction="x", frame="target_workspace", fps=fps)
    base.update(kw)
    return SourceEpisode(**base)


def _build(ep, **kw):
    hands = np.linspace(0, 1, ep.num_frames)[:, None] * [1.0, -1.0]
    start_p = np.array([[0.25, 0.15, 0.88], [0.25, -0.15, 0.88]])
    start_q = np.tile([1.0, 0, 0, 0], (2, 1))
    return build_reference(ep, hands, HANDS, start_p, start_q, np.zeros(2), dt=0.02, **kw), start_p, start_q


def test_timeline_phases_and_resampling():
    ep = _episode()
    ref, sp, sq = _build(ep, hold_s=1.0, blend_s=0.5)
    assert ref.traj_start == 75
    assert ref.num_steps == 75 + 51  # 1 s of source at 50 Hz, both ends included
    np.testing.assert_allclose(ref.pos[:50], np.repeat(sp[None], 50, 0))
    np.testing.assert_allclose(ref.quat[:50], np.repeat(sq[None], 50, 0))
    # blend ends exactly on the first source frame, monotonically
    np.testing.assert_allclose(ref.pos[74], ep.ee_pos[0], atol=1e-12)
    assert np.all(np.diff(ref.pos[50:75, 0, 0]) >= -1e-12)
    # source frames are reproduced at their control-grid times; linear segments stay linear
    np.testing.assert_allclose(ref.source_times, 1.5 + ep.timestamps)
    k = np.round(ref.source_times / ref.dt).astype(int)
    on_grid = np.abs(ref.source_times / ref.dt - k) < 1e-9
    np.testing.assert_allclose(ref.pos[k[on_grid]], ep.ee_pos[on_grid], atol=1e-12)
    np.testing.assert_allclose(ref.pos[75:, 1, 2], 0.8 + 0.2 * (np.arange(51) * 0.02), atol=1e-12)
    np.testing.assert_allclose(ref.hands[-1], [1.0, -1.0])


def test_orientations_are_slerped_and_unit():
    ep = _episode()
    ref, _, _ = _build(ep, hold_s=0.0, blend_s=0.0)
    np.testing.assert_allclose(np.linalg.norm(ref.quat, axis=-1), 1.0, atol=1e-12)
    # constant-rate yaw from 0 to 90 deg over 1 s: slerp keeps the rate constant at 50 Hz
    ang = quat_angle_error(ref.quat[:, 0], np.array([1.0, 0, 0, 0]))
    np.testing.assert_allclose(ang, np.linspace(0, np.pi / 2, 51), atol=1e-9)


def test_z_offset_applies_to_trajectory_only():
    ep = _episode()
    ref, sp, _ = _build(ep, hold_s=0.2, blend_s=0.2, z_offset=-0.06)
    np.testing.assert_allclose(ref.pos[0], sp)
    np.testing.assert_allclose(ref.pos[ref.traj_start:, 0, 2], 0.9 - 0.06)


@pytest.mark.parametrize(("change", "field"), [
    ({"frame": "agibot_base"}, "frame"),
    ({"timestamps": np.r_[0.0, 0.0, np.arange(2, 31) / 30]}, "timestamps"),
    ({"ee_pos": np.full((31, 2, 3), np.nan)}, "ee_pos"),
    ({"ee_quat": np.full((31, 2, 4), 0.7)}, "ee_quat"),
    ({"ee_pos": np.zeros((30, 2, 3))}, "ee_pos"),
])
def test_bad_episodes_name_the_field(change, field):
    ep = _episode(**change)
    hands = JointTrajectory(HANDS, np.zeros((31, 2)))
    with pytest.raises(EpisodeError) as err:
        check_episode(ep, hands, HANDS)
    assert err.value.field == field and err.value.episode == "e1"


def test_missing_hand_joint_is_named():
    ep = _episode()
    with pytest.raises(EpisodeError, match="b_joint"):
        check_episode(ep, JointTrajectory(("a_joint",), np.zeros((31, 1))), HANDS)
