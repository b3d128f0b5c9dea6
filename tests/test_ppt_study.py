"""The PPT study benchmark: every stage and arm trains its full number of steps in its own folder (the PPT
arm once resumed the finished PPT stage and post-trained for 0 steps), over several seeds."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest

BENCH = Path(__file__).resolve().parents[1] / "benchmarks"
pytestmark = pytest.mark.slow


def test_every_arm_runs_its_steps_in_its_own_folder(tmp_path, monkeypatch):
    monkeypatch.syspath_prepend(str(BENCH))
    import ppt_study

    out = tmp_path / "ppt_study.json"
    work = tmp_path / "work"
    monkeypatch.setattr(sys, "argv", ["ppt_study.py", "--synthetic", "--ppt-steps", "3", "--post-steps", "2",
                                      "--seeds", "2", "--batch", "4", "--eval-samples", "1", "--work", str(work), "--out", str(out)])
    ppt_study.main()
    data = json.loads(out.read_text())
    runs = data["runs"]
    assert sorted({r["arm"] for r in runs}) == ["no_ppt", "ppt", "ppt_only"] and data["seeds"] == 2
    for r in runs:
        assert r["steps_run"] == {"ppt_only": 0, "ppt": 2, "no_ppt": 2}[r["arm"]], r
        for key in ("seen_mse", "seen_mean_baseline_mse", "seen_copy_state_mse", "seen_nearest_neighbour_mse",
                    "zeroshot_mse"):
            assert key in r, key
    assert {r["ppt_steps_run"] for r in runs if r["arm"] == "ppt_only"} == {3}
    for seed in (0, 1):
        assert {p.name for p in (work / f"seed{seed}").iterdir()} == {"ppt_stage", "arm_ppt", "arm_no_ppt"}
    # the two seeds trained differently
    a, b = (r["seen_mse"] for r in runs if r["arm"] == "no_ppt")
    assert a != b
    # a stale folder is refused instead of silently training 0 steps
    with pytest.raises(SystemExit, match="ran 0 steps"):
        ppt_study.main()
