"""kill -9 during retargeting, export or aggregation, then resume: every episode is recorded, exported once,
and the dataset is bitwise identical to the one an uninterrupted run writes (issue 23, done-when 3)."""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import pytest
import yaml

from trajbooster.core.exporter import read_manifest

from .test_pipeline import _kill_when, _spawn, toy_config


def _tree(root: Path) -> dict[str, str]:
    """Relative path -> SHA-256 of every file under ``root``."""
    return {str(p.relative_to(root)): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(root.rglob("*")) if p.is_file()}


def _config(tmp_path: Path, name: str) -> tuple[Path, Path]:
    run = tmp_path / name
    cfg = toy_config(run, source={"type": "toy_source", "num_episodes": 6, "bad": [1]},
                     retarget={"type": "toy_tracker", "seconds_per_episode": 0.3})
    path = tmp_path / f"{name}.yaml"
    path.write_text(yaml.safe_dump(cfg))
    return run, path


def _finish(cfg_path: Path, toy_site: Path) -> None:
    proc = _spawn(cfg_path, toy_site)
    _, err = proc.communicate(timeout=300)
    assert proc.returncode == 0, err.decode()[-3000:]


@pytest.fixture(scope="module")
def uninterrupted(tmp_path_factory, toy_site) -> dict[str, str]:
    tmp = tmp_path_factory.mktemp("clean")
    run, cfg_path = _config(tmp, "run")
    _finish(cfg_path, toy_site)
    return _tree(run / "dataset")


@pytest.mark.slow
@pytest.mark.parametrize("when", ["retarget", "export", "aggregate"])
def test_kill_9_then_resume_gives_a_bitwise_identical_dataset(tmp_path, toy_site, uninterrupted, when):
    run, cfg_path = _config(tmp_path, "run")

    def killed_point() -> bool:
        if when == "retarget":
            rec = run / "episodes.jsonl"
            return rec.is_file() and len(rec.read_text().splitlines()) >= 2
        if when == "export":
            shards = run / "export" / "shards"
            return shards.is_dir() and any(p.name.endswith(".partial") for p in shards.iterdir())
        return (run / "dataset.partial").is_dir()

    proc = _spawn(cfg_path, toy_site)
    _kill_when(proc, killed_point)
    assert not (run / "dataset" / "meta" / "info.json").exists()
    _finish(cfg_path, toy_site)
    assert not (run / "dataset.partial").exists()
    assert [r["episode_id"] for r in read_manifest(run / "dataset")] == ["toy_000", "toy_002", "toy_003", "toy_004",
                                                                          "toy_005"]
    recorded = {json.loads(line)["episode_id"] for line in (run / "episodes.jsonl").read_text().splitlines()}
    assert recorded == {f"toy_{i:03d}" for i in range(6)}
    assert _tree(run / "dataset") == uninterrupted
