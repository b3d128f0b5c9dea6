"""The pipeline: skip-and-record, resume, force, and crash safety of `trajbooster run`."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

from trajbooster.core.config import parse_run_config
from trajbooster.core.exporter import read_manifest
from trajbooster.core.pipeline import Pipeline
from trajbooster.core.retarget_runner import build_components


def toy_config(out: Path, **over) -> dict:
    cfg = {
        "name": "toy", "output_dir": str(out), "seed": 3,
        "source": {"type": "toy_source", "num_episodes": 5, "bad": [1]},
        "workspace_mapper": {"type": "toy_offset"},
        "ee_mapper": {"type": "toy_hands"},
        "retarget": {"type": "toy_tracker"},
        "export": {"image_size": [32, 32], "shard_size": 2, "repo_id": "test/toy"},
    }
    cfg.update(over)
    return cfg


def load_dataset(root: Path):
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    return LeRobotDataset("test/toy", root=root, video_backend="pyav")


def test_bad_episode_is_skipped_recorded_and_rest_exported(tmp_path, toy_registry):
    cfg = parse_run_config(toy_config(tmp_path / "run"), toy_registry)
    summary = Pipeline(cfg, toy_registry).run()
    assert summary["episodes"]["selected"] == 5
    assert summary["episodes"]["ok"] == 4 and summary["episodes"]["skipped"] == 1
    (problem,) = summary["problems"]
    assert problem["episode_id"] == "toy_001" and problem["stage"] == "load"
    assert "/state/end/orientation" in problem["reason"] and "toy_001.h5" in problem["reason"]
    ds = load_dataset(tmp_path / "run" / "dataset")
    assert ds.num_episodes == 4
    assert [r["episode_id"] for r in read_manifest(tmp_path / "run" / "dataset")] == [
        "toy_000", "toy_002", "toy_003", "toy_004"]
    on_disk = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert on_disk["episodes"] == summary["episodes"]
    assert summary["throughput"]["frames"] == 4 * 30


def test_rerun_resumes_without_redoing_and_force_redoes(tmp_path, toy_registry):
    cfg = parse_run_config(toy_config(tmp_path / "run"), toy_registry)
    Pipeline(cfg, toy_registry).run()
    records = (tmp_path / "run" / "episodes.jsonl").read_text().splitlines()
    mtimes = {p.name: p.stat().st_mtime_ns for p in (tmp_path / "run" / "retargeted").iterdir()}
    Pipeline(cfg, toy_registry).run()
    assert (tmp_path / "run" / "episodes.jsonl").read_text().splitlines() == records
    assert {p.name: p.stat().st_mtime_ns for p in (tmp_path / "run" / "retargeted").iterdir()} == mtimes
    Pipeline(cfg, toy_registry, force=True).run()
    assert len((tmp_path / "run" / "episodes.jsonl").read_text().splitlines()) == len(records)
    assert load_dataset(tmp_path / "run" / "dataset").num_episodes == 4


def test_results_do_not_depend_on_batching(tmp_path, toy_registry):
    import numpy as np

    from trajbooster.core.episode_io import load_target_episode

    a = parse_run_config(toy_config(tmp_path / "a"), toy_registry)
    Pipeline(a, toy_registry).run(["retarget"])
    # Same fitted mapping, fewer episodes: toy_003 is batched with toy_004 in a, alone in b.
    (tmp_path / "b").mkdir()
    (tmp_path / "b" / "workspace_stats.json").write_text((tmp_path / "a" / "workspace_stats.json").read_text())
    b = parse_run_config(toy_config(tmp_path / "b", execution={"max_episodes": 4}), toy_registry)
    Pipeline(b, toy_registry).run(["retarget"])
    ea = load_target_episode(tmp_path / "a" / "retargeted" / "toy_003.npz")
    eb = load_target_episode(tmp_path / "b" / "retargeted" / "toy_003.npz")
    np.testing.assert_array_equal(ea.ee_pos, eb.ee_pos)


def _spawn(cfg_path: Path, toy_site: Path) -> subprocess.Popen:
    env = {**os.environ, "PYTHONPATH": str(toy_site), "HF_HUB_OFFLINE": "1"}
    exe = Path(sys.executable).with_name("trajbooster")
    return subprocess.Popen([str(exe), "run", str(cfg_path)], env=env, stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE, start_new_session=True)


def _kill_when(proc: subprocess.Popen, cond, timeout: float = 120.0) -> None:
    t0 = time.time()
    while not cond():
        if proc.poll() is not None:
            raise AssertionError(f"run ended before the kill point: {proc.stderr.read().decode()[-2000:]}")
        if time.time() - t0 > timeout:
            proc.kill()
            raise AssertionError("kill point never reached")
        time.sleep(0.02)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()


def test_report_has_figures(tmp_path, toy_registry):
    cfg = parse_run_config(toy_config(tmp_path / "run"), toy_registry)
    summary = Pipeline(cfg, toy_registry).run()
    index = Path(summary["paths"]["report"])
    page = index.read_text()
    for fig in ("workspace_heatmaps.png", "tracking_errors.png", "_wrists.png", "_base_commands.png"):
        assert fig in page
    for img in index.parent.glob("*.png"):
        assert img.stat().st_size > 5000
    assert "toy_001" in page  # the skipped episode is listed with its reason


@pytest.mark.slow
def test_ray_backend_gives_the_same_records_as_local(tmp_path, toy_site):
    """Local run against a pool of two Ray actors: same records (timing aside), same arrays, one record for
    the episode that fails to load and one for the episode that crashes in retarget, whose traceback
    reaches the driver's run.log from the worker."""
    import numpy as np

    from trajbooster.core.episode_io import load_target_episode

    crash = tmp_path / "crash.txt"
    crash.write_text("toy_002\n")
    results = {}
    for backend in ("local", "ray"):
        run = tmp_path / backend
        cfg = toy_config(run, execution={"backend": backend, "num_workers": 2},
                         source={"type": "toy_source", "num_episodes": 9, "bad": [1]},
                         retarget={"type": "toy_tracker", "crash_list": str(crash)})
        cfg_path = tmp_path / f"{backend}.yaml"
        cfg_path.write_text(yaml.safe_dump(cfg))
        proc = _spawn(cfg_path, toy_site)
        _, err = proc.communicate(timeout=600)
        assert proc.returncode == 0, err.decode()[-3000:]
        recs = {}
        for line in (run / "episodes.jsonl").read_text().splitlines():
            r = json.loads(line)
            if r.get("stage") != "export":
                recs[r["episode_id"]] = {k: v for k, v in r.items() if k not in ("seconds", "time")}
        results[backend] = recs
        assert [r["episode_id"] for r in read_manifest(run / "dataset")] == [
            f"toy_{i:03d}" for i in (0, 3, 4, 5, 6, 7, 8)]
    assert results["ray"] == results["local"]
    assert len(results["ray"]) == 9
    assert results["ray"]["toy_001"]["status"] == "skipped"
    assert results["ray"]["toy_002"]["status"] == "failed"
    assert "simulated environment failure for toy_002" in (tmp_path / "ray" / "logs" / "run.log").read_text()
    for eid in ("toy_003", "toy_008"):
        a = load_target_episode(tmp_path / "local" / "retargeted" / f"{eid}.npz")
        b = load_target_episode(tmp_path / "ray" / "retargeted" / f"{eid}.npz")
        np.testing.assert_array_equal(a.action, b.action)
        np.testing.assert_array_equal(a.ee_pos, b.ee_pos)


