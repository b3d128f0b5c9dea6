"""configs/lerobot_so_arm_to_g1.yaml end to end on the bundled LeRobot SO-101 pair dataset: retarget onto the G1
and export; the triplets load in LeRobot with the source's camera and language."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
CONFIG = REPO / "configs" / "lerobot_so_arm_to_g1.yaml"
EXE = str(Path(sys.executable).with_name("trajbooster"))
pytestmark = pytest.mark.slow


def test_sample_retargets_onto_the_g1_and_exports(tmp_path):
    out = tmp_path / "run"
    env = {**os.environ, "HF_HUB_OFFLINE": "1", "MUJOCO_GL": "egl"}
    res = subprocess.run([EXE, "validate", str(CONFIG)], cwd=REPO, env=env, capture_output=True, text=True)
    assert res.returncode == 0, res.stdout + res.stderr
    res = subprocess.run([EXE, "run", str(CONFIG), "--set", f"output_dir={out}", "--stage", "retarget",
                          "--stage", "export"], cwd=REPO, env=env, capture_output=True, text=True, timeout=1200)
    assert res.returncode == 0, (res.stdout + res.stderr)[-3000:]
    records = [json.loads(line) for line in (out / "episodes.jsonl").read_text().splitlines()]
    retargeted = {r["episode_id"]: r for r in records if r["stage"] == "retarget"}
    assert sorted(retargeted) == ["episode_000000", "episode_000001"]
    # measured: 0.89 / 0.83 cm, 1.69 / 1.53 deg, every frame valid; without the config's ee_rotation (the G1 then
    # turns its hands 140 deg to the SO-101 gripper axes) 2.2 / 1.7 cm, 6.5 / 6.2 deg
    for r in retargeted.values():
        assert r["status"] == "ok" and r["valid_fraction"] == 1.0, r
        assert r["pos_err_mean_cm"] < 2.0 and r["rot_err_mean_deg"] < 4.0, r
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    ds = LeRobotDataset("trajbooster/lerobot_so_arm_to_g1", root=out / "dataset", video_backend="pyav")
    assert ds.num_episodes == 2
    item = ds[0]
    assert item["task"] == "reach forward with both arms and close the grippers"
    assert tuple(item["observation.images.ego_view"].shape) == (3, 64, 64)
    assert ds[ds.meta.episodes[1]["dataset_from_index"]]["task"] == "pick up the red cube with both arms"
    summary = json.loads((out / "summary.json").read_text())
    assert summary["episodes"]["exported"] == 2 and summary["problems"] == []
