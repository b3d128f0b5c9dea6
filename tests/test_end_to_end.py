"""The real pipeline (configs/default.yaml: bundled Agibot sample -> G1 in MuJoCo -> LeRobot triplets):
its exported triplets train one of lerobot's own policies with lerobot's own entry point, and a run killed
during retargeting or export resumes to a complete dataset with every episode exactly once."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from trajbooster.core.exporter import read_manifest

REPO = Path(__file__).resolve().parents[1]
CONFIG = REPO / "configs" / "default.yaml"
EXE = str(Path(sys.executable).with_name("trajbooster"))
pytestmark = pytest.mark.slow
FOUR = '["101-1010000", "102-1020001", "103-1030000", "104-1040000"]'


def run_cmd(out: Path, *extra: str) -> list[str]:
    # one episode of each task: the workspace fit then spans the sample's heights, as a full run's does
    return [EXE, "run", str(CONFIG), "--set", f"output_dir={out}", "--set", f"source.episode_ids={FOUR}",
            "--set", "retarget.num_envs=2", "--set", "export.shard_size=1", "--set", "export.image_size=[64, 64]",
            "--stage", "retarget", "--stage", "export", *extra]


def spawn(cmd: list[str]) -> subprocess.Popen:
    env = {**os.environ, "HF_HUB_OFFLINE": "1", "MUJOCO_GL": "egl"}
    return subprocess.Popen(cmd, cwd=REPO, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                            start_new_session=True)


@pytest.fixture(scope="module")
def exported(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("e2e") / "run"
    proc = spawn(run_cmd(out))
    _, err = proc.communicate(timeout=1200)
    assert proc.returncode == 0, err.decode()[-3000:]
    return out


def test_default_config_exports_loadable_triplets(exported):
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    ds = LeRobotDataset("trajbooster/agibot_to_g1", root=exported / "dataset", video_backend="pyav")
    assert ds.num_episodes == 4
    assert ds.meta.features["action"]["shape"] == (32,)
    modality = json.loads((exported / "dataset" / "meta" / "modality.json").read_text())
    assert list(modality["action"]) == ["left_arm", "right_arm", "left_hand", "right_hand", "base", "base_velocity",
                                        "base_height"]
    assert modality["action"]["base"]["absolute"] is False and modality["action"]["base_height"]["absolute"] is True
    assert modality["state"]["base_orientation"]["rotation_type"] == "quaternion"
    assert modality["video"]["rs_view"] == {"original_key": "observation.images.ego_view"}
    assert ds.meta.robot_type == "unitree_g1"  # from the retarget model; default.yaml does not set it
    item = ds[0]
    assert tuple(item["observation.images.ego_view"].shape) == (3, 64, 64)
    assert item["task"]


def test_lerobot_train_runs_on_the_exported_triplets(exported, tmp_path):
    exe = Path(sys.executable).with_name("lerobot-train")
    out = tmp_path / "act"
    cmd = [str(exe), "--dataset.repo_id=trajbooster/agibot_to_g1", f"--dataset.root={exported / 'dataset'}",
           "--dataset.video_backend=pyav", "--policy.type=act", "--policy.device=cpu", "--policy.push_to_hub=false",
           "--policy.pretrained_backbone_weights=null", "--policy.dim_model=64", "--policy.n_heads=2",
           "--policy.dim_feedforward=128", "--policy.n_encoder_layers=1", "--policy.n_decoder_layers=1",
           "--policy.chunk_size=8", "--policy.n_action_steps=8", "--policy.use_vae=false", "--steps=2",
           "--batch_size=2", "--num_workers=0", "--log_freq=1", "--save_freq=2", f"--output_dir={out}",
           "--wandb.enable=false"]
    res = subprocess.run(cmd, capture_output=True, text=True, env={**os.environ, "HF_HUB_OFFLINE": "1"},
                         cwd=tmp_path, timeout=900)
    assert res.returncode == 0, (res.stdout + res.stderr)[-4000:]
    assert (out / "checkpoints" / "last" / "pretrained_model" / "model.safetensors").is_file()


@pytest.mark.parametrize("when", ["retarget", "export"])
def test_killed_run_resumes_with_every_episode_once(tmp_path, when):
    out = tmp_path / "run"
    proc = spawn(run_cmd(out))
    t0 = time.time()
    while True:
        if when == "retarget":
            rec = out / "episodes.jsonl"
            hit = rec.is_file() and len(rec.read_text().splitlines()) >= 2
        else:
            shards = out / "export" / "shards"
            hit = shards.is_dir() and any(p.name.endswith(".partial") for p in shards.iterdir())
        if hit:
            break
        assert proc.poll() is None, proc.stderr.read().decode()[-3000:]
        assert time.time() - t0 < 900, "kill point never reached"
        time.sleep(0.05)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    again = spawn(run_cmd(out))
    _, err = again.communicate(timeout=1200)
    assert again.returncode == 0, err.decode()[-3000:]
    ids = [r["episode_id"] for r in read_manifest(out / "dataset")]
    assert len(ids) == 4 and len(set(ids)) == 4
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    ds = LeRobotDataset("trajbooster/agibot_to_g1", root=out / "dataset", video_backend="pyav")
    assert ds.num_episodes == 4
    summary = json.loads((out / "summary.json").read_text())
    assert summary["episodes"]["exported"] == 4 and summary["episodes"]["not_processed"] == 0