@pytest.mark.slow
def test_ray_worker_that_dies_costs_only_its_episode(tmp_path, toy_site):
    """A worker process that dies mid-shard (here at toy_003) is restarted; its shard is redone episode by
    episode, so its shard-mate toy_002 is retargeted and only toy_003 is recorded as failed."""
    gone = tmp_path / "exit.txt"
    gone.write_text("toy_003\n")
    run = tmp_path / "run"
    cfg = toy_config(run, execution={"backend": "ray", "num_workers": 2}, export={"enabled": False},
                     retarget={"type": "toy_tracker", "exit_list": str(gone)})
    (tmp_path / "ray.yaml").write_text(yaml.safe_dump(cfg))
    proc = _spawn(tmp_path / "ray.yaml", toy_site)
    _, err = proc.communicate(timeout=600)
    assert proc.returncode == 0, err.decode()[-3000:]
    recs = [json.loads(line) for line in (run / "episodes.jsonl").read_text().splitlines()]
    assert sorted(r["episode_id"] for r in recs) == [f"toy_{i:03d}" for i in range(5)]
    status = {r["episode_id"]: r["status"] for r in recs}
    assert status == {"toy_000": "ok", "toy_001": "skipped", "toy_002": "ok", "toy_003": "failed", "toy_004": "ok"}
    assert "Ray worker process died" in next(r["reason"] for r in recs if r["episode_id"] == "toy_003")
    assert sorted(p.stem for p in (run / "retargeted").glob("*.npz")) == ["toy_000", "toy_002", "toy_004"]


