"""Issue 23 on the Agibot reader and mapper: physical plausibility, robust fitted statistics, unreadable
folders and hostile files."""

from __future__ import annotations

import json
import os
from pathlib import Path

import h5py
import numpy as np
import pytest

from trajbooster.core.errors import EpisodeError
from trajbooster.testing import unprivileged
from trajbooster.testing.fixtures import synthetic_episode
from trajbooster_agibot.config import AgibotMapperConfig
from trajbooster_agibot.mapper import AgibotToTarget
from trajbooster_agibot.stats import HandStats, source_stats

H5 = ("proprio_stats", "101", "1010001", "proprio_stats.h5")
EID = "101-1010001"


def _edit_positions(root: Path, fn) -> None:
    with h5py.File(root.joinpath(*H5), "r+") as f:
        pos = f["/state/end/position"][()]
        f["/state/end/position"][...] = fn(pos)


# --- plausibility at the reader ------------------------------------------------------------------------
def test_position_outside_the_workspace_box_names_the_frame(sample_copy, make_source):
    def wild(pos):
        pos[57, 1, 2] = 1e6
        return pos

    _edit_positions(sample_copy, wild)
    with pytest.raises(EpisodeError) as err:
        make_source(sample_copy).load(EID)
    e = err.value
    assert e.episode == EID and e.file.endswith("proprio_stats.h5") and e.field == "/state/end/position"
    assert "frame 57" in e.message and "right" in e.message and "z = 1e+06 m" in e.message
    make_source(sample_copy).load("101-1010000")   # the others still load


def test_jump_inside_the_box_is_too_fast(sample_copy, make_source):
    def jump(pos):
        pos[80:, 0, 1] += 0.5                         # 0.5 m in one frame (15 m/s at 30 Hz), stays inside the box
        return pos

    _edit_positions(sample_copy, jump)
    with pytest.raises(EpisodeError, match=r"frame 80: left end effector moves at 1[45]\.\d+ m/s, above max_speed 5"):
        make_source(sample_copy).load(EID)


def test_one_frame_spike_is_an_acceleration(sample_copy, make_source):
    def spike(pos):
        pos[100, 0, 0] += 0.1                         # 0.1 m out and back: 3 m/s, but 180 m/s^2
        return pos

    _edit_positions(sample_copy, spike)
    with pytest.raises(EpisodeError, match=r"frame 100: left end effector accelerates at .* m/s\^2, above max_accel"):
        make_source(sample_copy).load(EID)
    loose = {"max_accel": 1e5}
    make_source(sample_copy, plausibility=loose).load(EID)      # limits are settings
    with pytest.raises(EpisodeError, match="outside the workspace box"):
        make_source(sample_copy, plausibility={"box_max": (0.2, 1.5, 2.5)}).load("101-1010000")


def test_the_bundled_sample_is_plausible(make_source):
    source = make_source(None, flange_to_ee_pos=(0.12, 0.0, 0.0))
    for eid in source.episode_ids():
        source.load(eid)


# --- robust statistics ---------------------------------------------------------------------------------
def _episodes(n: int = 4, frames: int = 60):
    return [synthetic_episode(seed=s, num_frames=frames, with_video=False) for s in range(n)]


def test_one_wild_frame_does_not_move_the_statistics_and_is_counted():
    eps = _episodes()
    clean = np.concatenate([e.ee_pos for e in eps])
    wild = [e.replace(ee_pos=e.ee_pos.copy()) for e in eps]
    wild[2].ee_pos[13, 0, 0] = 1e6
    st = source_stats(wild)
    keep = np.ones(clean.shape[0], bool)
    keep[2 * 60 + 13] = False
    np.testing.assert_allclose(st.mean, clean[keep].mean(0), atol=1e-12)
    np.testing.assert_allclose(st.std, clean[keep].std(0), atol=1e-12)
    assert st.excluded_frames == 1 and st.frames == clean.shape[0] - 1
    plain = source_stats(eps)                      # clean data keeps every frame: the plain mean / std
    assert plain.excluded_frames == 0
    np.testing.assert_allclose(plain.mean, clean.mean(0), atol=1e-12)
    np.testing.assert_allclose(plain.std, clean.std(0), atol=1e-12)
    round_trip = HandStats.from_dict(st.to_dict())
    assert round_trip.excluded_frames == 1 and round_trip.influence_episode == st.influence_episode


