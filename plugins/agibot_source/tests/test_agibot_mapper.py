"""Workspace mapper: the paper's per-axis rules, clipping flags, statistics (files and a LeRobot dataset)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Literal

import numpy as np
import pytest
from pydantic import ValidationError

from trajbooster.core import plugins
from trajbooster.core.config import ComponentConfig
from trajbooster.core.errors import EpisodeError
from trajbooster.core.hookspecs import hookimpl
from trajbooster.core.interfaces import Kinematics
from trajbooster.core.rotations import quat_multiply
from trajbooster.core.types import JointTrajectory
from trajbooster.testing.fixtures import synthetic_episode
from trajbooster_agibot.config import AgibotMapperConfig
from trajbooster_agibot.mapper import AgibotToTarget

TARGET = {"left": {"x": {"mean": 0.30, "std": 0.05}, "y": {"mean": 0.15, "std": 0.05}, "z": {"mean": 0.9, "std": 0.1}},
          "right": {"x": {"mean": 0.32, "std": 0.04}, "y": {"mean": -0.15, "std": 0.05}, "z": {"mean": 0.9, "std": 0.1}},
          "frames": 100, "episodes": 2, "provenance": {"kind": "hand-written test statistics"}}


@pytest.fixture
def target_json(tmp_path: Path) -> Path:
    path = tmp_path / "target.json"
    path.write_text(json.dumps(TARGET))
    return path


def _episodes(n: int = 4):
    return [synthetic_episode(seed=s, num_frames=40, with_video=False) for s in range(n)]


TO_TARGET_AXES = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [1.0, 0.0, 0.0]])
"""Columns: the target wrist's x, y, z axes in the Agibot flange frame."""


def _matrix(q_wxyz: np.ndarray) -> np.ndarray:
    from scipy.spatial.transform import Rotation

    return Rotation.from_quat(q_wxyz.reshape(-1, 4)[:, [1, 2, 3, 0]]).as_matrix().reshape(q_wxyz.shape[:-1] + (3, 3))


def test_per_axis_rules_and_clip_flags(target_json):
    m = AgibotToTarget(AgibotMapperConfig(target_stats=target_json))
    assert not m.fitted
    with pytest.raises(RuntimeError, match="no statistics"):
        m.map(_episodes(1)[0])
    eps = _episodes()
    m.fit(eps)
    assert m.fitted
    ep = eps[0]
    pos = ep.ee_pos.copy()
    pos[5, 0, 2] = 1.4   # above z_max
    pos[9, 1, 2] = 0.05  # below z_min
    out = m.map(ep.replace(ee_pos=pos))
    src_mean, src_std = m.source.mean, m.source.std
    tgt_mean, tgt_std = np.array([[0.30, 0.15, 0.9], [0.32, -0.15, 0.9]]), np.array([[0.05, 0.05, 0.1], [0.04, 0.05, 0.1]])
    np.testing.assert_allclose(out.ee_pos[..., 0], (pos[..., 0] - src_mean[:, 0]) / src_std[:, 0] * tgt_std[:, 0] + tgt_mean[:, 0])
    np.testing.assert_allclose(out.ee_pos[..., 1], 0.6667 * pos[..., 1])
    np.testing.assert_allclose(out.ee_pos[..., 2], np.clip(pos[..., 2], 0.15, 1.25))
    assert out.clipped.dtype == bool and out.clipped.shape == (40,)
    assert set(np.flatnonzero(out.clipped)) == {5, 9}
    assert out.frame == "target_workspace" == AgibotToTarget.target_frame
    # default axes: the target wrist's x is the Agibot flange's z (approach), y its x, z its y
    np.testing.assert_allclose(_matrix(out.ee_quat), _matrix(ep.ee_quat) @ TO_TARGET_AXES, atol=1e-12)
    assert out.meta["workspace_mapping"]["clipped_frames"] == 2


