"""The kit's corrupt-input checks against the Agibot-World layout, through a writer of good episodes."""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path

import h5py
import numpy as np
import pytest

from trajbooster.testing import CorruptInputFormat, corrupt_input_checks
from trajbooster_agibot.config import AgibotSourceConfig
from trajbooster_agibot.layout import proprio_path, task_info_path
from trajbooster_agibot.source import AgibotSource

TASK, FPS = "900", 30.0


def write_agibot(root: Path, positions: Sequence[np.ndarray]) -> list[str]:
    """One task of good gripper episodes in the raw Agibot-World layout (no video), EE positions as given."""
    entries, ids = [], []
    for k, pos in enumerate(positions):
        eid = f"{TASK}{k:04d}"
        n = pos.shape[0]
        quat_xyzw = np.tile([0.0, 0.0, 0.0, 1.0], (n, 2, 1))
        path = proprio_path(root, TASK, eid)
        path.parent.mkdir(parents=True, exist_ok=True)
        with h5py.File(path, "w") as f:
            f["/timestamp"] = (1_700_000_000_000_000_000 + np.arange(n) * round(1e9 / FPS)).astype(np.int64)
            f["/state/end/position"] = pos
            f["/state/end/orientation"] = quat_xyzw
            f["/state/effector/position"] = np.full((n, 2), 60.0)
        entries.append({"episode_id": int(eid), "task_id": int(TASK), "task_name": f"task {k}",
                        "init_scene_text": "", "label_info": {"action_config": []}})
        ids.append(f"{TASK}-{eid}")
    info = task_info_path(root, TASK)
    info.parent.mkdir(parents=True, exist_ok=True)
    info.write_text(json.dumps(entries))
    return ids


def episode_files(root: Path, episode_id: str) -> list[Path]:
    task, ep = episode_id.split("-")
    return [proprio_path(root, task, ep)]


FORMAT = CorruptInputFormat(write=write_agibot, episode_files=episode_files, fps=FPS,
                            make_source=lambda root: AgibotSource(AgibotSourceConfig(root=root, cameras=[])))


@pytest.mark.parametrize("check", corrupt_input_checks(), ids=lambda c: c.__name__)
def test_agibot_corrupt_input(check, tmp_path):
    check(FORMAT, tmp_path)
