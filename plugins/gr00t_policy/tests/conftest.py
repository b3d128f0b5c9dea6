"""Shared fixtures: one small triplet dataset (LeRobot v3, video) for the whole session."""

from __future__ import annotations

import os

import pytest

os.environ.setdefault("HF_HUB_OFFLINE", "1")


@pytest.fixture(autouse=True, scope="session")
def _one_thread():
    """One torch thread: on a shared 2-core machine more threads make the tiny model far slower."""
    import torch

    before = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(before)


@pytest.fixture(scope="session")
def triplet_dataset(tmp_path_factory):
    """8 episodes x 40 frames, 32 x 48 video, two tasks; episodes 6 and 7 are held out in tests."""
    from trajbooster_gr00t.synthetic import synthetic_triplets, write_dataset

    root = tmp_path_factory.mktemp("gr00t") / "triplets"
    return write_dataset(synthetic_triplets(8, seed=3), root)


def tiny_config(**overrides):
    """A gr00t_flow config small and quick enough for unit tests."""
    cfg = {"type": "gr00t_flow", "preset": "tiny", "device": "cpu", "image_size": [32, 32], "threads": 1,
           "ppt": {"steps": 4, "batch_size": 8, "log_every": 2},
           "post_train": {"steps": 3, "batch_size": 8, "log_every": 1}}
    cfg.update(overrides)
    return cfg


def make_policy(**overrides):
    """Build the policy through the registry, as a run would."""
    from trajbooster.core.plugins import get_registry

    return get_registry().create("policy", tiny_config(**overrides))


def parquet_columns(root):
    """State, action, episode and frame columns of a LeRobot v3 dataset, read straight from its parquet files
    (independently of the code under test)."""
    import numpy as np
    import pyarrow.parquet as pq

    tables = [pq.read_table(p).to_pydict() for p in sorted((root / "data").rglob("*.parquet"))]
    keys = ("observation.state", "action", "episode_index", "frame_index")
    return {k: np.asarray(sum((t[k] for t in tables), []), dtype=np.float64) for k in keys}
