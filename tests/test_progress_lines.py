"""Progress that works with output redirected: periodic lines, every stage shown, no third-party bars, one warning."""

from __future__ import annotations

import io
import os
import re
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest
import yaml

from trajbooster.core import progress

from .test_pipeline import toy_config


class FakeClock:
    def __init__(self) -> None:
        self.t = 100.0

    def __call__(self) -> float:
        return self.t


def test_line_reports_count_rate_and_eta():
    out, clock = io.StringIO(), FakeClock()
    with progress.LineReporter(out, every=10, clock=clock, timer=False) as rep, progress.use_reporter(rep):
        with progress.task("retargeting", total=10) as bar:
            clock.t += 4
            bar.advance(2)           # 4 s after the start line: not due yet
            clock.t += 16
            bar.advance(3, loss=0.5)  # 20 s in, 5 of 10: 0.25/s, 5 left -> 20 s
        clock.t += 30
        with progress.task("fitting workspace mapping"):
            clock.t += 65
    lines = out.getvalue().splitlines()
    assert lines == [
        "[      0s] retargeting: started (0/10)",
        "[     20s] retargeting: 5/10 (50%), 0.25/s, ETA 20s loss=0.5",
        "[     20s] retargeting: finished 5/10 in 20s",
        "[     50s] fitting workspace mapping: started",
        "[   1m55s] fitting workspace mapping: finished in 1m05s",
    ]


def test_a_task_that_does_not_advance_still_reports():
    out = io.StringIO()
    with progress.LineReporter(out, every=0.2) as rep, progress.use_reporter(rep):
        with progress.task("training", total=4) as bar:
            bar.advance()
            time.sleep(1.0)  # no advance for five intervals
        with progress.task("aggregating"):
            time.sleep(0.5)
    lines = out.getvalue().splitlines()
    beats = [line for line in lines if re.search(r"training: 1/4 \(25%\), [\d.]+/s, ETA \d+s$", line)]
    assert len(beats) >= 3, lines
    assert sum("aggregating: running for" in line for line in lines) >= 1, lines


def test_interval_from_the_environment(monkeypatch):
    monkeypatch.setenv(progress.EVERY_ENV, "2.5")
    assert progress.LineReporter().every == 2.5
    monkeypatch.setenv(progress.EVERY_ENV, "0")
    with pytest.raises(ValueError, match="TRAJBOOSTER_PROGRESS_SECONDS must be positive"):
        progress.LineReporter()


_WARN = textwrap.dedent("""
    import warnings
    from trajbooster.core import progress
    if {quiet}:
        progress.quiet_third_party()
    from torchvision.io._video_deprecation_warning import _raise_video_deprecation_warning
    for _ in range(3):
        _raise_video_deprecation_warning()
        with warnings.catch_warnings():  # what libraries do between two reads; it resets the registry
            warnings.simplefilter("ignore", DeprecationWarning)
""")


@pytest.mark.parametrize(("quiet", "shown"), [(False, 3), (True, 1)])
def test_torchvision_video_warning_is_shown_once(quiet, shown):
    env = {k: v for k, v in os.environ.items() if k != "PYTHONWARNINGS"}
    proc = subprocess.run([sys.executable, "-c", _WARN.format(quiet=quiet)], capture_output=True, text=True,
                          env=env, timeout=300)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert proc.stderr.count(progress.TORCHVISION_VIDEO_WARNING) == shown, proc.stderr


def test_run_with_output_redirected_shows_every_stage(tmp_path, toy_site):
    """``trajbooster run`` with stdout and stderr going to a file, as under CI or nohup."""
    run = tmp_path / "run"
    cfg = toy_config(run, source={"type": "toy_source", "num_episodes": 4, "bad": [1]},
                     retarget={"type": "toy_tracker", "seconds_per_episode": 0.6})
    path = tmp_path / "toy.yaml"
    path.write_text(yaml.safe_dump(cfg))
    log = tmp_path / "out.log"
    env = {**os.environ, "PYTHONPATH": str(toy_site), "HF_HUB_OFFLINE": "1", progress.EVERY_ENV: "0.5"}
    for var in progress.THIRD_PARTY_BAR_ENV:
        env.pop(var, None)
    exe = Path(sys.executable).with_name("trajbooster")
    with log.open("w") as f:
        proc = subprocess.run([str(exe), "run", str(path)], env=env, stdout=f, stderr=subprocess.STDOUT, timeout=600)
    text = log.read_text()
    assert proc.returncode == 0, text[-3000:]
    for stage in ("loading plugins and checking the config", "building components", "fitting workspace mapping",
                  "retargeting", "exporting", "aggregating 2 shards into the dataset", "writing report"):
        assert re.search(rf"^\[ *\d+\S*\] {re.escape(stage)}: started", text, re.M), (stage, text)
        assert re.search(rf"^\[ *\d+\S*\] {re.escape(stage)}: finished", text, re.M), (stage, text)
    # 3 episodes at 0.6 s each, a line every 0.5 s: counts, rates and ETAs in between
    assert re.search(r"retargeting: [1-3]/4 \(\d+%\), [\d.]+/s, ETA \d+s( \w+=\w+)*$", text, re.M), text
    assert "it/s]" not in text and "%|" not in text, text  # no tqdm bar
    assert "\x1b[" not in text  # no terminal control codes in a file