def test_one_episode_influence_is_the_exact_leave_one_out_change():
    eps = _episodes(5)
    st = source_stats(eps)
    worst = np.zeros((2, 3))
    for k in range(5):                              # refit without each episode, independently
        rest = np.concatenate([e.ee_pos for i, e in enumerate(eps) if i != k])
        change = np.maximum(np.abs(rest.mean(0) - st.mean), np.abs(rest.std(0) - st.std))
        worst = np.maximum(worst, change)
    np.testing.assert_allclose(st.influence, worst, atol=1e-9)


def test_a_fit_that_hangs_on_one_episode_is_flagged(tmp_path):
    target = {h: {a: {"mean": 0.3, "std": 0.05} for a in "xyz"} for h in ("left", "right")}
    (tmp_path / "t.json").write_text(json.dumps(target))
    eps = _episodes(6)
    shifted = eps[4].replace(ee_pos=eps[4].ee_pos + np.array([0.6, 0.0, 0.0]))   # a whole episode 0.6 m off
    m = AgibotToTarget(AgibotMapperConfig(target_stats=tmp_path / "t.json"))
    m.fit(eps[:4] + [shifted] + eps[5:])
    (flag,) = m.fit_summary()["flags"]
    assert "synthetic_4" in flag and "influence_limit 0.02 m" in flag
    m.fit(eps)
    summary = m.fit_summary()
    assert summary["flags"] == [] and summary["source"]["excluded_frames"] == 0
    assert max(summary["source"]["max_one_episode_change_x_m"]) < 0.02


# --- unreadable folders and hostile files --------------------------------------------------------------
def test_task_info_symlink_to_dev_zero_is_refused_not_read(sample_copy):
    """In a child process limited to 2 GB: a reader that reads /dev/zero whole would take the machine's memory."""
    import resource
    import subprocess
    import sys

    info = sample_copy / "task_info" / "task_102.json"
    info.unlink()
    info.symlink_to("/dev/zero")
    code = f"""
from trajbooster.core.errors import EpisodeError
from trajbooster_agibot.config import AgibotSourceConfig
from trajbooster_agibot.source import AgibotSource
source = AgibotSource(AgibotSourceConfig(root={str(sample_copy)!r}))
try:
    source.load("102-1020000")
except EpisodeError as exc:
    print("REFUSED", exc.file, exc.message)
source.load("101-1010000")
print("OTHERS LOAD")
"""

    def limit() -> None:
        resource.setrlimit(resource.RLIMIT_AS, (2 * 1024**3, 2 * 1024**3))

    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, preexec_fn=limit)
    assert res.returncode == 0, res.stderr[-2000:]
    assert f"REFUSED {info}" in res.stdout and "not a regular file" in res.stdout
    assert "OTHERS LOAD" in res.stdout


def _world_readable_copy(sample_copy: Path) -> Path:
    """The copy in a folder user `nobody` may enter (pytest's tmp folders are private to root)."""
    import shutil
    import tempfile

    base = Path(tempfile.mkdtemp(prefix="tb-agibot-"))
    os.chmod(base, 0o755)
    dst = base / "agibot"
    shutil.copytree(sample_copy, dst)
    return dst


@pytest.mark.parametrize("level", ["task", "episode"])
def test_folder_with_mode_000_is_a_per_episode_error(sample_copy, make_source, level):
    import shutil

    root = _world_readable_copy(sample_copy)
    locked = root / "proprio_stats" / "102" if level == "task" else root / "proprio_stats" / "102" / "1020001"
    os.chmod(locked, 0)
    try:
        with unprivileged():
            source = make_source(root)
            ids = source.episode_ids()
            assert "101-1010000" in ids
            with pytest.raises(EpisodeError) as err:
                source.load("102-1020001")
            assert "Permission denied" in str(err.value) and "102" in str(err.value.file)
            source.load("101-1010000")
            source.load("103-1030000")
    finally:
        os.chmod(locked, 0o755)
        shutil.rmtree(root.parent)


# --- seeds ---------------------------------------------------------------------------------------------
def test_episode_sampling_follows_its_seed(make_source):
    picks = {seed: make_source(None, episodes_per_task=1, seed=seed).episode_ids() for seed in range(6)}
    assert all(make_source(None, episodes_per_task=1, seed=s).episode_ids() == picks[s] for s in (0, 3))
    assert len({tuple(p) for p in picks.values()}) > 1
    assert all(len({e.split("-")[0] for e in p}) == 4 for p in picks.values())   # every task sampled
