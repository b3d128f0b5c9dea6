"""The tracking metrics of episode records and of the run summary, against values computed here from the
retargeted episodes' own poses (not from their ``pos_err`` / ``rot_err`` fields)."""

from __future__ import annotations

import json

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from tests.test_pipeline import toy_config
from trajbooster.core.config import parse_run_config
from trajbooster.core.episode_io import load_target_episode
from trajbooster.core.pipeline import Pipeline
from trajbooster.core.retarget_runner import target_record
from trajbooster.testing.fixtures import synthetic_target_episode


def test_target_record_reports_centimetres_and_degrees():
    """2 cm and 4 cm wrist errors average to 3 cm; 0.1 and 0.3 rad to 11.459 degrees."""
    from dataclasses import replace

    ep = synthetic_target_episode(0, num_frames=10)
    pos_err = np.tile([0.02, 0.04], (10, 1))
    rot_err = np.tile([0.1, 0.3], (10, 1))
    valid = np.arange(10) < 7
    rec = target_record(replace(ep, pos_err=pos_err, rot_err=rot_err, valid=valid, reason="frame 7"), 1.5)
    assert rec["pos_err_mean_cm"] == pytest.approx(3.0)
    assert rec["rot_err_mean_deg"] == pytest.approx(0.2 * 180.0 / np.pi)
    assert rec["valid_fraction"] == pytest.approx(0.7)
    assert rec["num_frames"] == 10 and rec["seconds"] == 1.5


def _angle(q: np.ndarray, r: np.ndarray) -> np.ndarray:
    """Rotation angle between wxyz quaternions, via scipy's own rotations."""
    a = Rotation.from_quat(q.reshape(-1, 4), scalar_first=True)
    b = Rotation.from_quat(r.reshape(-1, 4), scalar_first=True)
    return (a.inv() * b).magnitude().reshape(q.shape[:-1])


def test_summary_tracking_is_the_mean_of_the_episodes_own_errors(tmp_path, toy_registry):
    cfg = parse_run_config(toy_config(tmp_path / "run", export={"enabled": False}), toy_registry)
    summary = Pipeline(cfg, toy_registry).run(stages=("retarget",))
    files = sorted((tmp_path / "run" / "retargeted").glob("*.npz"))
    assert len(files) == 4  # 5 selected, 1 bad
    pos_cm, rot_deg, valid = [], [], []
    records = {}
    for line in (tmp_path / "run" / "episodes.jsonl").read_text().splitlines():
        rec = json.loads(line)
        records[rec["episode_id"]] = rec
    for f in files:
        ep = load_target_episode(f)
        p = 100.0 * np.linalg.norm(ep.ee_pos - ep.ee_target_pos, axis=-1).mean()
        r = np.degrees(_angle(ep.ee_quat, ep.ee_target_quat).mean())
        assert records[ep.episode_id]["pos_err_mean_cm"] == pytest.approx(p, rel=1e-6)
        assert records[ep.episode_id]["rot_err_mean_deg"] == pytest.approx(r, abs=1e-6)
        pos_cm.append(p)
        rot_deg.append(r)
        valid.append(np.mean(ep.valid))
    assert np.mean(pos_cm) > 0.01  # the toy tracker lags: a real error to get wrong
    tracking = summary["tracking"]
    assert tracking["pos_err_mean_cm"] == pytest.approx(np.mean(pos_cm), rel=1e-6)
    assert tracking["rot_err_mean_deg"] == pytest.approx(np.mean(rot_deg), abs=1e-6)
    assert tracking["valid_fraction_mean"] == pytest.approx(np.mean(valid))