def test_ray_config_paths_are_made_absolute_against_the_driver_directory(tmp_path, toy_registry):
    from trajbooster.core.ray_backend import absolute_paths

    cfg = parse_run_config(toy_config(Path("runs/x"), training={"post_train_dataset": "data/demos"}), toy_registry)
    found = dict(absolute_paths(cfg, tmp_path))
    assert cfg.output_dir == tmp_path / "runs" / "x"
    assert cfg.training.post_train_dataset == tmp_path / "data" / "demos"
    assert found["output_dir"] == tmp_path / "runs" / "x"
    assert found["training.post_train_dataset"] == tmp_path / "data" / "demos"
    assert parse_run_config(cfg.model_dump(mode="json"), toy_registry).output_dir == tmp_path / "runs" / "x"


def test_ray_worker_names_the_path_its_node_cannot_see(tmp_path, toy_registry, monkeypatch):
    from trajbooster.core.errors import ConfigError
    from trajbooster.core.ray_backend import RetargetWorker

    monkeypatch.chdir(tmp_path)   # the worker changes to the driver's directory: restored after the test
    cfg = parse_run_config(toy_config(tmp_path / "run"), toy_registry).model_dump(mode="json")
    gone = tmp_path / "not-mounted-here"
    with pytest.raises(ConfigError, match=r"source\.root: .*not-mounted-here exists on the driver but not on node"):
        RetargetWorker(cfg, str(tmp_path / "run"), str(tmp_path), [("source.root", str(gone))])


def test_policy_that_cannot_take_the_action_stops_the_run_before_retargeting(tmp_path, toy_registry):
    from typing import Literal

    from trajbooster.core.config import ComponentConfig
    from trajbooster.core.errors import ConfigError
    from trajbooster.core.interfaces import PolicyBackend

    class NarrowConfig(ComponentConfig):
        type: Literal["test_narrow"] = "test_narrow"
        max_action: int = 4

    class NarrowPolicy(PolicyBackend):
        """A policy head of fixed width: only its layout check runs in this test."""

        @classmethod
        def check_layouts(cls, config, state, action):
            return [f"action has {action.dim} dimensions, at most {config.max_action}"] if action.dim > config.max_action else []

        action_horizon = 1
        train = predict = save = load = None   # never constructed: the check is a classmethod

    if "test_narrow" not in toy_registry.names("policy"):
        toy_registry.add("policy", "test_narrow", NarrowPolicy, NarrowConfig)
    cfg = parse_run_config(toy_config(tmp_path / "run", policy={"type": "test_narrow"}), toy_registry)
    with pytest.raises(ConfigError, match=r"policy: test_narrow cannot train on toy_tracker state / action layouts: "
                                          r"action has 12 dimensions, at most 4"):
        Pipeline(cfg, toy_registry).run()
    assert not (tmp_path / "run" / "retargeted").exists()
    wide = parse_run_config(toy_config(tmp_path / "ok", policy={"type": "test_narrow", "max_action": 12}), toy_registry)
    Pipeline(wide, toy_registry).check_policy_fits(build_components(wide, toy_registry))   # 12 fit
