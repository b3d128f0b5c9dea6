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


def _assert_same(a, b, key):
    """Equal, up to rounding in the last bits for floats: numpy releases differ there (2.4.6 moved two values of
    this sample by 1e-16), which is not a change of the generator."""
    if np.issubdtype(np.asarray(a).dtype, np.floating):
        np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-12, err_msg=key)
    else:
        np.testing.assert_array_equal(a, b, err_msg=key)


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
            _assert_same(a[key], b[key], key)
        for stem in ("head_color", "hand_left_color", "hand_right_color"):
            va = Mp4Video(video_path(out, task, eid, stem)).read()
            vb = Mp4Video(video_path(ref, task, eid, stem)).read()
            assert va.shape == vb.shape == (a["timestamp"].shape[0], 480, 640, 3), stem
            assert np.abs(va.astype(np.int16) - vb.astype(np.int16)).mean() < 1.0, stem