def test_fit_episodes_end_with_target_x_statistics(target_json):
    eps = _episodes()
    m = AgibotToTarget(AgibotMapperConfig(target_stats=target_json))
    m.fit(eps)
    x = np.concatenate([m.map(e).ee_pos for e in eps])[..., 0]
    np.testing.assert_allclose(x.mean(axis=0), [0.30, 0.32], atol=1e-12)
    np.testing.assert_allclose(x.std(axis=0), [0.05, 0.04], atol=1e-12)


def test_config_options(target_json):
    m = AgibotToTarget(AgibotMapperConfig(target_stats=target_json, beta=0.5, z_min=0.5, z_max=0.95,
                                          frame_rotation=(np.cos(np.pi / 4), 0, 0, np.sin(np.pi / 4)),
                                          ee_axes_rotation=(1, 0, 0, 0)))
    eps = _episodes()
    m.fit(eps)
    out = m.map(eps[0])
    rotated_y = eps[0].ee_pos[..., 0]  # a +90 deg yaw sends x to y
    np.testing.assert_allclose(out.ee_pos[..., 1], 0.5 * rotated_y, atol=1e-12)
    assert out.ee_pos[..., 2].max() <= 0.95 and out.ee_pos[..., 2].min() >= 0.5
    q = quat_multiply(np.array([np.cos(np.pi / 4), 0, 0, np.sin(np.pi / 4)]), eps[0].ee_quat)
    q *= np.where(q[..., :1] < 0, -1, 1)
    np.testing.assert_allclose(out.ee_quat, q, atol=1e-12)
    with pytest.raises(ValidationError, match="z_min"):
        AgibotMapperConfig(z_min=1.0, z_max=0.5)


def test_bad_episode_frame_and_values(target_json):
    m = AgibotToTarget(AgibotMapperConfig(target_stats=target_json))
    eps = _episodes()
    m.fit(eps)
    with pytest.raises(EpisodeError, match="field frame"):
        m.map(eps[0].replace(frame="target_workspace"))
    pos = eps[0].ee_pos.copy()
    pos[3, 0, 0] = np.nan
    with pytest.raises(EpisodeError, match="field ee_pos: non-finite"):
        m.map(eps[0].replace(ee_pos=pos))
    with pytest.raises(ValueError, match="frame"):
        m.fit([eps[0].replace(frame="elsewhere")])


def test_state_dict_round_trip(tmp_path, target_json, make_source):
    m = AgibotToTarget(AgibotMapperConfig(target_stats=target_json))
    m.fit(make_source(task_ids=["101", "103"]).episodes())
    state = m.state_dict()
    assert state["source"]["episodes"] == 6 and state["source"]["provenance"]["episode_ids"][0] == "101-1010000"
    assert state["target"]["provenance"]["file"] == str(target_json)
    assert "computed_at" in state["source"]["provenance"] and "versions" in state["source"]["provenance"]
    path = m.save(tmp_path / "stats.json")
    again = AgibotToTarget(AgibotMapperConfig(stats=path))
    assert again.fitted and again.state_dict() == json.loads(path.read_text())
    third = AgibotToTarget(AgibotMapperConfig())
    third.load_state_dict(json.loads(json.dumps(state)))
    ep = make_source(task_ids=["104"]).load("104-1040000")
    np.testing.assert_array_equal(again.map(ep).ee_pos, m.map(ep).ee_pos)
    np.testing.assert_array_equal(third.map(ep).ee_pos, m.map(ep).ee_pos)
    with pytest.raises(ValueError, match="format"):
        third.load_state_dict({"format": "other"})


# --- target statistics from a LeRobot dataset through a Kinematics component ------------------------
L1, L2 = 0.3, 0.25


class ToyKinConfig(ComponentConfig):
    type: Literal["toy_two_link"] = "toy_two_link"
    shoulder_z: float = 1.0


