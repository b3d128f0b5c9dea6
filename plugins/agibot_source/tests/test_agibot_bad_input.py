"""Every bad-input case: the error names file, episode and key; the other episodes still come through.

Each test corrupts episode 102-1020001 of a temporary copy of the sample (tasks 101 and 102 are read:
7 episodes) in its own way.
"""

from __future__ import annotations

import json
from pathlib import Path

import h5py
import numpy as np
import pytest

from trajbooster.core.errors import EpisodeError
from trajbooster_agibot.layout import proprio_path, task_info_path, video_path

TASK, EP = "102", "1020001"
BAD = f"{TASK}-{EP}"


def _h5(root: Path) -> Path:
    return proprio_path(root, TASK, EP)


def _rewrite(root: Path, key: str, fn) -> None:
    with h5py.File(_h5(root), "r+") as f:
        data = fn(f[key][()])
        del f[key]
        if data is not None:
            f.create_dataset(key, data=data)


def _check(root: Path, make_source, file: Path, field: str, match: str, **cfg) -> EpisodeError:
    src = make_source(root, task_ids=["101", "102"], **cfg)
    with pytest.raises(EpisodeError) as info:
        src.load(BAD)
    err = info.value
    assert err.episode == BAD and err.file == str(file) and err.field == field
    text = str(err)
    assert BAD in text and str(file) in text and field in text
    assert match in err.message, err.message
    errors: list[EpisodeError] = []
    ids = [ep.episode_id for ep in src.episodes(on_error=errors.append)]
    assert [e.episode for e in errors] == [BAD]
    assert len(ids) == 6 and BAD not in ids
    return err


def test_missing_key(sample_copy, make_source):
    _rewrite(sample_copy, "/state/end/position", lambda a: None)
    _check(sample_copy, make_source, _h5(sample_copy), "/state/end/position", "missing key")


def test_wrong_shape(sample_copy, make_source):
    _rewrite(sample_copy, "/state/end/orientation", lambda a: a[:, :, :3])
    _check(sample_copy, make_source, _h5(sample_copy), "/state/end/orientation", "wrong shape")


def test_wrong_row_count(sample_copy, make_source):
    _rewrite(sample_copy, "/state/waist/position", lambda a: a[:-4])
    _check(sample_copy, make_source, _h5(sample_copy), "/state/waist/position", "rows but /timestamp has")


def test_nan_first_frame_named(sample_copy, make_source):
    def poison(a):
        a = a.copy()
        a[17, 1, 2] = np.nan
        return a

    _rewrite(sample_copy, "/state/end/position", poison)
    err = _check(sample_copy, make_source, _h5(sample_copy), "/state/end/position", "non-finite")
    assert "first at frame 17" in err.message


def test_non_unit_quaternion(sample_copy, make_source):
    def scale(a):
        a = a.copy()
        a[40, 0] *= 1.2
        return a

    _rewrite(sample_copy, "/state/end/orientation", scale)
    err = _check(sample_copy, make_source, _h5(sample_copy), "/state/end/orientation", "non-unit quaternion")
    assert "frame 40, hand 0" in err.message


def test_non_monotonic_timestamps(sample_copy, make_source):
    def swap(a):
        a = a.copy()
        a[[50, 51]] = a[[51, 50]]
        return a

    _rewrite(sample_copy, "/timestamp", swap)
    err = _check(sample_copy, make_source, _h5(sample_copy), "/timestamp", "not strictly increasing")
    assert "frame 51" in err.message


def test_wrong_frame_rate(sample_copy, make_source):
    _rewrite(sample_copy, "/timestamp", lambda a: a[0] + (a - a[0]) * 2)  # 15 fps
    _check(sample_copy, make_source, _h5(sample_copy), "/timestamp", "frame rate 14.9")


