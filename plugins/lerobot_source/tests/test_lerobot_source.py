"""The ``lerobot`` source reads what the dataset holds: poses by FK agree with MuJoCo's, placements, tool offsets,
gripper calibration, language, video, an Agibot-World-shaped dataset by configuration alone, and bad input."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest
from scipy.spatial.transform import Rotation

from trajbooster.core.errors import EpisodeError
from trajbooster_lerobot.config import LeRobotSourceConfig
from trajbooster_lerobot.sample.generate import SAMPLE_DIR
from trajbooster_lerobot.sample.preset import sample_source_config
from trajbooster_lerobot.source import LeRobotSource

DATA = SAMPLE_DIR / "data" / "chunk-000" / "file-000.parquet"


def source(**kw) -> LeRobotSource:
    mode = kw.pop("mode", "fk")
    return LeRobotSource(LeRobotSourceConfig(**sample_source_config(mode, **kw)))


def raw(column: str, episode: int) -> np.ndarray:
    t = pq.read_table(DATA).to_pandas()
    return np.stack(t[t["episode_index"] == episode][column].to_numpy()).astype(np.float64)


@pytest.fixture(scope="module")
def fk_episode():
    return source(cameras={}).load("episode_000001")


def test_fk_poses_match_the_simulated_end_effector(fk_episode):
    # observation.ee_pose was read from MuJoCo's site in the simulation; the source computes FK with Pinocchio
    pose = raw("observation.ee_pose", 1)
    bases = np.array([[0.0, 0.2, 0.8], [0.0, -0.2, 0.8]])
    expected = np.stack([pose[:, 0:3], pose[:, 6:9]], axis=1) + bases
    np.testing.assert_allclose(fk_episode.ee_pos, expected, atol=2e-6)
    rot_to_hand = Rotation.from_rotvec([0.0, -np.pi / 2, 0.0])
    for h, sl in enumerate((slice(3, 6), slice(9, 12))):
        want = (Rotation.from_rotvec(pose[:, sl]) * rot_to_hand).as_quat()[:, [3, 0, 1, 2]]
        dots = np.abs(np.sum(want * fk_episode.ee_quat[:, h], axis=-1))
        assert dots.min() > 1 - 1e-9


def test_column_mode_reads_the_same_poses(fk_episode):
    col = source(mode="columns", cameras={}).load("episode_000001")
    np.testing.assert_allclose(col.ee_pos, fk_episode.ee_pos, atol=2e-6)
    assert np.abs(np.abs(np.sum(col.ee_quat * fk_episode.ee_quat, axis=-1)) - 1).max() < 1e-9


def test_rotated_base_and_tool_offset():
    cfg = sample_source_config("columns", cameras={}, frame="table")
    yaw90 = [np.cos(np.pi / 4), 0.0, 0.0, np.sin(np.pi / 4)]
    cfg["left"] = {**cfg["left"], "base": {"position": [1.0, 2.0, 3.0], "quat_wxyz": yaw90},
                   "tool_offset": [0.0, 0.0, 0.1], "ee_rotation": [1.0, 0.0, 0.0, 0.0]}
    ep = LeRobotSource(LeRobotSourceConfig(**cfg)).load("episode_000000")
    pose = raw("observation.ee_pose", 0)
    rot = Rotation.from_rotvec(pose[:, 3:6]).as_matrix()
    tip = pose[:, 0:3] + 0.1 * rot[:, :, 2]              # 10 cm along the gripper frame's z
    want = np.stack([-tip[:, 1], tip[:, 0], tip[:, 2]], axis=1) + [1.0, 2.0, 3.0]   # yaw +90: x -> y, y -> -x
    np.testing.assert_allclose(ep.ee_pos[:, 0], want, atol=2e-6)
    assert ep.frame == "table"


def test_gripper_calibration_and_language(fk_episode):
    grip = raw("observation.state", 1)[:, [5, 11]]
    np.testing.assert_allclose(fk_episode.closure, np.clip((100.0 - grip) / 100.0, 0, 1), atol=1e-12)
    tasks = pq.read_table(SAMPLE_DIR / "meta" / "tasks.parquet").to_pandas()
    episodes = pq.read_table(SAMPLE_DIR / "meta" / "episodes" / "chunk-000" / "file-000.parquet").to_pandas()
    assert fk_episode.instruction == list(episodes.loc[1, "tasks"])[0]
    assert fk_episode.task_id == f"task_{int(tasks.loc[fk_episode.instruction, 'task_index'])}"
    assert fk_episode.closure[:, 0].max() > 0.9 and fk_episode.closure[:, 0].min() < 0.1


def test_video_frames_are_those_lerobot_returns():
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    ep = source().load("episode_000001")
    ds = LeRobotDataset("local/so_arm_pair", root=SAMPLE_DIR, video_backend="pyav")
    start = ds.meta.episodes[1]["dataset_from_index"]
    mine = ep.cameras["head"].read([0, 45, 89])
    for k, i in enumerate((0, 45, 89)):
        theirs = (ds[start + i]["observation.images.front"].numpy().transpose(1, 2, 0) * 255).round()
        assert np.array_equal(mine[k], theirs.astype(np.uint8))
    assert ep.cameras["head"].num_frames() == ep.num_frames == 90


def test_one_arm_reports_the_idle_hand():
    cfg = sample_source_config("fk", cameras={})
    cfg.pop("left")
    cfg["idle_hand"] = {"position": [0.2, 0.25, 0.9]}
    ep = LeRobotSource(LeRobotSourceConfig(**cfg)).load("episode_000000")
    assert np.all(ep.ee_pos[:, 0] == [0.2, 0.25, 0.9]) and np.all(ep.closure[:, 0] == 0)
    both = source(cameras={}).load("episode_000000")
    np.testing.assert_array_equal(ep.ee_pos[:, 1], both.ee_pos[:, 1])
    with pytest.raises(ValueError, match="idle_hand"):
        cfg.pop("idle_hand")
        LeRobotSourceConfig(**cfg)


def test_config_errors_name_what_is_wrong(tmp_path):
    cfg = sample_source_config("fk")
    cfg["left"]["pose"]["joints"] = {"shoulder_pan": "left_shoulder_pan.deg"}
    cfg["right"]["pose"]["ee_frame"] = "no_such_link"
    cfg["cameras"] = {"head": "observation.images.top"}
    problems = dict(LeRobotSource.check_config(LeRobotSourceConfig(**cfg)))
    assert "no channel 'left_shoulder_pan.deg'" in problems["left"] and "left_shoulder_pan.pos" in problems["left"]
    assert "no frame 'no_such_link'" in problems["right"] and "gripper_frame_link" in problems["right"]
    assert "observation.images.front" in problems["cameras.head"]
    cfg = sample_source_config("fk")
    cfg["left"]["pose"]["robot"] = "so_arms"
    assert "robots are" in dict(LeRobotSource.check_config(LeRobotSourceConfig(**cfg)))["left"]
    assert LeRobotSource.check_config(LeRobotSourceConfig(**sample_source_config("fk"))) == []
    bad_root = LeRobotSourceConfig(**sample_source_config("fk", root=tmp_path))
    assert "no meta/info.json" in dict(LeRobotSource.check_config(bad_root))["root"]
    wrong = LeRobotSourceConfig(**sample_source_config("fk", episodes=[1, 7]))
    assert dict(LeRobotSource.check_config(wrong))["episodes"] == "episode indices [7] not in the dataset (0..1)"
    (tmp_path / "meta").mkdir()
    (tmp_path / "meta" / "info.json").write_text(json.dumps({"codebase_version": "v2.1", "features": {}}))
    assert "convert_dataset_v21_to_v30" in dict(LeRobotSource.check_config(bad_root))["root"]


# an Agibot-World dataset converted to LeRobot (observation.states.* columns; quaternions xyzw; gripper mm) --------

AGIBOT_FEATURES = {
    "observation.states.end.position": {"dtype": "float32", "shape": (6,), "names": None},
    "observation.states.end.orientation": {"dtype": "float32", "shape": (8,), "names": None},
    "observation.states.effector.position": {"dtype": "float32", "shape": (2,), "names": None},
}


def agibot_config(root: Path) -> dict:
    """What plugins/lerobot_source/README.md documents for a converted Agibot-World dataset."""
    arms = {}
    for h, side in enumerate(("left", "right")):
        arms[side] = {
            "pose": {"kind": "columns", "rotation_format": "quat_xyzw",
                     "position": {"column": "observation.states.end.position", "channels": [3 * h, 3 * h + 1, 3 * h + 2]},
                     "rotation": {"column": "observation.states.end.orientation",
                                  "channels": [4 * h, 4 * h + 1, 4 * h + 2, 4 * h + 3]}},
            "tool_offset": [0.0, 0.0, 0.143],
            "gripper": {"column": "observation.states.effector.position", "channel": h, "open": 120.0, "closed": 35.0}}
    return {"type": "lerobot", "root": str(root), "frame": "agibot_base", **arms}


def write_agibot_shaped(root: Path, frames: list[list[dict]]) -> Path:
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    ds = LeRobotDataset.create("test/agibot_lerobot", fps=30, features=AGIBOT_FEATURES, root=root, use_videos=False)
    for episode in frames:
        for f in episode:
            ds.add_frame({k: np.asarray(v, np.float32) for k, v in f.items()} | {"task": "pick up the cup"})
        ds.save_episode()
    ds.finalize()
    return root


def _agibot_frames(n: int, rng) -> tuple[list[dict], np.ndarray, np.ndarray]:
    quats = Rotation.random(2 * n, random_state=rng).as_quat().reshape(n, 2, 4)   # xyzw
    pos = rng.uniform(-0.5, 0.8, size=(n, 2, 3))
    grip = rng.uniform(35, 120, size=(n, 2))
    return ([{"observation.states.end.position": pos[i].ravel(), "observation.states.end.orientation": quats[i].ravel(),
              "observation.states.effector.position": grip[i]} for i in range(n)], pos, np.concatenate([quats, grip[..., None]], -1))


def test_converted_agibot_dataset_reads_by_configuration_alone(tmp_path):
    rng = np.random.default_rng(0)
    frames, pos, qg = _agibot_frames(12, rng)
    root = write_agibot_shaped(tmp_path / "agibot", [frames])
    ep = LeRobotSource(LeRobotSourceConfig(**agibot_config(root))).load("episode_000000")
    quat32 = qg[..., :4].astype(np.float32).astype(np.float64)
    quat32 /= np.linalg.norm(quat32, axis=-1, keepdims=True)
    want_wxyz = quat32[..., [3, 0, 1, 2]]
    assert np.abs(np.abs(np.sum(want_wxyz * ep.ee_quat, axis=-1)) - 1).max() < 1e-9
    z_axis = Rotation.from_quat(quat32.reshape(-1, 4)).as_matrix()[:, :, 2].reshape(12, 2, 3)
    np.testing.assert_allclose(ep.ee_pos, pos.astype(np.float32) + 0.143 * z_axis, atol=1e-6)
    np.testing.assert_allclose(ep.closure, (120.0 - qg[..., 4].astype(np.float32)) / 85.0, atol=1e-6)
    assert ep.frame == "agibot_base" and ep.instruction == "pick up the cup"
    # the same channels picked w first and read as wxyz give the same rotations
    cfg = agibot_config(root)
    for h, side in enumerate(("left", "right")):
        cfg[side]["pose"]["rotation_format"] = "quat_wxyz"
        cfg[side]["pose"]["rotation"]["channels"] = [4 * h + 3, 4 * h, 4 * h + 1, 4 * h + 2]
    wxyz = LeRobotSource(LeRobotSourceConfig(**cfg)).load("episode_000000")
    np.testing.assert_allclose(wxyz.ee_quat, ep.ee_quat, atol=1e-12)


def test_a_nan_or_a_bad_quaternion_fails_that_episode_alone(tmp_path):
    rng = np.random.default_rng(1)
    good, _, _ = _agibot_frames(8, rng)
    nan, _, _ = _agibot_frames(8, rng)
    nan[3]["observation.states.end.position"] = np.r_[np.nan, nan[3]["observation.states.end.position"][1:]]
    unnormed, _, _ = _agibot_frames(8, rng)
    unnormed[5]["observation.states.end.orientation"] = 2.0 * unnormed[5]["observation.states.end.orientation"]
    root = write_agibot_shaped(tmp_path / "agibot", [good, nan, unnormed])
    src = LeRobotSource(LeRobotSourceConfig(**agibot_config(root)))
    assert src.load("episode_000000").num_frames == 8
    with pytest.raises(EpisodeError, match="frame 3") as err:
        src.load("episode_000001")
    assert err.value.field == "observation.states.end.position" and err.value.episode == "episode_000001"
    assert err.value.file.endswith("file-000.parquet")
    with pytest.raises(EpisodeError, match="norm 2") as err:
        src.load("episode_000002")
    assert err.value.field == "observation.states.end.orientation"
    assert src.load("episode_000000").num_frames == 8


def test_gripper_outside_its_calibration_is_a_warning(tmp_path):
    frames, _, _ = _agibot_frames(6, np.random.default_rng(2))
    frames[2]["observation.states.effector.position"] = np.array([10.0, 60.0])
    root = write_agibot_shaped(tmp_path / "agibot", [frames])
    ep = LeRobotSource(LeRobotSourceConfig(**agibot_config(root))).load("episode_000000")
    assert ep.closure[2, 0] == 1.0
    assert any("left gripper" in w and "1 frames" in w for w in ep.meta["warnings"])


def test_sample_is_small_and_regenerable():
    from trajbooster_lerobot.sample.generate import episode_script, simulate

    size = sum(p.stat().st_size for p in SAMPLE_DIR.rglob("*") if p.is_file())
    assert size < 2_000_000
    info = json.loads((SAMPLE_DIR / "meta" / "info.json").read_text())
    assert info["codebase_version"].startswith("v3") and info["total_episodes"] == 2
    again = simulate(episode_script(1, 3.0), 20, render=False)
    np.testing.assert_array_equal(again["state"], raw("observation.state", 1)[:20].astype(np.float32))


def test_a_video_path_template_leaving_the_dataset_is_refused(tmp_path):
    import shutil

    root = shutil.copytree(SAMPLE_DIR, tmp_path / "sample")
    info = json.loads((root / "meta" / "info.json").read_text())
    info["video_path"] = "../../outside/{video_key}/chunk-{chunk_index:03d}/file-{file_index:03d}.mp4"
    (root / "meta" / "info.json").write_text(json.dumps(info))
    with pytest.raises(EpisodeError, match="outside the dataset folder") as err:
        LeRobotSource(LeRobotSourceConfig(**sample_source_config(root=root))).load("episode_000000")
    assert err.value.field == "video_path"


def test_unreadable_data_files_fail_each_episode_with_a_reason(tmp_path):
    import shutil

    root = shutil.copytree(SAMPLE_DIR, tmp_path / "sample")
    data = root / "data" / "chunk-000" / "file-000.parquet"
    data.write_bytes(data.read_bytes()[: data.stat().st_size // 2])
    src = LeRobotSource(LeRobotSourceConfig(**sample_source_config(root=root, cameras={})))
    assert src.episode_ids() == ["episode_000000", "episode_000001"]
    with pytest.raises(EpisodeError, match="cannot open") as err:
        src.load("episode_000001")
    assert err.value.episode == "episode_000001" and err.value.field == "data"