class ToyTwoLink(Kinematics):
    """Two planar links per arm in the x-z plane; shoulders at (0, +-0.15, shoulder_z)."""

    @property
    def joint_names(self):
        return ("left_shoulder", "left_elbow", "right_shoulder", "right_elbow")

    def ee_poses(self, joints: JointTrajectory):
        q = joints.select(self.joint_names).reshape(-1, 2, 2)
        a, b = q[..., 0], q[..., 0] + q[..., 1]
        pos = np.stack([L1 * np.cos(a) + L2 * np.cos(b), np.broadcast_to([0.15, -0.15], a.shape),
                        self.config.shoulder_z - L1 * np.sin(a) - L2 * np.sin(b)], axis=-1)
        quat = np.zeros(pos.shape[:2] + (4,))
        quat[..., 0] = 1.0
        return pos, quat


class ToyPlugin:
    @hookimpl
    def trajbooster_register(self, registry):
        registry.add("kinematics", "toy_two_link", ToyTwoLink, ToyKinConfig)


@pytest.fixture(scope="module")
def lerobot_dataset(tmp_path_factory):
    """A tiny LeRobot v3 dataset whose state names are in a different order than the kinematics'."""
    import os

    os.environ.setdefault("HF_HUB_OFFLINE", "1")
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    root = tmp_path_factory.mktemp("lerobot") / "teleop"
    names = ["right_elbow", "waist", "left_shoulder", "right_shoulder", "left_elbow"]
    ds = LeRobotDataset.create("test/toy_teleop", fps=30, root=root, robot_type="toy", use_videos=False,
                               features={"observation.state": {"dtype": "float32", "shape": (5,), "names": names}})
    rng = np.random.default_rng(0)
    rows = []
    for _ in range(2):
        for _ in range(25):
            q = rng.uniform([0.5, -1, 0.2, 0.2, 0.3], [1.2, 1, 0.9, 0.9, 1.1]).astype(np.float32)
            rows.append(q)
            ds.add_frame({"observation.state": q, "task": "reach"})
        ds.save_episode()
    ds.finalize()
    return root, names, np.array(rows, dtype=np.float64)


def test_target_stats_from_lerobot_dataset(lerobot_dataset, monkeypatch):
    root, names, rows = lerobot_dataset
    loaded = plugins.load_plugins(extra=[ToyPlugin()])
    monkeypatch.setattr(plugins, "get_plugins", lambda: loaded)
    cfg = AgibotMapperConfig(target_dataset={"root": root, "kinematics": {"type": "toy_two_link", "shoulder_z": 1.1}})
    m = AgibotToTarget(cfg)
    m.fit(_episodes(2))
    kin = ToyTwoLink(ToyKinConfig(shoulder_z=1.1))
    expect, _ = kin.ee_poses(JointTrajectory(tuple(names), rows))
    np.testing.assert_allclose(m.target.mean, expect.mean(axis=0), atol=1e-6)
    np.testing.assert_allclose(m.target.std, expect.std(axis=0), atol=1e-6)
    assert m.target.frames == 50 and m.target.episodes == 2
    prov = m.target.provenance
    assert prov["kind"] == "lerobot_dataset" and prov["robot_type"] == "toy" and prov["total_frames"] == 50
    assert prov["kinematics"]["type"] == "toy_two_link"


def test_target_dataset_config_errors(lerobot_dataset, monkeypatch, target_json):
    root, _, _ = lerobot_dataset
    loaded = plugins.load_plugins(extra=[ToyPlugin()])
    monkeypatch.setattr(plugins, "get_plugins", lambda: loaded)
    with pytest.raises(ValidationError, match="either target_stats or target_dataset"):
        AgibotMapperConfig(target_stats=target_json, target_dataset={"root": root, "kinematics": {"type": "toy_two_link"}})
    with pytest.raises(ValidationError, match="unknown kinematics type 'nope'; known: .*toy_two_link"):
        AgibotMapperConfig(target_dataset={"root": root, "kinematics": {"type": "nope"}})
    cfg = AgibotMapperConfig(target_dataset={"root": root, "kinematics": {"type": "toy_two_link"},
                                             "state_key": "action"})
    with pytest.raises(ValueError, match="no feature 'action'"):
        AgibotToTarget(cfg).fit(_episodes(1))
