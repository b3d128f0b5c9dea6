"""Evaluation metrics, DTW and the gr00t-evaluate CLI."""

from __future__ import annotations

import json

import numpy as np
import pytest
from click.testing import CliRunner
from conftest import make_policy, parquet_columns

from trajbooster_gr00t.cli import evaluate_command, parse_episodes
from trajbooster_gr00t.evaluation import dtw_distance, joint_columns


def test_dtw_is_zero_for_identical_and_tolerates_time_shift():
    t = np.linspace(0, 2 * np.pi, 60)
    a = np.stack([np.sin(t), np.cos(t)], axis=1)
    assert dtw_distance(a, a) == 0.0
    shifted = np.concatenate([a[:1].repeat(5, 0), a[:-5]])
    euclid = np.linalg.norm(shifted - a, axis=1).mean()
    assert dtw_distance(shifted, a) < 0.3 * euclid
    line = np.stack([t, np.zeros_like(t)], axis=1)
    # an offset orthogonal to the motion cannot be warped away: every aligned pair is 0.5 apart
    assert dtw_distance(line + [0.0, 0.5], line) == pytest.approx(0.5, rel=1e-6)


def test_joint_columns_pick_arm_and_hand_groups():
    groups = {"left_arm": (0, 2), "right_arm": (2, 4), "left_hand": (4, 5), "right_hand": (5, 6), "base": (6, 10)}
    assert joint_columns(groups, 10).tolist() == [0, 1, 2, 3, 4, 5]
    assert joint_columns({"all": (0, 3)}, 3).tolist() == [0, 1, 2]


def test_parse_episodes():
    assert parse_episodes("1, 3-5,9") == [1, 3, 4, 5, 9]
    assert parse_episodes("") is None


@pytest.fixture(scope="module")
def trained_checkpoint(triplet_dataset, tmp_path_factory):
    out = tmp_path_factory.mktemp("eval")
    pol = make_policy(ppt={"steps": 2, "batch_size": 8, "episodes": [0, 1, 2, 3, 4, 5]}, eval_stride=4)
    return pol, pol.train(triplet_dataset, stage="ppt", output_dir=out).checkpoint


def test_evaluate_reports_groups_baseline_and_dtw(trained_checkpoint, triplet_dataset):
    pol, _ = trained_checkpoint
    m = pol.evaluate(triplet_dataset, [6, 7])
    for key in ("mse", "mean_baseline_mse", "dtw", "mse/left_arm", "mse/right_hand", "mse/base"):
        assert key in m and np.isfinite(m[key]), key
    assert m["num_episodes"] == 2 and m["mean_baseline_mse"] > 0
    # the overall MSE is the mean of the group MSEs weighted by their channels that vary in training
    act = parquet_columns(triplet_dataset)
    train = act["action"][np.isin(act["episode_index"], range(6))]
    varying = train.max(axis=0) - train.min(axis=0) > 1e-8
    spans = {"left_arm": (0, 2), "right_arm": (2, 4), "left_hand": (4, 5), "right_hand": (5, 6), "base": (6, 10)}
    dims = {g: int(varying[s:e].sum()) for g, (s, e) in spans.items()}
    assert m["scored_action_dims"] == sum(dims.values())
    assert m["mse"] == pytest.approx(sum(m[f"mse/{g}"] * d for g, d in dims.items() if d) / sum(dims.values()),
                                     rel=1e-6)


def test_cli_prints_table_and_writes_json(trained_checkpoint, triplet_dataset, tmp_path):
    _, ck = trained_checkpoint
    out = tmp_path / "m.json"
    res = CliRunner().invoke(evaluate_command, [ck, str(triplet_dataset), "--episodes", "7", "--json", str(out),
                                                "--device", "cpu"])
    assert res.exit_code == 0, res.output
    assert "mean_baseline_mse" in res.output and "mse/base" in res.output
    data = json.loads(out.read_text())
    assert data["episodes"] == [7] and data["mse"] > 0


def test_cli_error_names_the_missing_checkpoint_file(tmp_path, triplet_dataset):
    (tmp_path / "empty").mkdir()
    res = CliRunner().invoke(evaluate_command, [str(tmp_path / "empty"), str(triplet_dataset)])
    assert res.exit_code != 0 and "policy.json" in res.output
