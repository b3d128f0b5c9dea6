"""Exported triplets are a plain LeRobot dataset: lerobot's own training entry point trains on them (CPU)."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from trajbooster.core.config import parse_run_config
from trajbooster.core.pipeline import Pipeline

from .test_pipeline import toy_config


@pytest.mark.slow
def test_lerobot_train_runs_on_exported_triplets(tmp_path, toy_registry):
    cfg = parse_run_config(toy_config(tmp_path / "run", export={"image_size": [64, 64], "repo_id": "test/toy"}),
                           toy_registry)
    Pipeline(cfg, toy_registry).run(["retarget", "export"])
    dataset = tmp_path / "run" / "dataset"
    out = tmp_path / "act"
    exe = Path(sys.executable).with_name("lerobot-train")
    cmd = [str(exe), "--dataset.repo_id=test/toy", f"--dataset.root={dataset}", "--dataset.video_backend=pyav",
           "--policy.type=act", "--policy.device=cpu", "--policy.push_to_hub=false",
           "--policy.pretrained_backbone_weights=null", "--policy.dim_model=64", "--policy.n_heads=2",
           "--policy.dim_feedforward=128", "--policy.n_encoder_layers=1", "--policy.n_decoder_layers=1",
           "--policy.chunk_size=8", "--policy.n_action_steps=8", "--policy.use_vae=false",
           "--steps=2", "--batch_size=2", "--num_workers=0", "--log_freq=1", "--save_freq=2",
           f"--output_dir={out}", "--wandb.enable=false"]
    env = {**os.environ, "HF_HUB_OFFLINE": "1"}
    res = subprocess.run(cmd, capture_output=True, text=True, env=env, cwd=tmp_path, timeout=900)
    log = res.stdout + res.stderr
    assert res.returncode == 0, log[-4000:]
    assert "step:2" in log and "loss:" in log
    ckpt = out / "checkpoints" / "last" / "pretrained_model"
    assert (ckpt / "model.safetensors").is_file(), sorted(p.name for p in out.rglob("*"))[:50]
