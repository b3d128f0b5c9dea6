"""One 1e6 m frame in one episode of the bundled sample (issue 23, point 1 and done-when 2).

On main that frame moved the fitted x statistics of the hand to a mean of hundreds of metres and every
other episode's exported actions by up to a radian. Now the episode is rejected at the reader with the
frame named, it takes no part in the fit, and every other episode's exported actions equal (1e-6) those
of a clean run that never saw it.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import h5py
import numpy as np
import pytest

from trajbooster.core.config import load_run_config
from trajbooster.core.exporter import read_manifest
from trajbooster.core.pipeline import Pipeline

REPO = Path(__file__).resolve().parents[1]
KEEP = ["101-1010000", "102-1020000", "103-1030000"]
BAD, FRAME = "101-1010001", 40
pytestmark = pytest.mark.slow


def _run(out: Path, root: Path, ids: list[str]):
    from trajbooster.core.plugins import get_registry

    registry = get_registry()
    sets = {"output_dir": str(out), "source.root": str(root), "source.episode_ids": ids,
            "retarget.num_envs": 4, "export.shard_size": 2, "export.image_size": [32, 32], "policy": None,
            "export.min_valid_fraction": 0.0}   # export the episodes the G1 does not track well too: compare all
    cfg = load_run_config(REPO / "configs" / "default.yaml", registry, sets)
    return Pipeline(cfg, registry).run(["retarget", "export"])


def _actions(run: Path) -> dict[str, np.ndarray]:
    import pyarrow.parquet as pq

    ids = [r["episode_id"] for r in read_manifest(run / "dataset")]
    tables = [pq.read_table(f, columns=["action", "episode_index"])
              for f in sorted((run / "dataset" / "data").glob("chunk-*/file-*.parquet"))]
    action = np.concatenate([np.asarray(t.column("action").to_pylist()) for t in tables])
    index = np.concatenate([np.asarray(t.column("episode_index").to_pylist()) for t in tables])
    return {eid: action[index == i] for i, eid in enumerate(ids)}


def test_one_wild_frame_is_rejected_and_does_not_touch_the_other_episodes(tmp_path, monkeypatch):
    from trajbooster_agibot.source import sample_root

    monkeypatch.chdir(REPO)   # the default config names the G1 demonstrations relative to the repository
    root = tmp_path / "agibot"
    shutil.copytree(sample_root(), root)
    h5 = root / "proprio_stats" / "101" / "1010001" / "proprio_stats.h5"
    with h5py.File(h5, "r+") as f:
        pos = f["/state/end/position"][()]
        pos[FRAME, 0, 0] = 1e6
        f["/state/end/position"][...] = pos

    injected = _run(tmp_path / "injected", root, KEEP[:1] + [BAD] + KEEP[1:])
    clean = _run(tmp_path / "clean", root, KEEP)

    (problem,) = [p for p in injected["problems"] if p["status"] == "skipped"]
    assert problem["episode_id"] == BAD and problem["stage"] == "load"
    assert f"frame {FRAME}" in problem["reason"] and "/state/end/position" in problem["reason"]
    assert "proprio_stats.h5" in problem["reason"]
    assert injected["episodes"]["exported"] == clean["episodes"]["exported"] == len(KEEP)
    fit = injected["workspace_fit"]["source"]
    assert fit["episodes"] == len(KEEP) and fit["excluded_frames"] == 0
    assert max(fit["x_mean_m"]) < 1.0            # not pulled towards 1e6 m
    stats = [json.loads((tmp_path / n / "workspace_stats.json").read_text())["source"] for n in ("injected", "clean")]
    assert stats[0]["left"] == stats[1]["left"] and stats[0]["right"] == stats[1]["right"]
    a, b = _actions(tmp_path / "injected"), _actions(tmp_path / "clean")
    assert sorted(a) == sorted(b) == sorted(KEEP)
    for eid in KEEP:
        assert a[eid].shape == b[eid].shape and a[eid].shape[1] == 32
        np.testing.assert_allclose(a[eid], b[eid], atol=1e-6, rtol=0, err_msg=eid)
