"""g1-calibrate-worker: the measured table, its summary, and a worker loading the file."""

import json

import numpy as np
import torch
from click.testing import CliRunner

from trajbooster_g1.cli import g1_calibrate_worker
from trajbooster_g1.workers.calibrate import summarise
from trajbooster_g1.workers.calibration import CalibrationRow, load_calibration

FAST = ["--settle", "0.5", "--warmup", "0.5", "--window", "1.0", "--heights", "3"]


def _row(cmd, ach, fell=False):
    return CalibrationRow(command=cmd, achieved=None if fell else ach, fell=fell)


def test_summary_of_a_hand_made_table():
    """+vx executes from 0.2, -vx from 0.25, vy never (one fall), vyaw from the smallest speed; stands 2 cm high."""
    rows = [_row((0, 0, 0, 0.5), (0, 0, 0, 0.52)), _row((0, 0, 0, 0.7), (0, 0, 0, 0.72)),
            _row((0.1, 0, 0, 0.74), (0.01, 0, 0, 0.76)), _row((0.2, 0, 0, 0.74), (0.12, 0, 0, 0.76)),
            _row((-0.2, 0, 0, 0.74), (-0.05, 0, 0, 0.76)), _row((-0.25, 0, 0, 0.74), (-0.2, 0, 0, 0.76)),
            _row((0, 0.1, 0, 0.74), (0, 0.02, 0, 0.76)), _row((0, 0.2, 0, 0.74), None, fell=True),
            _row((0, 0, 0.05, 0.74), (0, 0, 0.05, 0.76)), _row((0, 0, -0.05, 0.74), (0, 0, -0.04, 0.76))]
    band, offset, unexecuted = summarise(rows)
    assert band == (0.25, 0.0, 0.0)
    assert offset == 0.02
    assert unexecuted == ("vy",)


def test_calibrate_the_model_based_worker(tmp_path):
    cfg = tmp_path / "mb.yaml"
    cfg.write_text("type: model_based\n")
    out = tmp_path / "cal" / "mb.json"
    res = CliRunner().invoke(g1_calibrate_worker, [str(cfg), "--out", str(out), *FAST])
    assert res.exit_code == 0, res.output
    cal = load_calibration(out)
    assert out.with_suffix(".png").stat().st_size > 10_000
    assert [r.command[3] for r in cal.rows] == [0.30, 0.53, 0.76]     # standing worker: heights only
    assert not any(r.fell for r in cal.rows)
    got = np.array([r.achieved[3] for r in cal.rows])
    assert np.abs(got - [0.30, 0.53, 0.76]).max() < 0.03
    assert abs(cal.height_offset - float(np.mean(got - [0.30, 0.53, 0.76]))) < 1e-3
    assert "dead band" in res.output


def test_calibrate_a_policy_file_worker_and_load_the_result(tmp_path):
    torch.manual_seed(0)
    net = torch.nn.Sequential(torch.nn.Linear(456, 16), torch.nn.ELU(), torch.nn.Linear(16, 12)).eval()
    path = tmp_path / "w.onnx"
    torch.onnx.export(net, (torch.zeros(1, 456),), str(path), input_names=["input"], output_names=["output"],
                      dynamic_axes={"input": {0: "batch"}, "output": {0: "batch"}}, dynamo=False)
    run = tmp_path / "run.yaml"   # a run config: its retarget.worker is measured
    run.write_text(f"retarget:\n  type: g1_hierarchical\n  worker: {{type: policy_file, path: {path}}}\n")
    out = tmp_path / "w.calibration.json"
    res = CliRunner().invoke(g1_calibrate_worker, [str(run), "--out", str(out), *FAST])
    assert res.exit_code == 0, res.output
    data = json.loads(out.read_text())
    assert data["worker"]["type"] == "policy_file" and len(data["rows"]) > 40
    cmds = np.array([r["command"] for r in data["rows"]])
    assert cmds[:, 0].min() == -0.6 and cmds[:, 0].max() == 0.6 and np.abs(cmds[:, 1]).max() == 0.4
    from trajbooster_g1.workers.policy_file import PolicyFileWorker, PolicyFileWorkerConfig

    w = PolicyFileWorker(PolicyFileWorkerConfig(path=path, calibration=out))
    assert w.command_limits.dead_band == tuple(data["dead_band"])
    assert w.needs.height_offset == data["height_offset"]
