"""Workers declare their needs and g1_hierarchical applies them: a HOMIE-layout ONNX worker with defaults."""

import json
from pathlib import Path

import numpy as np
import pytest
import torch
from click.testing import CliRunner

from trajbooster.core.config import load_run_config
from trajbooster.core.plugins import get_registry
from trajbooster_g1.retarget.model import G1HierarchicalRetarget
from trajbooster_g1.robot import names

REPO = Path(__file__).resolve().parents[3]
DEFAULT = REPO / "configs" / "default.yaml"


@pytest.fixture(scope="module")
def homie_onnx(tmp_path_factory) -> Path:
    """A small network with the HOMIE interface (456 inputs, 12 leg actions), exported the way such policies are."""
    torch.manual_seed(0)
    net = torch.nn.Sequential(torch.nn.Linear(456, 64), torch.nn.ELU(), torch.nn.Linear(64, 12)).eval()
    with torch.no_grad():
        net[2].weight.mul_(0.05)
        net[2].bias.zero_()
    path = tmp_path_factory.mktemp("homie") / "homie.onnx"
    torch.onnx.export(net, (torch.zeros(1, 456),), str(path), input_names=["input"], output_names=["output"],
                      dynamic_axes={"input": {0: "batch"}, "output": {0: "batch"}}, dynamo=False)
    return path


def _retarget_cfg(**kw):
    return get_registry().parse_config("retarget", {"type": "g1_hierarchical", **kw})


def test_arm_ik_locks_what_the_worker_holds(homie_onnx):
    model = G1HierarchicalRetarget(_retarget_cfg(worker={"type": "policy_file", "path": str(homie_onnx)}))
    assert model.config.arm_ik.waist == "yaw"
    env = model.make_env(2)
    assert "waist_yaw_joint" in env.arm_ik.joint_names
    assert not {"waist_roll_joint", "waist_pitch_joint"} & set(env.arm_ik.joint_names)
    # the model-based worker holds nothing: the default waist stays 'all'
    assert G1HierarchicalRetarget(_retarget_cfg()).config.arm_ik.waist == "all"


def test_conflicting_explicit_settings_are_refused_with_the_reason(homie_onnx):
    cls = G1HierarchicalRetarget
    worker = {"type": "policy_file", "path": str(homie_onnx)}
    assert cls.check_config(_retarget_cfg(worker=worker)) == []
    assert cls.check_config(_retarget_cfg(worker=worker, arm_ik={"type": "dls", "waist": "yaw"})) == []
    problems = dict(cls.check_config(_retarget_cfg(worker=worker, arm_ik={"type": "dls", "waist": "all"},
                                                   sim={"control_dt": 0.04})))
    assert set(problems) == {"arm_ik.waist", "sim.control_dt"}
    assert "waist_roll_joint" in problems["arm_ik.waist"] and "trained with them locked" in problems["arm_ik.waist"]
    assert "50 Hz" in problems["sim.control_dt"]
    with pytest.raises(ValueError, match="arm_ik.waist"):
        G1HierarchicalRetarget(_retarget_cfg(worker=worker, arm_ik={"type": "dls", "waist": "all"}))


def test_validate_refuses_the_conflict(homie_onnx, tmp_path):
    from trajbooster.core.cli import cli

    base = ["validate", str(DEFAULT), "--set", "retarget.worker.type=policy_file",
            "--set", f"retarget.worker.path={homie_onnx}"]
    ok = CliRunner().invoke(cli, base)
    assert ok.exit_code == 0, ok.output
    bad = CliRunner().invoke(cli, base + ["--set", "retarget.arm_ik={type: dls, waist: all}"])
    assert bad.exit_code != 0 and "waist_roll_joint" in bad.output


def test_environment_executes_the_envelope_it_declares(homie_onnx, tmp_path):
    """Dead band: small non-negligible commands lifted to it; height offset: subtracted; manager envelope moved."""
    cal = tmp_path / "cal.json"
    cal.write_text(json.dumps({"worker": {}, "dead_band": [0.2, 0.15, 0.3], "height_offset": 0.025}))
    model = G1HierarchicalRetarget(_retarget_cfg(worker={"type": "policy_file", "path": str(homie_onnx),
                                                         "calibration": str(cal)}))
    env = model.make_env(4)
    lim = env.command_limits
    assert lim.dead_band == (0.2, 0.15, 0.3)
    assert lim.height == pytest.approx((0.24 + 0.025, 0.74 + 0.025))
    meant = np.array([[0.1, 0.0, 0.0, 0.70], [-0.05, 0.01, 0.1, 0.70], [0.5, -0.3, -0.5, 0.765], [0, 0, 0, 0.5]])
    want = np.array([[0.2, 0.0, 0.0, 0.675], [-0.2, 0.01, 0.3, 0.675], [0.5, -0.3, -0.5, 0.74], [0, 0, 0, 0.475]])
    assert np.allclose(env.executable(meant), want)
    env.reset([0, 1, 2, 3], [0, 1, 2, 3])
    env.step(meant)
    assert np.allclose(env.worker_command, want)
    assert np.allclose(env.command[:, 3], want[:, 3] + 0.025)


def test_homie_onnx_worker_retargets_the_bundled_sample_with_defaults(homie_onnx, tmp_path):
    """Default config apart from the worker: every episode is retargeted or recorded with its reason."""
    from trajbooster.core.pipeline import Pipeline

    reg = get_registry()
    cfg = load_run_config(DEFAULT, reg, {"output_dir": str(tmp_path / "run"),
                                         "retarget.worker": {"type": "policy_file", "path": str(homie_onnx)}})
    summary = Pipeline(cfg, reg).run(["retarget"])
    eps = summary["episodes"]
    assert eps["selected"] == 13
    assert eps["ok"] + eps["invalid"] + eps.get("skipped", 0) == 13, eps
    records = [json.loads(line) for line in (tmp_path / "run" / "episodes.jsonl").read_text().splitlines()]
    assert len({r["episode_id"] for r in records}) == 13
    # the run's arm IK left waist roll / pitch to the worker, with nothing about it in the config
    model = G1HierarchicalRetarget(cfg.retarget, reg)
    assert model.config.arm_ik.waist == "yaw" and model.requested_config.arm_ik.waist == "all"
    assert names.WAIST_JOINTS[0] in model.make_env(1).arm_ik.joint_names
