"""Resume recovers (issue 23, point 3): per-phase results, --retry-failed, changed settings noticed."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from trajbooster.core.config import parse_run_config
from trajbooster.core.errors import ConfigError
from trajbooster.core.exporter import read_manifest
from trajbooster.core.pipeline import Pipeline

from .test_pipeline import toy_config


def _ids(run: Path) -> list[str]:
    return [r["episode_id"] for r in read_manifest(run / "dataset")]


def _records(run: Path) -> list[dict]:
    return [json.loads(line) for line in (run / "episodes.jsonl").read_text().splitlines()]


def test_episode_skipped_at_export_keeps_its_retarget_result_and_is_exported_after_the_fix(tmp_path, toy_registry):
    run = tmp_path / "run"
    cfg = parse_run_config(toy_config(run), toy_registry)
    Pipeline(cfg, toy_registry).run(["retarget"])
    npz = run / "retargeted" / "toy_002.npz"
    good = npz.read_bytes()
    npz.write_bytes(good[: len(good) // 3])          # damaged on disk after retargeting
    summary = Pipeline(cfg, toy_registry).run(["export"])
    assert _ids(run) == ["toy_000", "toy_003", "toy_004"]
    (prob,) = [p for p in summary["problems"] if p["episode_id"] == "toy_002"]
    assert prob["stage"] == "export" and "toy_002.npz" in prob["reason"]
    assert summary["episodes"]["skipped"] == 2 and "--retry-failed" in " ".join(summary["hints"])
    npz.write_bytes(good)                            # the cause is fixed
    Pipeline(cfg, toy_registry).run(["retarget", "export"])
    assert "toy_002" not in _ids(run)                # a plain resume does not retry it ...
    retarget_lines = [r for r in _records(run) if r["episode_id"] == "toy_002" and r["stage"] == "retarget"]
    assert [r["status"] for r in retarget_lines] == ["ok"]   # ... and did not retarget it again
    summary = Pipeline(cfg, toy_registry, retry_failed=True).run(["retarget", "export"])
    assert _ids(run) == ["toy_000", "toy_003", "toy_004", "toy_002"]   # a retried episode comes in a new shard
    assert summary["episodes"]["exported"] == 4 and summary["episodes"]["ok"] == 4
    assert [r["status"] for r in _records(run) if r["episode_id"] == "toy_002"] == ["ok", "skipped", "ok"]


def test_failed_episode_is_retried_with_retry_failed_only(tmp_path, toy_registry):
    run, listed = tmp_path / "run", tmp_path / "crash.txt"
    listed.write_text("toy_003\n")
    cfg = parse_run_config(toy_config(run, retarget={"type": "toy_tracker", "crash_list": str(listed)}), toy_registry)
    summary = Pipeline(cfg, toy_registry).run(["retarget", "export"])
    assert summary["episodes"]["failed"] == 1 and "toy_003" not in _ids(run)
    listed.write_text("")                            # the environment is repaired
    assert Pipeline(cfg, toy_registry).run(["retarget", "export"])["episodes"]["failed"] == 1
    summary = Pipeline(cfg, toy_registry, retry_failed=True).run(["retarget", "export"])
    assert summary["episodes"]["failed"] == 0 and summary["episodes"]["ok"] == 4
    assert _ids(run) == ["toy_000", "toy_002", "toy_004", "toy_003"]
    assert summary["episodes"]["skipped"] == 1       # toy_001's bad input is retried, and still bad


def test_changed_retarget_settings_are_refused_with_the_changed_key(tmp_path, toy_registry):
    run = tmp_path / "run"
    Pipeline(parse_run_config(toy_config(run), toy_registry), toy_registry).run(["retarget"])
    changed = parse_run_config(toy_config(run, retarget={"type": "toy_tracker", "lag": 0.5}), toy_registry)
    with pytest.raises(ConfigError, match=r"retarget\.lag: 0\.3 -> 0\.5") as err:
        Pipeline(changed, toy_registry).run(["retarget"])
    assert "--force" in str(err.value)
    reseeded = parse_run_config(toy_config(run, seed=4), toy_registry)
    with pytest.raises(ConfigError, match=r"seed: 3 -> 4"):
        Pipeline(reseeded, toy_registry).run(["retarget"])
    summary = Pipeline(changed, toy_registry, force=True).run(["retarget"])
    assert summary["episodes"]["ok"] == 4
    Pipeline(changed, toy_registry).run(["retarget"])   # the new settings are now those of the directory


def test_changed_export_settings_re_export_every_episode(tmp_path, toy_registry):
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    run = tmp_path / "run"
    Pipeline(parse_run_config(toy_config(run), toy_registry), toy_registry).run(["retarget", "export"])
    bigger = toy_config(run)
    bigger["export"] = {**bigger["export"], "image_size": [48, 40]}
    Pipeline(parse_run_config(bigger, toy_registry), toy_registry).run(["retarget", "export"])
    ds = LeRobotDataset("test/toy", root=run / "dataset", video_backend="pyav")
    assert ds.num_episodes == 4
    key = next(k for k in ds.meta.features if k.startswith("observation.images."))
    assert tuple(ds.meta.features[key]["shape"][:2]) == (48, 40)


def test_seed_changes_data_where_randomness_is_used_and_same_seed_repeats(tmp_path, toy_registry):
    """The toy tracker draws tracking noise from the per-episode seed (derived from the run seed)."""
    from trajbooster.core.episode_io import load_target_episode

    def run(name: str, seed: int) -> dict[str, np.ndarray]:
        out = tmp_path / name
        Pipeline(parse_run_config(toy_config(out, seed=seed), toy_registry), toy_registry).run(["retarget"])
        return {p.stem: load_target_episode(p).state for p in sorted((out / "retargeted").glob("*.npz"))}

    a, b, c = run("a", 0), run("b", 0), run("c", 1)
    assert sorted(a) == sorted(c) == ["toy_000", "toy_002", "toy_003", "toy_004"]
    for eid in a:
        np.testing.assert_array_equal(a[eid], b[eid])
        assert not np.array_equal(a[eid], c[eid]), eid


def test_mapper_is_fitted_only_on_episodes_that_load(tmp_path, toy_registry):
    """toy_001 fails to load: the fitted mean is that of the other episodes (computed here independently)."""
    from trajbooster.testing.fixtures import synthetic_episode

    run = tmp_path / "run"
    Pipeline(parse_run_config(toy_config(run), toy_registry), toy_registry).run(["retarget"])
    mean = np.array(json.loads((run / "workspace_stats.json").read_text())["mean"])
    pos = np.concatenate([synthetic_episode(i, 30, episode_id=f"toy_{i:03d}").ee_pos.reshape(-1, 3)
                          for i in (0, 2, 3, 4)])
    np.testing.assert_allclose(mean, pos.mean(0), atol=1e-12)
    shutil.rmtree(run)


def test_warnings_of_accepted_input_are_recorded_and_counted(tmp_path, toy_registry):
    run = tmp_path / "run"
    cfg = parse_run_config(toy_config(run, source={"type": "toy_source", "num_episodes": 5, "bad": [1],
                                                   "warn": [2, 4]}), toy_registry)
    summary = Pipeline(cfg, toy_registry).run(["retarget"])
    assert summary["warnings"]["episodes"] == 2 and summary["warnings"]["total"] == 2
    assert summary["warnings"]["most_common"] == [{"warning": "gripper values clipped to [0, 1] in 3 frames",
                                                   "count": 2}]
    warned = sorted(r["episode_id"] for r in _records(run) if r.get("warnings"))
    assert warned == ["toy_002", "toy_004"]
