"""The default pipeline (configs/default.yaml, only the source root and the budgets changed) on a root of
real-shaped AgiBot-World Beta episodes: every episode is retargeted, exported and trained on (the evaluate and
report stages are covered on the bundled sample by test_end_to_end)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from trajbooster_agibot.sample.beta_shaped import write_beta_episode

REPO = Path(__file__).resolve().parents[1]
EXE = str(Path(sys.executable).with_name("trajbooster"))
pytestmark = pytest.mark.slow


def test_default_pipeline_on_real_shaped_episodes_all_ok(tmp_path):
    root = tmp_path / "beta"
    write_beta_episode(root, episode="648642", seed=0)
    write_beta_episode(root, episode="648649", seed=1)
    write_beta_episode(root, episode="648700", dexterous=True, seed=2)
    out = tmp_path / "run"
    cmd = [EXE, "run", str(REPO / "configs" / "default.yaml"), "--set", f"output_dir={out}",
           "--set", f"source.root={root}", "--set", "retarget.num_envs=3",
           "--set", "policy.ppt.steps=3", "--set", "policy.post_train.steps=3",
           "--stage", "retarget", "--stage", "export", "--stage", "train"]
    env = {**os.environ, "HF_HUB_OFFLINE": "1", "MUJOCO_GL": "egl"}
    res = subprocess.run(cmd, cwd=REPO, env=env, capture_output=True, text=True, timeout=1200)
    assert res.returncode == 0, (res.stdout + res.stderr)[-4000:]
    records = [json.loads(line) for line in (out / "episodes.jsonl").read_text().splitlines()]
    latest = {r["episode_id"]: r for r in records}
    assert sorted(latest) == ["327-648642", "327-648649", "327-648700"]
    assert {r["status"] for r in latest.values()} == {"ok"}, latest
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    ds = LeRobotDataset("trajbooster/agibot_to_g1", root=out / "dataset", video_backend="pyav")
    assert ds.num_episodes == 3 and ds.num_frames == 3 * 90
    summary = json.loads((out / "summary.json").read_text())
    assert set(summary["policy"]) >= {"ppt", "post_train"}, summary["policy"]
    assert summary["policy"]["ppt"]["steps"] == 3, summary["policy"]
