"""LeRobot v3 export: features from layouts, modality.json, atomic shards, loads back offline."""

from __future__ import annotations

import json

import numpy as np
import pytest

from trajbooster.core.config import ExportConfig
from trajbooster.core.errors import EpisodeError
from trajbooster.core.exporter import aggregate, exported_ids, read_manifest, write_lerobot_dataset
from trajbooster.core.video import ArrayVideo
from trajbooster.testing.fixtures import synthetic_target_episode

CFG = ExportConfig(image_size=(32, 32), cameras={"head": "ego_view"}, repo_id="test/triplets", robot_type="toy")


def load(root):
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    return LeRobotDataset("test/triplets", root=root, video_backend="pyav")


def test_roundtrip_values_names_and_modality(tmp_path):
    eps = [synthetic_target_episode(i, num_frames=20) for i in range(2)]
    root = write_lerobot_dataset(eps, tmp_path / "ds", CFG)
    ds = load(root)
    assert ds.num_episodes == 2 and ds.num_frames == 40
    assert ds.meta.features["action"]["names"] == list(eps[0].action_layout.names)
    item = ds[25]
    np.testing.assert_allclose(item["action"].numpy(), eps[1].action[5], rtol=1e-6)
    np.testing.assert_allclose(item["observation.state"].numpy(), eps[1].state[5], rtol=1e-6)
    assert item["task"] == eps[1].instruction
    assert tuple(item["observation.images.ego_view"].shape) == (3, 32, 32)
    modality = json.loads((root / "meta/modality.json").read_text())
    assert modality["action"]["base"] == {"start": 6, "end": 10, "absolute": False, "dtype": "float32",
                                          "original_key": "action"}
    assert modality["state"]["left_arm"] == {"start": 0, "end": 2, "absolute": True, "dtype": "float32",
                                             "original_key": "observation.state"}
    assert modality["video"]["rs_view"]["original_key"] == "observation.images.ego_view"
    assert json.loads((root / "meta/info.json").read_text())["robot_type"] == "toy"
    assert modality["video"]["ego_view"]["original_key"] == "observation.images.ego_view"
    assert [r["episode_id"] for r in read_manifest(root)] == ["synthetic_0", "synthetic_1"]
    assert not (tmp_path / "ds.partial").exists()


def test_bad_video_episode_is_reported_and_others_written(tmp_path):
    good = synthetic_target_episode(0, num_frames=20)
    short = synthetic_target_episode(1, num_frames=20)
    short = type(short)(**{**short.__dict__, "cameras": {"head": ArrayVideo(short.cameras["head"].read()[:5])}})
    errors = []
    root = write_lerobot_dataset([short, good], tmp_path / "ds", CFG, on_error=errors.append)
    assert len(errors) == 1 and errors[0].episode == "synthetic_1" and "5 frames" in str(errors[0])
    assert [r["episode_id"] for r in read_manifest(root)] == ["synthetic_0"]
    with pytest.raises(EpisodeError, match="no camera 'head'"):
        nocam = type(good)(**{**good.__dict__, "cameras": {}})
        write_lerobot_dataset([nocam], tmp_path / "ds2", CFG)


def test_interrupted_shard_is_ignored_and_aggregate_has_each_episode_once(tmp_path):
    shards = tmp_path / "shards"
    a = write_lerobot_dataset([synthetic_target_episode(i, 20) for i in range(2)], shards / "s0", CFG)
    b = write_lerobot_dataset([synthetic_target_episode(i, 20) for i in range(2, 4)], shards / "s1", CFG)
    # A crash while writing a third shard leaves only its .partial folder behind.
    (shards / "s2.partial" / "meta").mkdir(parents=True)
    (shards / "s2.partial" / "meta" / "info.json").write_text("{truncated")
    assert set(exported_ids(shards)) == {f"synthetic_{i}" for i in range(4)}
    root = aggregate([a, b], tmp_path / "dataset", CFG)
    ds = load(root)
    assert ds.num_episodes == 4
    ids = [r["episode_id"] for r in read_manifest(root)]
    assert ids == [f"synthetic_{i}" for i in range(4)] and len(set(ids)) == 4
    # Each episode's frames come back in its own slot.
    ep_idx = np.array([int(ds.hf_dataset[i]["episode_index"]) for i in range(len(ds))])
    assert np.bincount(ep_idx).tolist() == [20, 20, 20, 20]


def test_video_breaking_mid_episode_drops_only_that_episode(tmp_path):
    from trajbooster.core.video import VideoError

    class Breaks(ArrayVideo):
        def iter_frames(self):
            for i, f in enumerate(self.frames):
                if i == 7:
                    raise VideoError(f"{self.uri}: corrupt packet")
                yield f

    good = synthetic_target_episode(0, num_frames=20)
    bad = synthetic_target_episode(1, num_frames=20)
    bad = type(bad)(**{**bad.__dict__, "cameras": {"head": Breaks(bad.cameras["head"].read(), "broken")}})
    errors = []
    root = write_lerobot_dataset([good, bad, synthetic_target_episode(2, num_frames=20)], tmp_path / "ds", CFG,
                                 on_error=errors.append)
    assert len(errors) == 1 and errors[0].episode == "synthetic_1" and "frame 7" in str(errors[0])
    ds = load(root)
    assert ds.num_episodes == 2 and ds.num_frames == 40
    np.testing.assert_allclose(ds[25]["action"].numpy(), synthetic_target_episode(2, num_frames=20).action[5], rtol=1e-6)


def test_observation_extras_become_features_and_a_bad_one_is_reported(tmp_path):
    """``observation_extras``: a (T, D) extra is written frame by frame, a (D,) one repeated; an episode whose
    extra has the wrong width is left out with its id and field named, and the others are written."""
    import dataclasses

    eps = [synthetic_target_episode(i, num_frames=10) for i in range(3)]
    per_frame = np.arange(20, dtype=np.float32).reshape(10, 2)
    eps[0] = dataclasses.replace(eps[0], extras={"scene": per_frame})
    eps[1] = dataclasses.replace(eps[1], extras={"scene": np.array([0.25, -1.5])})
    eps[2] = dataclasses.replace(eps[2], extras={"scene": np.zeros(3)})
    cfg = CFG.model_copy(update={"observation_extras": {"scene": ["obj_x", "goal_x"]}})
    errors = []
    root = write_lerobot_dataset(eps, tmp_path / "ds", cfg, on_error=errors.append)
    assert len(errors) == 1 and errors[0].episode == "synthetic_2" and errors[0].field == "extras.scene"
    ds = load(root)
    assert ds.meta.features["observation.scene"]["names"] == ["obj_x", "goal_x"]
    assert ds[7]["observation.scene"].tolist() == [14.0, 15.0]
    assert ds[13]["observation.scene"].tolist() == [0.25, -1.5]