def test_action_shorter_than_state(sample_copy, make_source):
    _rewrite(sample_copy, "/action/joint/position", lambda a: a[:-7])
    err = _check(sample_copy, make_source, _h5(sample_copy), "/action/joint/position", "action array has",
                 check_actions="error")
    assert "/action/joint/index has" in err.message
    ep = make_source(sample_copy, task_ids=["102"]).load(BAD)  # default: read, noted, the array unused
    assert [m.split(":")[0] for m in ep.meta["warnings"]] == ["/action/joint/position"]


def test_action_shorter_without_index(sample_copy, make_source):
    _rewrite(sample_copy, "/action/effector/position", lambda a: a[:-7])
    _rewrite(sample_copy, "/action/effector/index", lambda a: None)
    err = _check(sample_copy, make_source, _h5(sample_copy), "/action/effector/position", "action array has",
                 check_actions="error")
    assert "there is no usable /action/effector/index" in err.message
    ep = make_source(sample_copy, task_ids=["102"]).load(BAD)
    assert ep.meta["closure"]["from"] == "state_fixed"  # the commanded closure is unusable: the state is read


def test_sparse_action_with_index_is_accepted(make_source):
    ep = make_source(task_ids=["102"]).load(BAD)  # /action/robot/velocity holds every 10th frame
    assert ep.meta["action_index"]["robot"].shape[0] < ep.num_frames


def test_truncated_h5(sample_copy, make_source):
    path = _h5(sample_copy)
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])
    _check(sample_copy, make_source, path, "(file)", "not a readable HDF5 file")


def test_missing_proprio_file(sample_copy, make_source):
    _h5(sample_copy).unlink()
    _check(sample_copy, make_source, _h5(sample_copy), "(file)", "proprio file missing")


def test_missing_video(sample_copy, make_source):
    path = video_path(sample_copy, TASK, EP, "head_color")
    path.unlink()
    _check(sample_copy, make_source, path, "videos/head_color.mp4", "video file missing")


def test_unreadable_video(sample_copy, make_source):
    path = video_path(sample_copy, TASK, EP, "head_color")
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 3])
    _check(sample_copy, make_source, path, "videos/head_color.mp4", "cannot open video")


def test_garbage_video(sample_copy, make_source):
    path = video_path(sample_copy, TASK, EP, "head_color")
    path.write_bytes(b"\x00not a video" * 100)
    _check(sample_copy, make_source, path, "videos/head_color.mp4", "cannot open video")


def test_corrupt_video_data_found_by_decode_check(sample_copy, make_source):
    path = video_path(sample_copy, TASK, EP, "head_color")
    data = bytearray(path.read_bytes())
    off = int(len(data) * 0.3)
    data[off:off + 2000] = bytes(2000)  # the header stays intact: only decoding notices
    path.write_bytes(bytes(data))
    assert make_source(sample_copy, task_ids=["102"]).load(BAD).num_frames > 0  # probe passes
    _check(sample_copy, make_source, path, "videos/head_color.mp4", "cannot decode video", check_video="decode")


def test_video_of_another_length(sample_copy, make_source):
    path = video_path(sample_copy, TASK, EP, "head_color")
    path.write_bytes(video_path(sample_copy, "104", "1040000", "head_color").read_bytes())
    _check(sample_copy, make_source, path, "videos/head_color.mp4", "frames but the state has")


def test_optional_wrist_camera_missing(sample_copy, make_source):
    cams = ["head", "hand_left", "hand_right"]
    ok = make_source(sample_copy, task_ids=["101"], cameras=cams).load("101-1010000")
    assert sorted(ok.cameras) == sorted(cams)
    path = video_path(sample_copy, TASK, EP, "hand_left_color")
    path.unlink()
    _check(sample_copy, make_source, path, "videos/hand_left_color.mp4", "video file missing", cameras=cams)
    assert make_source(sample_copy, task_ids=["102"]).load(BAD).num_frames > 0  # head only: fine


def _edit_task_info(root: Path, fn) -> Path:
    path = task_info_path(root, TASK)
    entries = json.loads(path.read_text())
    path.write_text(json.dumps(fn(entries)))
    return path


