"""Real AgiBot-World Beta files read as they are (fixtures from ``beta_shaped``, not from the sample generator).

Expected values are computed here from what the writer put in the file (rotation matrices, commanded closure,
millimetres), never through the reader's own helpers.
"""

from __future__ import annotations

import json

import h5py
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from trajbooster.core.errors import EpisodeError
from trajbooster.testing import validate_source_episode
from trajbooster_agibot.sample.beta_shaped import FPS, encode_av1, write_beta_episode

EID = "327-648642"


def _wxyz_to_matrix(q: np.ndarray) -> np.ndarray:
    return Rotation.from_quat(q.reshape(-1, 4)[:, [1, 2, 3, 0]]).as_matrix().reshape(q.shape[:-1] + (3, 3))


def _h5(root, ep="648642", task="327"):
    return root / "proprio_stats" / task / ep / "proprio_stats.h5"


def _replace(root, key, data, ep="648642"):
    with h5py.File(_h5(root, ep), "r+") as f:
        del f[key]
        if data is not None:
            f.create_dataset(key, data=data)


def test_beta_episode_reads_without_any_setting(tmp_path, make_source):
    w = write_beta_episode(tmp_path)
    ep = make_source(tmp_path, cameras=["head", "hand_left", "hand_right"]).load(EID)
    assert validate_source_episode(ep) == []
    assert ep.meta["warnings"] == []
    # grasp centre 0.143 m along the flange z axis; orientation = the flange's (xyzw in the file)
    np.testing.assert_allclose(ep.ee_pos, w.flange_pos + 0.143 * w.flange_rot[..., :, 2], atol=1e-9)
    np.testing.assert_allclose(_wxyz_to_matrix(ep.ee_quat), w.flange_rot, atol=1e-9)
    # closure: the commanded 0..1 closure, left hand closing in the middle third only
    assert ep.meta["closure"]["from"] == "action"
    np.testing.assert_allclose(ep.closure, w.command, atol=0)
    assert ep.closure.min() == 0.0 and ep.closure.max() == 1.0
    assert ep.closure[w.n // 2, 0] == 1.0 and ep.closure[0, 0] == 0.0 and ep.closure[-1, 0] == 0.0
    # exclusive ends: segments cover start .. end - 1, the last reaches the final frame
    assert [(s.start_frame, s.end_frame) for s in ep.subtasks] == [(a, b - 1) for a, b in w.segments]
    assert ep.subtasks[-1].end_frame == w.n - 1 and [s.skill for s in ep.subtasks] == ["Pick", "Place", "Retract"]
    # (0,) datasets are "not recorded": absent, listed, no base pose in meta
    assert "/state/robot/position" in ep.meta["empty_datasets"] and "/action/joint/effort" in ep.meta["empty_datasets"]
    assert "base_position" not in ep.meta and "base_orientation" not in ep.meta
    assert ep.meta["action_index"]["end"].size == 0 and ep.meta["action_index"]["joint"].size == w.n - 5
    np.testing.assert_allclose(ep.meta["waist_position"][0], [0.3, 0.2])
    # cameras: gripper tasks name the wrist cameras hand_*_color
    assert {k: v.rsplit("/", 1)[1] for k, v in ep.meta["files"]["videos"].items()} == {
        "head": "head_color.mp4", "hand_left": "hand_left_color.mp4", "hand_right": "hand_right_color.mp4"}
    head = ep.meta["camera_parameters"]["head"]
    np.testing.assert_allclose(head["K"], [[600.5, 0, 320.0], [0, 601.0, 240.5], [0, 0, 1]])
    assert head["extrinsic"]["rotation"].shape == (w.n, 3, 3)
    np.testing.assert_allclose(head["extrinsic"]["translation"][7], [0.1, 0.0, 1.207])


def test_state_closure_follows_the_beta_direction(tmp_path, make_source):
    w = write_beta_episode(tmp_path, video_hw=None)
    _replace(tmp_path, "action/effector/position", np.zeros(0, np.float32))  # not recorded
    src = make_source(tmp_path, cameras=[])
    ep = src.load(EID)
    assert ep.meta["closure"] == {"from": "state_fixed", "open_mm": 35.0, "closed_mm": 120.0, "clipped_values": 0}
    np.testing.assert_allclose(ep.closure, (w.state_mm - 35.0) / 85.0, atol=1e-12)
    # larger millimetres = more closed: the left hand's closure rises where the opening rises
    i, j = 0, w.n // 2
    assert w.state_mm[j, 0] > w.state_mm[i, 0] and ep.closure[j, 0] > ep.closure[i, 0]
    per = make_source(tmp_path, cameras=[], gripper={"calibration": "per_episode"}).load(EID)
    lo, hi = w.state_mm.min(), w.state_mm.max()
    np.testing.assert_allclose(per.closure, (w.state_mm - lo) / (hi - lo), atol=1e-12)
    assert per.closure.min() == 0.0 and per.closure.max() == 1.0
    # documentation's direction (larger = more open), by swapping the two ends
    doc = make_source(tmp_path, cameras=[], gripper={"open_mm": 120, "closed_mm": 35}).load(EID)
    np.testing.assert_allclose(doc.closure, (120.0 - w.state_mm) / 85.0, atol=1e-12)
    with pytest.raises(EpisodeError, match="closure_from is 'action'") as info:
        make_source(tmp_path, cameras=[], gripper={"closure_from": "action"}).load(EID)
    assert info.value.field == "/action/effector/position"


def test_out_of_range_gripper_state_is_clipped_and_counted(tmp_path, make_source):
    w = write_beta_episode(tmp_path, video_hw=None)
    state = w.state_mm.copy()
    state[:4, 1] = 200.0  # some real episodes reach ~200 mm
    _replace(tmp_path, "state/effector/position", state)
    ep = make_source(tmp_path, cameras=[], gripper={"closure_from": "state"}).load(EID)
    assert ep.meta["closure"]["clipped_values"] == 4 and ep.closure[:4, 1].tolist() == [1.0] * 4
    assert any("4 values outside [0, 1]" in m for m in ep.meta["warnings"])


def test_action_longer_than_state_is_a_warning_by_default(tmp_path, make_source):
    w = write_beta_episode(tmp_path, video_hw=None)
    _replace(tmp_path, "action/joint/position", np.zeros((w.n + 6, 14)))  # tasks 352, 354, ... do this
    _replace(tmp_path, "action/effector/position", np.zeros((w.n + 6, 2)))
    ep = make_source(tmp_path, cameras=[]).load(EID)
    assert any(m.startswith("/action/joint/position: action array has") for m in ep.meta["warnings"])
    assert ep.meta["closure"]["from"] == "state_fixed"  # the unusable effector action is not used
    with pytest.raises(EpisodeError, match="action array has 96 rows but the state has 90") as info:
        make_source(tmp_path, cameras=[], check_actions="error").load(EID)
    assert info.value.field == "/action/effector/position" and info.value.episode == EID
    assert make_source(tmp_path, cameras=[], check_actions="off").load(EID).meta["warnings"] == []


def test_dexterous_episode_uses_fisheye_wrist_cameras(tmp_path, make_source):
    w = write_beta_episode(tmp_path, episode="648700", dexterous=True)
    ep = make_source(tmp_path, cameras=["head", "hand_left", "hand_right"]).load("327-648700")
    assert ep.end_effector == "dexterous" and ep.meta["closure"]["from"] == "dexterous_state_joints"
    files = {k: v.rsplit("/", 1)[1] for k, v in ep.meta["files"]["videos"].items()}
    assert files["hand_left"] == "hand_left_fisheye_color.mp4" and files["hand_right"] == "hand_right_fisheye_color.mp4"
    q = w.state_mm.reshape(-1, 2, 6)
    np.testing.assert_allclose(ep.closure, (q[:, :, 3] + q[:, :, 4]) / 2 / 1.5, atol=1e-12)


def _edit_segments(root, fn):
    path = root / "task_info" / "task_327.json"
    entries = json.loads(path.read_text())
    fn(entries[0])
    path.write_text(json.dumps(entries))


@pytest.mark.parametrize("value", ["8", 8.0, True, None])
def test_subtask_frames_must_be_integers(tmp_path, make_source, value):
    write_beta_episode(tmp_path, video_hw=None)
    _edit_segments(tmp_path, lambda e: e["label_info"]["action_config"][1].__setitem__("start_frame", value))
    with pytest.raises(EpisodeError, match="must be an integer frame number") as info:
        make_source(tmp_path, cameras=[]).load(EID)
    assert info.value.field == "label_info.action_config[1].start_frame" and info.value.file.endswith("task_327.json")


def test_subtask_overlap_is_a_warning_and_range_an_error(tmp_path, make_source):
    w = write_beta_episode(tmp_path, video_hw=None)
    _edit_segments(tmp_path, lambda e: e["label_info"]["action_config"][1].__setitem__("start_frame", 10))
    ep = make_source(tmp_path, cameras=[]).load(EID)
    assert any("overlap the previous segment, which ends at 30" in m for m in ep.meta["warnings"])
    _edit_segments(tmp_path, lambda e: e["label_info"]["action_config"][2].__setitem__("end_frame", w.n + 1))
    with pytest.raises(EpisodeError, match=r"frames \[60, 91\) outside the episode's \[0, 90\)"):
        make_source(tmp_path, cameras=[]).load(EID)
    clipped = make_source(tmp_path, cameras=[], clip_subtasks=True).load(EID)
    assert clipped.subtasks[-1].end_frame == w.n - 1


@pytest.mark.parametrize("name", [123, "", ["a"]])
def test_task_name_must_be_a_string(tmp_path, make_source, name):
    write_beta_episode(tmp_path, video_hw=None)
    _edit_segments(tmp_path, lambda e: e.__setitem__("task_name", name))
    with pytest.raises(EpisodeError, match="must be a non-empty string") as info:
        make_source(tmp_path, cameras=[]).load(EID)
    assert info.value.field == "task_name"


def test_video_rate_must_match_the_state(tmp_path, make_source):
    import av

    w = write_beta_episode(tmp_path)
    path = tmp_path / "observations/327/648642/videos/head_color.mp4"
    with av.open(str(path), "w") as c:  # same frame count, 15 fps
        s = c.add_stream("libx264", rate=15)
        s.width, s.height, s.pix_fmt = 64, 48, "yuv420p"
        for f in w.head_frames:
            c.mux(s.encode(av.VideoFrame.from_ndarray(f, format="rgb24")))
        c.mux(s.encode())
    with pytest.raises(EpisodeError, match="runs at 15 fps but the state at 30") as info:
        make_source(tmp_path).load(EID)
    assert info.value.file == str(path)


def _export(eps, root, **cfg):
    from trajbooster.core.config import ExportConfig
    from trajbooster.core.exporter import write_lerobot_dataset
    from trajbooster.testing.fixtures import synthetic_target_episode

    targets = []
    for i, ep in enumerate(eps):
        t = synthetic_target_episode(i, num_frames=ep.num_frames)
        targets.append(type(t)(**{**t.__dict__, "episode_id": ep.episode_id, "timestamps": ep.timestamps,
                                  "fps": ep.fps, "cameras": dict(ep.cameras)}))
    errors = []
    config = ExportConfig(cameras={"head": "ego_view"}, repo_id="test/beta", robot_type="toy", **cfg)
    out = write_lerobot_dataset(targets, root, config, on_error=errors.append)
    return out, errors


def test_av1_episode_exports_frames_identical_to_its_decoded_source(tmp_path, make_source):
    import av

    write_beta_episode(tmp_path / "src")
    ep = make_source(tmp_path / "src").load(EID)
    root, errors = _export([ep], tmp_path / "ds", image_size=None, use_videos=False)
    assert errors == []
    with av.open(str(tmp_path / "src/observations/327/648642/videos/head_color.mp4")) as c:
        assert c.streams.video[0].codec_context.name in ("libdav1d", "av1", "libaom-av1")
        decoded = np.stack([f.to_ndarray(format="rgb24") for f in c.decode(c.streams.video[0])])
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    ds = LeRobotDataset("test/beta", root=root, video_backend="pyav")
    assert ds.num_frames == decoded.shape[0] == ep.num_frames
    for i in (0, 1, 45, ep.num_frames - 1):
        img = ds[i]["observation.images.ego_view"].numpy()  # (3, H, W) float in [0, 1]
        np.testing.assert_array_equal(np.round(img.transpose(1, 2, 0) * 255).astype(np.uint8), decoded[i])


@pytest.mark.parametrize("image_size", [(32, 32), None])  # None: the first frame is decoded for the size
def test_corrupt_video_behind_a_good_header_fails_its_episode_at_export(tmp_path, make_source, image_size):
    write_beta_episode(tmp_path / "src", episode="648642")
    write_beta_episode(tmp_path / "src", episode="648649", seed=1)
    path = tmp_path / "src/observations/327/648642/videos/head_color.mp4"
    data = bytearray(path.read_bytes())
    rng = np.random.default_rng(0)
    mdat = data.find(b"mdat") + 8
    data[mdat + 20: mdat + 1200] = rng.integers(0, 256, 1180, dtype=np.uint8).tobytes()  # header kept
    path.write_bytes(bytes(data))
    src = make_source(tmp_path / "src")
    eps = list(src.episodes())  # the header probe passes: both load
    assert [e.episode_id for e in eps] == [EID, "327-648649"]
    root, errors = _export(eps, tmp_path / "ds", image_size=image_size)
    assert [e.episode for e in errors] == [EID]
    assert errors[0].file == str(path) and errors[0].field == "cameras.head"
    from trajbooster.core.exporter import read_manifest

    assert [r["episode_id"] for r in read_manifest(root)] == ["327-648649"]


def test_encoder_writes_av1_at_the_state_rate(tmp_path):
    import av

    path = tmp_path / "v.mp4"
    encode_av1(path, np.zeros((5, 16, 16, 3), np.uint8))
    with av.open(str(path)) as c:
        assert float(c.streams.video[0].average_rate) == FPS and c.streams.video[0].codec_context.name != "h264"


def _archive_like_the_hub(src, dst):
    """The extracted Beta root ``src`` re-packed as archives of the kinds a download brings, in ``dst``."""
    import tarfile

    dst.mkdir()
    with tarfile.open(dst / "task_info.tar", "w") as tf:  # members named from the root
        tf.add(src / "task_info", arcname="task_info")
    (dst / "proprio_stats").mkdir()
    with tarfile.open(dst / "proprio_stats" / "327.tar", "w") as tf:  # members relative to proprio_stats/
        tf.add(src / "proprio_stats" / "327", arcname="327")
    (dst / "observations" / "327").mkdir(parents=True)
    with tarfile.open(dst / "observations" / "327" / "648642-648649.tar", "w") as tf:  # relative to the task
        for ep in ("648642", "648649"):
            if (src / "observations" / "327" / ep).is_dir():
                tf.add(src / "observations" / "327" / ep, arcname=ep)
    (dst / "parameters").mkdir()
    with tarfile.open(dst / "parameters" / "327.tar", "w") as tf:
        tf.add(src / "parameters" / "327", arcname="parameters/327")
        info = tarfile.TarInfo("../../escape.json")  # never served: it would leave the root
        info.size = 2
        tf.addfile(info, __import__("io").BytesIO(b"{}"))


def test_episodes_are_read_inside_tar_archives_as_if_extracted(tmp_path, make_source):
    import pickle

    src, arc = tmp_path / "extracted", tmp_path / "archived"
    write_beta_episode(src, episode="648642")
    write_beta_episode(src, episode="648649", seed=1)
    _archive_like_the_hub(src, arc)
    assert not (arc / "proprio_stats" / "327" / "648642").exists()
    a = make_source(src, cameras=["head", "hand_left"])
    b = make_source(arc, cameras=["head", "hand_left"])
    assert b.episode_ids() == a.episode_ids() == ["327-648642", "327-648649"]
    for eid in a.episode_ids():
        ea, eb = a.load(eid), b.load(eid)
        for field in ("timestamps", "ee_pos", "ee_quat", "closure"):
            np.testing.assert_array_equal(getattr(ea, field), getattr(eb, field))
        assert ea.subtasks == eb.subtasks and ea.instruction == eb.instruction and eb.meta["warnings"] == []
        np.testing.assert_array_equal(ea.meta["camera_parameters"]["head"]["K"], eb.meta["camera_parameters"]["head"]["K"])
        np.testing.assert_array_equal(ea.cameras["head"].read(), eb.cameras["head"].read())
        assert "648642-648649.tar::" in eb.cameras["hand_left"].uri and "proprio_stats/327.tar::" in eb.meta["files"]["proprio"]
    again = pickle.loads(pickle.dumps(eb.cameras["head"]))  # travels to worker processes
    np.testing.assert_array_equal(again.read([3]), ea.cameras["head"].read([3]))
    assert not any("escape" in str(k) for k in b.files._index())
    assert b.files.subdirs("parameters") == {"327"}


def test_archive_problems_are_named_and_extracted_files_win(tmp_path, make_source):
    import shutil
    import tarfile

    src, arc = tmp_path / "extracted", tmp_path / "archived"
    w = write_beta_episode(src, episode="648642", video_hw=None)
    _archive_like_the_hub(src, arc)
    (arc / "observations" / "327" / "bad.tar").write_bytes(b"not a tar at all" * 100)
    with tarfile.open(arc / "observations" / "other.tar.gz", "w:gz") as tf:
        tf.add(src / "task_info", arcname="task_info")
    shutil.copytree(src / "proprio_stats" / "327" / "648642", arc / "proprio_stats" / "327" / "648642")
    with h5py.File(arc / "proprio_stats/327/648642/proprio_stats.h5", "r+") as f:  # the extracted copy differs
        f["state/end/position"][...] = f["state/end/position"][()] + 0.01
    src_b = make_source(arc, cameras=[])
    ep = src_b.load(EID)
    assert ep.meta["files"]["proprio"] == str(arc / "proprio_stats/327/648642/proprio_stats.h5")
    np.testing.assert_allclose(ep.meta["flange_pos"], w.flange_pos + 0.01, atol=1e-12)
    problems = "\n".join(src_b.files.archive_problems)
    assert "bad.tar: not a readable uncompressed tar" in problems
    assert "other.tar.gz: compressed archives cannot be read in place" in problems
