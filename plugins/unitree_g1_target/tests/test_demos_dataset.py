"""The committed default G1 demo dataset: loads in LeRobot, holds the documented episodes and tasks, is small,
and its first episode is reproduced by retargeting the same seeded script again."""

from collections import Counter

import numpy as np
import pytest

from trajbooster.core.exporter import read_manifest
from trajbooster_g1.demos.generate import (
    DEFAULT_DATASET,
    default_components,
    draw_scripts,
    load_scenes,
    retarget_scripts,
)
from trajbooster_g1.demos.tasks import VARIANTS
from trajbooster_g1.retarget.output import ACTION_LAYOUT, STATE_LAYOUT

EPISODES_PER_VARIANT = 3  # documented in demos/data/README.md


@pytest.fixture(scope="module")
def dataset():
    import os

    os.environ.setdefault("HF_HUB_OFFLINE", "1")
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    return LeRobotDataset("trajbooster/g1_sim_demos", root=DEFAULT_DATASET, video_backend="pyav")


def test_documented_episodes_and_tasks(dataset):
    assert dataset.num_episodes == EPISODES_PER_VARIANT * len(VARIANTS) == 12
    assert dataset.fps == 30
    assert set(dataset.meta.tasks.index) == {v.instruction for v in VARIANTS}
    ids = [r["episode_id"] for r in read_manifest(DEFAULT_DATASET)]
    assert Counter(i.rsplit("_", 1)[0] for i in ids) == {v.key: EPISODES_PER_VARIANT for v in VARIANTS}
    assert all(r["valid_fraction"] == 1.0 for r in read_manifest(DEFAULT_DATASET))
    assert sorted(load_scenes(DEFAULT_DATASET)) == sorted(ids)
    assert dataset.features["observation.state"]["names"] == list(STATE_LAYOUT.names)
    assert dataset.features["action"]["names"] == list(ACTION_LAYOUT.names)
    assert dataset.features["observation.images.ego_view"]["shape"] == (128, 128, 3)
    frames = dataset.meta.episodes["length"]
    assert all(180 <= n <= 240 for n in frames)  # 6-8 s at 30 fps
    readme = (DEFAULT_DATASET.parent / "README.md").read_text()
    assert "trajbooster g1-make-demos" in readme and "12 episodes" in readme


def test_small_and_not_blank(dataset):
    size = sum(p.stat().st_size for p in DEFAULT_DATASET.rglob("*") if p.is_file())
    assert size < 5e6
    img = dataset[100]["observation.images.ego_view"]
    assert tuple(img.shape) == (3, 128, 128) and float(img.std()) > 0.05


def test_first_episode_is_reproduced_from_its_seed(dataset):
    items = draw_scripts(EPISODES_PER_VARIANT, seed=0)[:1]
    model, hands = default_components(num_envs=1)
    (ep,) = retarget_scripts(items, model, hands)
    stored = np.stack([dataset[i]["observation.state"].numpy() for i in range(ep.num_frames)])
    assert ep.num_frames == dataset.meta.episodes["length"][0]
    assert np.allclose(ep.state, stored, atol=1e-3)
