"""The documented third-party plugin (docs/examples/npz_source) is installed from its folder and runs
through `trajbooster run` without any change to the core."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

from trajbooster.core.exporter import read_manifest
from trajbooster.core.video import write_mp4
from trajbooster.testing.fixtures import synthetic_episode

REPO = Path(__file__).resolve().parents[1]


@pytest.mark.slow
def test_npz_plugin_runs_end_to_end(tmp_path, toy_site):
    site = tmp_path / "site"
    shutil.copytree(toy_site, site)
    src = shutil.copytree(REPO / "docs" / "examples" / "npz_source", tmp_path / "npz_source")
    subprocess.run([sys.executable, "-m", "uv", "pip", "install", "--no-deps", "--target", str(site), str(src)],
                   check=True, capture_output=True)
    data = tmp_path / "episodes"
    data.mkdir()
    for seed in range(3):
        ep = synthetic_episode(seed, num_frames=30, image_hw=(32, 32))
        np.savez(data / f"ep_{seed}.npz", timestamps=ep.timestamps, ee_pos=ep.ee_pos, ee_quat=ep.ee_quat,
                 closure=ep.closure, instruction=np.array(ep.instruction))
        write_mp4(data / f"ep_{seed}.mp4", ep.cameras["head"].read(), fps=30)
    np.savez(data / "ep_bad.npz", timestamps=np.zeros(3), ee_pos=np.zeros((3, 2, 3)))  # truncated episode
    cfg = {"name": "npz", "output_dir": str(tmp_path / "run"),
           "source": {"type": "npz_episodes", "root": str(data)}, "workspace_mapper": {"type": "toy_offset"},
           "ee_mapper": {"type": "toy_hands"}, "retarget": {"type": "toy_tracker"},
           "export": {"image_size": [32, 32], "repo_id": "test/npz"}}
    (tmp_path / "run.yaml").write_text(yaml.safe_dump(cfg))
    env = {**os.environ, "PYTHONPATH": str(site), "HF_HUB_OFFLINE": "1"}
    exe = str(Path(sys.executable).with_name("trajbooster"))
    listed = subprocess.run([exe, "plugins", "--json"], env=env, capture_output=True, text=True, check=True)
    assert {"kind": "source", "name": "npz_episodes"}.items() <= next(
        r for r in json.loads(listed.stdout) if r["name"] == "npz_episodes").items()
    res = subprocess.run([exe, "run", str(tmp_path / "run.yaml")], env=env, capture_output=True, text=True)
    assert res.returncode == 0, res.stderr[-3000:]
    assert [r["episode_id"] for r in read_manifest(tmp_path / "run" / "dataset")] == ["ep_0", "ep_1", "ep_2"]
    summary = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert summary["episodes"]["skipped"] == 1
    (bad,) = summary["problems"]
    assert bad["episode_id"] == "ep_bad" and "ee_quat" in bad["reason"] and "ep_bad.npz" in bad["reason"]
