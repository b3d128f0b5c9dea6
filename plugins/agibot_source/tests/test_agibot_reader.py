"""The bundled sample read end to end, conversions, and episode selection."""

from __future__ import annotations

import h5py
import numpy as np
import pytest

from trajbooster.core.errors import EpisodeError
from trajbooster.core.rotations import quat_to_matrix, xyzw_to_wxyz
from trajbooster.core.video import Mp4Video
from trajbooster.testing import validate_source_episode
from trajbooster_agibot.layout import proprio_path

ALL_IDS = ["101-1010000", "101-1010001", "101-1010002", "102-1020000", "102-1020001", "102-1020002",
           "102-1020003", "103-1030000", "103-1030001", "103-1030002", "104-1040000", "104-1040001",
           "104-1040002"]


def test_sample_reads_end_to_end(make_source):
    src = make_source()  # the defaults are the real robot's, and the sample is shaped like it
    assert src.episode_ids() == ALL_IDS
    errors = []
    eps = list(src.episodes(on_error=errors.append))
    assert errors == [] and len(eps) == 13
    tasks = {ep.task_id for ep in eps}
    assert tasks == {"101", "102", "103", "104"}
    for ep in eps:
        assert validate_source_episode(ep) == [], ep.episode_id
        n = ep.num_frames
        assert ep.frame == "agibot_base" and ep.fps == 30.0
        assert ep.ee_pos.shape == (n, 2, 3) and ep.ee_quat.shape == (n, 2, 4) and ep.closure.shape == (n, 2)
        assert ep.timestamps[0] == 0.0 and np.all(np.diff(ep.timestamps) > 0)
        assert 5.0 < ep.duration < 8.5
        assert abs(1.0 / np.median(np.diff(ep.timestamps)) - 30.0) < 0.5
        np.testing.assert_allclose(np.linalg.norm(ep.ee_quat, axis=-1), 1.0, atol=1e-9)
        assert ep.closure.min() >= 0.0 and ep.closure.max() <= 1.0
        assert ep.subtasks and ep.subtasks[-1].end_frame <= n - 1
        assert ep.instruction == ep.meta["task_name"] and ep.meta["scene_text"]
        assert set(ep.cameras) == {"head"} and ep.meta["warnings"] == []
        for key in ("waist_position", "head_position", "joint_position"):
            assert ep.meta[key].shape[0] == n
        assert "/state/robot/position" in ep.meta["empty_datasets"] and "base_position" not in ep.meta
        assert ep.meta["closure"]["from"] == ("dexterous_state_joints" if ep.end_effector == "dexterous" else "action")
    heights = {ep.task_id: np.median(ep.ee_pos[:, :, 2].min(axis=0).min()) for ep in eps}
    assert heights["101"] < 0.45 < heights["102"] < 0.9  # low shelf below the table
    top = {ep.task_id: ep.ee_pos[:, :, 2].max() for ep in eps}
    assert top["103"] > 1.1
    assert {ep.end_effector for ep in eps if ep.task_id == "102"} == {"gripper", "dexterous"}


def test_grippers_close_on_the_grasp(make_source):
    for ep in make_source(task_ids=["101", "104"]).episodes():
        for st in ep.subtasks:
            if st.skill == "Pick":
                seg = ep.closure[st.start_frame:st.end_frame + 1].max(axis=0)
                assert seg.max() > 0.6  # a hand closes on the object
        assert ep.closure[0].max() < 0.05  # open at the start


