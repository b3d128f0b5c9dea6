"""validate_source_episode / validate_target_episode: clean episodes pass, each defect is named by field."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from trajbooster.core.types import Layout, Subtask
from trajbooster.testing import validate_source_episode, validate_target_episode
from trajbooster.testing.fixtures import synthetic_episode, synthetic_target_episode


def _swap_time(t):
    t = t.copy()
    t[[3, 4]] = t[[4, 3]]
    return t


SOURCE_DEFECTS = {
    "episode_id": lambda e: replace(e, episode_id="task 1/ep 2"),
    "timestamps": lambda e: replace(e, timestamps=_swap_time(e.timestamps)),
    "timestamps ": lambda e: replace(e, timestamps=e.timestamps + 5.0),
    "fps": lambda e: replace(e, fps=0.0),
    "fps  ": lambda e: replace(e, fps=60.0),
    "ee_pos": lambda e: replace(e, ee_pos=e.ee_pos[:-1]),
    "ee_pos ": lambda e: replace(e, ee_pos=np.where(np.arange(e.num_frames)[:, None, None] == 7, np.inf, e.ee_pos)),
    "ee_pos  ": lambda e: replace(e, ee_pos=e.ee_pos.astype(np.int64)),
    "ee_quat": lambda e: replace(e, ee_quat=e.ee_quat * 0.5),
    "ee_quat ": lambda e: replace(e, ee_quat=e.ee_quat[..., :3]),
    "closure": lambda e: replace(e, closure=e.closure * 2.0),
    "closure ": lambda e: replace(e, closure=e.closure.tolist()),
    "frame": lambda e: replace(e, frame=""),
    "end_effector": lambda e: replace(e, end_effector="suction"),
    "subtasks[1]": lambda e: replace(e, subtasks=(e.subtasks[0], Subtask(10, e.num_frames + 3, "late"))),
    "cameras['head']": lambda e: replace(e, cameras={"head": np.zeros((2, 4, 4, 3), np.uint8)}),
    "clipped": lambda e: replace(e, clipped=np.zeros(e.num_frames, dtype=np.int8)),
    "instruction": lambda e: replace(e, instruction=None),
}


def test_clean_source_episode_has_no_problems():
    assert validate_source_episode(synthetic_episode(3)) == []
    assert validate_source_episode(synthetic_episode(0, num_frames=1)) == []


@pytest.mark.parametrize("field", list(SOURCE_DEFECTS))
def test_source_defect_is_named(field):
    problems = validate_source_episode(SOURCE_DEFECTS[field](synthetic_episode(0)))
    assert problems, "defect not found"
    assert any(p.startswith(field.strip() + ":") for p in problems), problems


def test_not_an_episode():
    assert validate_source_episode({"timestamps": []}) == ["(episode): expected a SourceEpisode, got dict"]
    assert validate_target_episode(None)[0].startswith("(episode)")


def _xyzw(q):
    return np.concatenate([q[..., 1:], q[..., :1]], axis=-1)


def _moved(e):
    pos = e.ee_pos + 0.01
    return replace(e, ee_pos=pos)


def _invalid_frame(e):
    valid = e.valid.copy()
    valid[2] = False
    return replace(e, valid=valid)


TARGET_DEFECTS = {
    "state": lambda e: replace(e, state=e.state.astype(np.float64)),
    "state ": lambda e: replace(e, state=e.state[:, :-1]),
    "action": lambda e: replace(e, action=np.where(np.arange(e.num_frames)[:, None] == 3, np.nan, e.action)),
    "action_layout": lambda e: replace(e, action_layout=list(e.action_layout.names)),
    "state  ": lambda e: replace(e, state_layout=Layout.flat("s", ["a", "b"])),
    "timestamps": lambda e: replace(e, timestamps=e.timestamps[::-1].copy()),
    "ee_quat": lambda e: replace(e, ee_quat=e.ee_quat * 1.1, ee_target_quat=e.ee_target_quat),
    "rot_err": lambda e: replace(e, ee_quat=_xyzw(e.ee_quat)),
    "pos_err": _moved,
    "pos_err ": lambda e: replace(e, pos_err=-np.ones_like(e.pos_err)),
    "valid": lambda e: replace(e, valid=e.valid.astype(np.int64)),
    "reason": _invalid_frame,
    "extras['pelvis']": lambda e: replace(e, extras={"pelvis": np.zeros((e.num_frames + 1, 3))}),
    "ee_target_pos": lambda e: replace(e, ee_target_pos=e.ee_target_pos[:, :1]),
}


def test_clean_target_episode_has_no_problems():
    ep = synthetic_target_episode(2)
    assert validate_target_episode(ep) == []
    nan_on_invalid = replace(_invalid_frame(ep), reason="fell", ee_pos=np.where(
        np.arange(ep.num_frames)[:, None, None] == 2, np.nan, ep.ee_pos))
    assert validate_target_episode(nan_on_invalid) == []


@pytest.mark.parametrize("field", list(TARGET_DEFECTS))
def test_target_defect_is_named(field):
    problems = validate_target_episode(TARGET_DEFECTS[field](synthetic_target_episode(0)))
    assert any(p.startswith(field.strip() + ":") for p in problems), problems