def test_episode_absent_from_task_info(sample_copy, make_source):
    path = _edit_task_info(sample_copy, lambda es: [e for e in es if str(e["episode_id"]) != EP])
    _check(sample_copy, make_source, path, "episode_id", "absent from task_info")


def test_duplicate_task_info_entry(sample_copy, make_source):
    path = _edit_task_info(sample_copy, lambda es: es + [e for e in es if str(e["episode_id"]) == EP])
    _check(sample_copy, make_source, path, "episode_id", "more than once")


def test_subtask_out_of_range(sample_copy, make_source):
    def edit(es):
        for e in es:
            if str(e["episode_id"]) == EP:
                e["label_info"]["action_config"][2]["end_frame"] = 10_000
        return es

    path = _edit_task_info(sample_copy, edit)
    _check(sample_copy, make_source, path, "label_info.action_config[2]", "outside the episode")
    ep = make_source(sample_copy, task_ids=["102"], clip_subtasks=True).load(BAD)
    assert ep.subtasks[2].end_frame == ep.num_frames - 1


def test_missing_task_name(sample_copy, make_source):
    def edit(es):
        for e in es:
            if str(e["episode_id"]) == EP:
                del e["task_name"]
        return es

    path = _edit_task_info(sample_copy, edit)
    _check(sample_copy, make_source, path, "task_name", "must be a non-empty string, got None")


def test_unreadable_task_info_fails_its_task_only(sample_copy, make_source):
    path = task_info_path(sample_copy, TASK)
    path.write_text("[{ not json")
    src = make_source(sample_copy, task_ids=["101", "102"])
    errors: list[EpisodeError] = []
    ids = [ep.episode_id for ep in src.episodes(on_error=errors.append)]
    assert ids == ["101-1010000", "101-1010001", "101-1010002"]
    assert len(errors) == 4 and all(e.file == str(path) and e.field == "(file)" for e in errors)
    assert "task_info unreadable" in str(errors[0]) and errors[0].episode.startswith("102-")


def test_unexpected_effector_width(sample_copy, make_source):
    _rewrite(sample_copy, "/state/effector/position", lambda a: np.concatenate([a, a[:, :1]], axis=1))
    _check(sample_copy, make_source, _h5(sample_copy), "/state/effector/position", "expected [N, 2] (gripper, mm)")


def test_float_timestamps_rejected(sample_copy, make_source):
    _rewrite(sample_copy, "/timestamp", lambda a: a.astype(np.float64) * 1e-9)
    _check(sample_copy, make_source, _h5(sample_copy), "/timestamp", "integer nanoseconds")


def test_unsafe_episode_id_in_task_info(sample_copy, make_source):
    path = _edit_task_info(sample_copy, lambda es: es + [dict(es[0], episode_id="..")])
    src = make_source(sample_copy, task_ids=["102"])
    errors: list[EpisodeError] = []
    ids = [ep.episode_id for ep in src.episodes(on_error=errors.append)]
    assert len(ids) == 4
    assert len(errors) == 1 and errors[0].file == str(path) and "unsafe" in errors[0].message


def test_random_byte_corruption_only_raises_episode_errors(sample_copy, make_source):
    path = _h5(sample_copy)
    orig = path.read_bytes()
    rng = np.random.default_rng(0)
    fields = set()
    for _ in range(80):
        data = bytearray(orig)
        off = int(rng.integers(0, len(data) - 64))
        data[off:off + 64] = rng.integers(0, 256, 64, dtype=np.uint8).tobytes()
        path.write_bytes(bytes(data))
        try:
            make_source(sample_copy, task_ids=["102"], cameras=[]).load(BAD)
        except EpisodeError as err:
            assert err.episode == BAD and err.file == str(path) and err.field
            fields.add(err.field)
    assert len(fields) >= 3  # corruption is caught in several places, each named
    path.write_bytes(orig)
    assert len(list(make_source(sample_copy, task_ids=["102"]).episodes())) == 4
