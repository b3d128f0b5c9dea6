"""The committed sample is what the generator writes from seed 0 (one task regenerated, with video)."""

from __future__ import annotations

import json
import os

import h5py
import numpy as np

from trajbooster.core.video import Mp4Video
from trajbooster_agibot.layout import proprio_path, task_info_path, video_path
from trajbooster_agibot.sample.generate import generate
from trajbooster_agibot.source import sample_root


def _arrays(path):
    out = {}
    with h5py.File(path, "r") as f:
        f.visititems(lambda k, v: out.__setitem__(k, v[()]) if isinstance(v, h5py.Dataset) else None)
    return out


def test_regenerated_task_matches_committed_sample(tmp_path):
    os.environ.setdefault("MUJOCO_GL", "egl")
    task = "103"
    out = generate(tmp_path / "regen", seed=0, task_ids=[task])
    ref = sample_root()
    assert json.loads(task_info_path(out, task).read_text()) == json.loads(task_info_path(ref, task).read_text())
    entries = json.loads(task_info_path(ref, task).read_text())
    assert len(entries) == 3
    for entry in entries:
        eid = str(entry["episode_id"])
        a, b = _arrays(proprio_path(out, task, eid)), _arrays(proprio_path(ref, task, eid))
        assert sorted(a) == sorted(b)
        for key in a:
            np.testing.assert_array_equal(a[key], b[key], err_msg=key)
        for stem in ("head_color", "hand_left_color", "hand_right_color"):
            va = Mp4Video(video_path(out, task, eid, stem)).read()
            vb = Mp4Video(video_path(ref, task, eid, stem)).read()
            assert va.shape == vb.shape == (a["timestamp"].shape[0], 480, 640, 3), stem
            assert np.abs(va.astype(np.int16) - vb.astype(np.int16)).mean() < 1.0, stem
