"""Episode selection: task and episode filters, and seeded per-task sampling by end-effector kind.

The paper sampled 10 episodes per Agibot task, separately for gripper and dexterous-hand episodes; the
kind of each episode is read from the *shape* of its ``/state/effector/position`` (no data is loaded).
"""

from __future__ import annotations

import logging

import h5py
import numpy as np

from trajbooster.core.seeding import derive_seed
from trajbooster_agibot.layout import TaskIndex, composite_id, proprio_parts, safe_id
from trajbooster_agibot.proprio import EFFECTOR
from trajbooster_agibot.storage import DatasetFiles, FileRef, open_h5

log = logging.getLogger(__name__)


def effector_kind(path: FileRef, joints_per_hand: int) -> str:
    """``"gripper"``, ``"dexterous"`` or ``"unknown"`` (unreadable files; reported when loaded)."""
    try:
        with open_h5(path) as f:
            ds = f.get(EFFECTOR)
            width = ds.shape[1] if isinstance(ds, h5py.Dataset) and len(ds.shape) == 2 else None
    except OSError:
        return "unknown"
    if width == 2:
        return "gripper"
    if width == 2 * joints_per_hand:
        return "dexterous"
    return "unknown"


def select(files: DatasetFiles, tasks: dict[str, TaskIndex], *, task_ids: list[str] | None,
           episode_ids: list[str] | None, episodes_per_task: int | None, seed: int,
           max_episodes: int | None, joints_per_hand: int) -> list[tuple[str, str]]:
    """``(task_id, agibot_episode_id)`` pairs selected, in a deterministic order.

    Args:
        files: The dataset's files.
        tasks: The scanned task index.
        task_ids: Keep only these tasks (unknown ids are logged).
        episode_ids: Keep only these episodes (``<task>-<episode>`` or bare episode ids).
        episodes_per_task: Sample this many per task and end-effector kind, without replacement.
        seed: Sampling seed; each (task, kind) draws from its own derived stream.
        max_episodes: Truncate the final list.
        joints_per_hand: Dexterous-hand joints per hand (to recognise the dexterous variant).
    """
    chosen_tasks = sorted(tasks, key=lambda s: (0, int(s), s) if s.isdigit() else (1, 0, s))
    if task_ids is not None:
        wanted = [str(t) for t in task_ids]
        missing = sorted(set(wanted) - set(tasks))
        if missing:
            log.warning("%s: requested tasks not present: %s", files.root, missing)
        chosen_tasks = [t for t in chosen_tasks if t in set(wanted)]
    wanted_eps = None if episode_ids is None else {str(e) for e in episode_ids}
    out: list[tuple[str, str]] = []
    for tid in chosen_tasks:
        eids = tasks[tid].episode_ids()
        if wanted_eps is not None:
            eids = [e for e in eids if e in wanted_eps or composite_id(tid, e) in wanted_eps]
        if episodes_per_task is not None:
            groups: dict[str, list[str]] = {}
            for e in eids:
                kind = effector_kind(files.file(*proprio_parts(tid, e)), joints_per_hand) \
                    if safe_id(tid) and safe_id(e) \
                    else "unknown"
                groups.setdefault(kind, []).append(e)
            keep: set[str] = set()
            for kind in sorted(groups):
                members = groups[kind]
                if len(members) <= episodes_per_task:
                    keep.update(members)
                    continue
                rng = np.random.default_rng(derive_seed(seed, "agibot-sample", tid, kind))
                picked = rng.choice(len(members), size=episodes_per_task, replace=False)
                keep.update(members[i] for i in picked)
            eids = [e for e in eids if e in keep]
        out.extend((tid, e) for e in eids)
    if max_episodes is not None:
        out = out[:max_episodes]
    return out
