"""GR00T-loadable exports (format v2.1 read the way Isaac-GR00T N1.5 reads it) and LeRobot interop
(the export merges with the project's G1 demos in ``aggregate_datasets``)."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest

from trajbooster.core.config import ExportConfig
from trajbooster.core.exporter import aggregate, resolve_config, write_lerobot_dataset
from trajbooster.core.video import ArrayVideo
from trajbooster.testing.fixtures import synthetic_target_episode

from .gr00t_n15_loader import N15Dataset

DEMOS = (Path(__file__).resolve().parents[1] / "plugins/unitree_g1_target/trajbooster_g1/demos/data/g1_sim_demos")
HORIZON = 16
# Isaac-GR00T's unitree_g1 data config reads these keys (its G1 full-body config adds legs / waist).
G1_KEYS = {"video": ["video.rs_view", "video.ego_view"],
           "state": ["state.left_arm", "state.right_arm", "state.left_hand", "state.right_hand", "state.legs",
                     "state.base_pose", "state.base_orientation"],
           "action": ["action.left_arm", "action.right_arm", "action.left_hand", "action.right_hand", "action.base",
                      "action.base_velocity", "action.base_height"],
           "language": ["annotation.human.task_description"]}
DELTAS = {"video": [0], "state": [0], "action": list(range(HORIZON)), "language": [0]}


def g1_robot_type() -> str:
    from trajbooster.core.plugins import get_registry

    return get_registry().create("retarget", {"type": "g1_hierarchical", "num_envs": 1}).robot_type


def g1_episode(seed: int, num_frames: int, hw: tuple[int, int] = (32, 32)):
    """A target episode in the G1 layouts with random state / action and a frame-indexed video."""
    from trajbooster_g1.retarget.output import layouts

    state_layout, action_layout = layouts()
    rng = np.random.default_rng(seed)
    h, w = hw
    frames = np.zeros((num_frames, h, w, 3), dtype=np.uint8)
    frames[..., 0] = (40 + 50 * seed) % 256
    for i in range(num_frames):  # a bright bar moving one column per frame: a frame off by one differs visibly
        frames[i, :, (i * 2) % (w - 3):(i * 2) % (w - 3) + 3] = 255
        frames[i, : (i % h), :2, 1] = 200
    base = synthetic_target_episode(seed, num_frames=num_frames)
    return dataclasses.replace(
        base, episode_id=f"g1_{seed}", instruction=f"task {seed % 2}",
        state=rng.normal(size=(num_frames, state_layout.dim)).astype(np.float32),
        action=rng.normal(size=(num_frames, action_layout.dim)).astype(np.float32),
        state_layout=state_layout, action_layout=action_layout, cameras={"head": ArrayVideo(frames, f"g1_{seed}")})


def expected_chunk(ep, group: str, base: int, absolute: bool) -> np.ndarray:
    """Action rows ``base .. base + 15`` of ``group``, padded as GR00T pads (computed from the episode)."""
    cols = [ep.action_layout.index(n) for n in ep.action_layout.group(group).names]
    rows = []
    for t in range(base, base + HORIZON):
        if t < ep.num_frames:
            rows.append(ep.action[t, cols])
        else:
            rows.append(ep.action[-1, cols] if absolute else np.zeros(len(cols), np.float32))
    return np.stack(rows)


@pytest.fixture(scope="module")
def v21_export(tmp_path_factory):
    """Three G1 episodes (odd and even lengths) in two v3 shards, aggregated as format v2.1."""
    tmp = tmp_path_factory.mktemp("gr00t")
    episodes = [g1_episode(0, 23), g1_episode(1, 30), g1_episode(2, 17)]
    cfg = resolve_config(ExportConfig(repo_id="test/g1_v21", image_size=None, shard_size=2), g1_robot_type())
    shard_cfg = cfg.model_copy(update={"format": "v3"})
    shards = [write_lerobot_dataset(episodes[:2], tmp / "s0", shard_cfg),
              write_lerobot_dataset(episodes[2:], tmp / "s1", shard_cfg)]
    root = aggregate(shards, tmp / "dataset", cfg.model_copy(update={"format": "v2.1"}), v3_root=tmp / "v3")
    return episodes, root, tmp / "v3"


def test_gr00t_n15_loader_reads_groups_of_a_v21_export(v21_export):
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    episodes, root, v3 = v21_export
    ds = N15Dataset(root, G1_KEYS, DELTAS)
    info = json.loads((root / "meta/info.json").read_text())
    assert info["codebase_version"] == "v2.1" and info["robot_type"] == "unitree_g1"
    assert ds.lengths == {0: 23, 1: 30, 2: 17}
    assert ds.video_meta["rs_view"] == {"resolution": (32, 32), "channels": 3, "fps": 30}
    assert ds.modality.action["base"].absolute is False and ds.modality.action["left_arm"].absolute is True
    assert ds.modality.state["base_orientation"].rotation_type == "quaternion"
    lerobot_v3 = LeRobotDataset("test/g1_v21", root=v3, video_backend="pyav")
    offsets = np.cumsum([0] + [ep.num_frames for ep in episodes])
    for e, ep in enumerate(episodes):
        for base in (0, ep.num_frames // 2, ep.num_frames - 3):
            step = ds.step(e, base)
            for group in ("left_arm", "right_hand", "legs", "base_pose"):
                cols = ep.state_layout.indices(ep.state_layout.group(group).names)
                np.testing.assert_array_equal(step[f"state.{group}"], ep.state[[base]][:, cols])
            quat = ep.state_layout.indices(["qw", "qx", "qy", "qz"])
            np.testing.assert_array_equal(step["state.base_orientation"], ep.state[[base]][:, quat])
            for group in ("left_arm", "right_arm", "left_hand", "right_hand"):
                np.testing.assert_array_equal(step[f"action.{group}"], expected_chunk(ep, group, base, True))
            np.testing.assert_array_equal(step["action.base"], expected_chunk(ep, "base", base, False))
            np.testing.assert_array_equal(step["action.base_velocity"], expected_chunk(ep, "base", base, False)[:, :3])
            assert step["annotation.human.task_description"] == [ep.instruction]
            # The per-episode video holds the same pixels as LeRobot's v3 decoding of that frame.
            v3_frame = lerobot_v3[int(offsets[e]) + base]["observation.images.ego_view"].numpy()
            v3_frame = np.round(v3_frame.transpose(1, 2, 0) * 255).astype(np.uint8)
            np.testing.assert_array_equal(step["video.rs_view"][0], v3_frame)
            np.testing.assert_array_equal(step["video.ego_view"][0], v3_frame)
            src = ep.cameras["head"].read([base])[0].astype(float)
            assert np.abs(step["video.rs_view"][0] - src).mean() < 12


def test_v21_statistics_slice_per_group_and_match_the_data(v21_export):
    episodes, root, _ = v21_export
    ds = N15Dataset(root, G1_KEYS, DELTAS)
    actions = np.concatenate([ep.action for ep in episodes]).astype(np.float64)
    cols = episodes[0].action_layout.indices(episodes[0].action_layout.group("base").names)
    got = ds.stats["action"]["base"]
    assert set(got) == {"max", "min", "mean", "std", "q01", "q99"}
    np.testing.assert_allclose(got["mean"], actions[:, cols].mean(0), rtol=1e-6)
    np.testing.assert_allclose(got["std"], actions[:, cols].std(0), rtol=1e-6)
    np.testing.assert_allclose(got["q99"], np.quantile(actions[:, cols], 0.99, axis=0), rtol=1e-6)
    np.testing.assert_allclose(got["max"], actions[:, cols].max(0), rtol=1e-6)


def test_v21_layout_files(v21_export):
    episodes, root, _ = v21_export
    meta = root / "meta"
    assert [json.loads(x)["episode_index"] for x in (meta / "episodes.jsonl").read_text().splitlines()] == [0, 1, 2]
    assert {json.loads(x)["task"] for x in (meta / "tasks.jsonl").read_text().splitlines()} == {"task 0", "task 1"}
    stats = [json.loads(x) for x in (meta / "episodes_stats.jsonl").read_text().splitlines()]
    assert stats[1]["stats"]["action"]["count"] == [30]
    assert sorted(p.name for p in (root / "data/chunk-000").iterdir()) == [
        "episode_000000.parquet", "episode_000001.parquet", "episode_000002.parquet"]
    assert (root / "videos/chunk-000/observation.images.ego_view/episode_000002.mp4").is_file()
    assert [r["episode_id"] for r in json.loads((meta / "trajbooster_episodes.json").read_text())] == [
        "g1_0", "g1_1", "g1_2"]
    assert not (root.parent / "dataset.partial").exists() and not (root.parent / "dataset.v3.partial").exists()


def test_export_without_robot_type_is_refused(tmp_path):
    with pytest.raises(ValueError, match="export.robot_type"):
        write_lerobot_dataset([g1_episode(0, 5)], tmp_path / "ds", ExportConfig(image_size=None))


@pytest.mark.skipif(not (DEMOS / "meta/info.json").is_file(), reason="G1 demos not shipped")
def test_aggregate_datasets_merges_the_export_with_the_g1_demos(tmp_path):
    from lerobot.datasets.aggregate import aggregate_datasets
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    demos_info = json.loads((DEMOS / "meta/info.json").read_text())
    hw = tuple(demos_info["features"]["observation.images.ego_view"]["shape"][:2])
    episodes = [g1_episode(5, 20, hw), g1_episode(6, 25, hw)]
    cfg = resolve_config(ExportConfig(repo_id="test/g1_export", image_size=hw), g1_robot_type())
    export = write_lerobot_dataset(episodes, tmp_path / "export", cfg)
    aggregate_datasets(repo_ids=["test/g1_export", "trajbooster/g1_sim_demos"], aggr_repo_id="test/cotrain",
                       roots=[export, DEMOS], aggr_root=tmp_path / "cotrain")
    ds = LeRobotDataset("test/cotrain", root=tmp_path / "cotrain", video_backend="pyav")
    assert ds.meta.robot_type == "unitree_g1"
    assert ds.num_episodes == 2 + demos_info["total_episodes"]
    assert ds.num_frames == 45 + demos_info["total_frames"]
    np.testing.assert_array_equal(ds[22]["action"].numpy(), episodes[1].action[2])
    demo = LeRobotDataset("trajbooster/g1_sim_demos", root=DEMOS, video_backend="pyav")
    np.testing.assert_array_equal(ds[45 + 7]["observation.state"].numpy(), demo[7]["observation.state"].numpy())
    # The check the export used to fail: another robot_type is refused.
    other = write_lerobot_dataset(episodes[:1], tmp_path / "other", cfg.model_copy(update={"robot_type": "g1_x"}))
    with pytest.raises(ValueError, match="robot_type"):
        aggregate_datasets(repo_ids=["a", "b"], aggr_repo_id="c", roots=[other, DEMOS], aggr_root=tmp_path / "bad")


def test_pipeline_with_format_v21_writes_the_gr00t_layout_and_trains_from_v3(tmp_path, toy_registry):
    from trajbooster.core.config import parse_run_config
    from trajbooster.core.pipeline import Pipeline

    from .test_pipeline import load_dataset, toy_config

    cfg = parse_run_config(toy_config(tmp_path / "run", export={"image_size": [32, 32], "shard_size": 2,
                                                                "repo_id": "test/toy", "format": "v2.1"}),
                           toy_registry)
    pipeline = Pipeline(cfg, toy_registry)
    pipeline.run(["retarget", "export"])
    root = tmp_path / "run" / "dataset"
    info = json.loads((root / "meta/info.json").read_text())
    assert info["codebase_version"] == "v2.1" and info["total_episodes"] == 4
    assert info["robot_type"] == "toy_tracker"  # not set in the config: the retarget model's (default) name
    ds = N15Dataset(root, {"state": ["state.left_wrist"], "action": ["action.base"], "video": ["video.rs_view"],
                           "language": ["annotation.human.task_description"]}, DELTAS)
    step = ds.step(3, 0)
    assert step["state.left_wrist"].shape == (1, 3) and step["action.base"].shape == (HORIZON, 4)
    assert step["video.rs_view"].shape == (1, 32, 32, 3)
    v3 = load_dataset(tmp_path / "run" / "export" / "dataset_v3")
    assert v3.num_episodes == 4 and pipeline.lerobot_dataset() == tmp_path / "run" / "export" / "dataset_v3"
    np.testing.assert_array_equal(np.stack(ds.trajectory(3)["action"].to_numpy()),
                                  np.stack([v3[i]["action"].numpy() for i in range(len(v3) - 30, len(v3))]))
    before = (root / "meta/info.json").stat().st_mtime_ns
    Pipeline(cfg, toy_registry).run(["retarget", "export"])  # resumed: nothing to redo
    assert (root / "meta/info.json").stat().st_mtime_ns == before
    back = parse_run_config(toy_config(tmp_path / "run", export={"image_size": [32, 32], "shard_size": 2,
                                                                 "repo_id": "test/toy"}), toy_registry)
    Pipeline(back, toy_registry).run(["retarget", "export"])  # back to v3: dataset/ is v3, the copy is gone
    assert load_dataset(root).num_episodes == 4 and not (tmp_path / "run" / "export" / "dataset_v3").exists()


def test_a_video_key_alias_must_name_an_exported_camera():
    from pydantic import ValidationError

    with pytest.raises(ValidationError, match="gr00t_video_keys: 'rs_view' names camera 'ego_view', which is not"):
        ExportConfig(cameras={"head": "front"}, gr00t_video_keys={"rs_view": "ego_view"})
    with pytest.raises(ValidationError, match="'wrist' is already the name of camera 'wrist'"):
        ExportConfig(cameras={"head": "front", "hand": "wrist"}, gr00t_video_keys={"wrist": "front"})
    assert ExportConfig(cameras={"head": "front", "hand": "wrist"}).video_aliases() == {"rs_view": "front"}
    assert ExportConfig(cameras={"head": "rs_view"}).video_aliases() == {}
    assert ExportConfig(gr00t_video_keys={}).video_aliases() == {}