def test_quaternions_converted_from_xyzw_and_tcp_offset(make_source):
    src = make_source(episode_ids=["1040000"])
    ep = src.load("104-1040000")
    with h5py.File(proprio_path(src.root, "104", "1040000"), "r") as f:
        raw_q = f["/state/end/orientation"][()]
        raw_p = f["/state/end/position"][()]
    np.testing.assert_allclose(np.abs(np.sum(ep.ee_quat * xyzw_to_wxyz(raw_q), axis=-1)), 1.0, atol=1e-9)
    rot = quat_to_matrix(ep.ee_quat)
    np.testing.assert_allclose(ep.ee_pos, raw_p + 0.143 * rot[..., :, 2], atol=1e-9)  # grasp centre on flange z
    # During the hand-over both TCPs hold the bottle: about 0.1 m apart.
    st = next(s for s in ep.subtasks if s.skill == "Handover")
    gap = np.linalg.norm(ep.ee_pos[st.end_frame - 5, 0] - ep.ee_pos[st.end_frame - 5, 1])
    assert 0.07 < gap < 0.13


def test_simulated_variant_wxyz(sample_copy, make_source):
    path = proprio_path(sample_copy, "103", "1030001")
    n = make_source(task_ids=["103"]).load("103-1030001").num_frames
    with h5py.File(path, "r+") as f:
        q = f["/state/end/orientation"][()]
        f["/state/end/orientation"][...] = xyzw_to_wxyz(q)
        del f["/state/robot/orientation"]  # (0,) in the real-shaped sample: write a recorded one
        f["/state/robot/orientation"] = np.tile([1.0, 0.0, 0.0, 0.0], (n, 1))  # identity, wxyz
    ref = make_source(sample_copy, task_ids=["103"]).load("103-1030000")
    ep = make_source(sample_copy, task_ids=["103"], quaternion_order="wxyz").load("103-1030001")
    orig = make_source(task_ids=["103"]).load("103-1030001")
    np.testing.assert_allclose(ep.ee_quat, orig.ee_quat, atol=1e-12)
    np.testing.assert_allclose(ep.meta["base_orientation"], [[1, 0, 0, 0]] * ep.num_frames)
    assert ref.num_frames > 0


def test_dexterous_closure_from_thumb_index(make_source):
    ep = make_source().load("102-1020003")
    assert ep.end_effector == "dexterous" and ep.meta["effector_state"].shape == (ep.num_frames, 12)
    eff = ep.meta["effector_state"].reshape(-1, 2, 6)
    np.testing.assert_allclose(ep.closure, (eff[:, :, 3] + eff[:, :, 4]) / 2 / 1.5, atol=1e-12)
    assert ep.closure[:, 0].max() > 0.7


def test_video_is_lazy_and_decodes(make_source):
    ep = make_source(task_ids=["103"]).load("103-1030000")
    video = ep.cameras["head"]
    assert isinstance(video, Mp4Video)
    frames = video.read([0, ep.num_frames - 1])
    assert frames.shape == (2, 480, 640, 3) and frames.dtype == np.uint8
    assert video.num_frames() == ep.num_frames


def test_selection(make_source):
    assert make_source(task_ids=["103"]).episode_ids() == ["103-1030000", "103-1030001", "103-1030002"]
    assert make_source(episode_ids=["1010001", "104-1040002"]).episode_ids() == ["101-1010001", "104-1040002"]
    assert make_source(max_episodes=2).episode_ids() == ALL_IDS[:2]
    a = make_source(episodes_per_task=1, seed=1).episode_ids()
    assert a == make_source(episodes_per_task=1, seed=1).episode_ids()
    per_task = {t: [e for e in a if e.startswith(t)] for t in ("101", "102", "103", "104")}
    assert [len(v) for v in per_task.values()] == [1, 2, 1, 1]  # gripper and hand sampled separately
    assert "102-1020003" in per_task["102"]
    seeds = {tuple(make_source(episodes_per_task=2, seed=s).episode_ids()) for s in range(6)}
    assert len(seeds) > 1
    assert len(make_source(episodes_per_task=10).episode_ids()) == 13


def test_unknown_episode_id_lists_examples(make_source):
    with pytest.raises(EpisodeError, match="unknown episode '999-1'.*101-1010000"):
        make_source().load("999-1")
