"""The Agibot-World raw directory layout: where each episode's files are, and its task_info entry.

Layout (one root)::

    task_info/task_<task_id>.json                           list of episode entries
    proprio_stats/<task_id>/<episode_id>/proprio_stats.h5   states, actions, timestamps
    observations/<task_id>/<episode_id>/videos/<camera>.mp4 head_color, hand_left_color, ...

Episodes are discovered from both the task_info entries and the proprio_stats folders, so an episode
present in one and absent from the other is reported at load time instead of vanishing. Folders and files
may also sit inside ``.tar`` archives (see :mod:`trajbooster_agibot.storage`).
"""

from __future__ import annotations

import json
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from trajbooster.core.errors import EpisodeError
from trajbooster.core.safe_io import DEFAULT_MAX_JSON_BYTES
from trajbooster_agibot.storage import DatasetFiles, FileRef, read_bytes

SAFE_ID = re.compile(r"^[A-Za-z0-9_.-]+$")
MAX_TASK_INFO_BYTES = DEFAULT_MAX_JSON_BYTES
"""Largest task_info JSON read, bytes (the largest real ones hold thousands of episodes, a few MB)."""


def safe_id(text: str) -> bool:
    """Whether ``text`` is usable as one path component (no separators, not ``.`` or ``..``)."""
    return bool(SAFE_ID.match(text)) and text not in (".", "..")


def task_info_path(root: Path, task_id: str) -> Path:
    """``task_info/task_<task_id>.json``."""
    return root / "task_info" / f"task_{task_id}.json"


def proprio_parts(task_id: str, episode_id: str) -> tuple[str, ...]:
    """Logical path parts of ``proprio_stats/<task>/<episode>/proprio_stats.h5``."""
    return ("proprio_stats", task_id, episode_id, "proprio_stats.h5")


def video_parts(task_id: str, episode_id: str, stem: str) -> tuple[str, ...]:
    """Logical path parts of ``observations/<task>/<episode>/videos/<stem>.mp4``."""
    return ("observations", task_id, episode_id, "videos", f"{stem}.mp4")


def proprio_path(root: Path, task_id: str, episode_id: str) -> Path:
    """``proprio_stats/<task>/<episode>/proprio_stats.h5`` on disk."""
    return root.joinpath(*proprio_parts(task_id, episode_id))


def video_path(root: Path, task_id: str, episode_id: str, stem: str) -> Path:
    """``observations/<task>/<episode>/videos/<stem>.mp4`` on disk."""
    return root.joinpath(*video_parts(task_id, episode_id, stem))


def composite_id(task_id: str, episode_id: str) -> str:
    """The framework episode id ``<task>-<episode>`` (unique across tasks)."""
    return f"{task_id}-{episode_id}"


@dataclass
class TaskIndex:
    """What is known about one task without reading episode data.

    Attributes:
        task_id: The task id.
        entries: task_info entry by Agibot episode id (as a string).
        proprio_dirs: Agibot episode ids that have a proprio_stats folder.
        problem: A task-level error (unreadable task_info) raised for each of its episodes.
        duplicates: Episode ids that appear more than once in task_info.
    """

    task_id: str
    entries: dict[str, dict[str, Any]] = field(default_factory=dict)
    proprio_dirs: set[str] = field(default_factory=set)
    problem: EpisodeError | None = None
    duplicates: set[str] = field(default_factory=set)

    def episode_ids(self) -> list[str]:
        """Agibot episode ids of the task, sorted numerically where possible."""
        ids = set(self.entries) | self.proprio_dirs
        return sorted(ids, key=lambda s: (0, int(s), s) if s.isdigit() else (1, 0, s))


def _read_task_info(path: FileRef, task_id: str) -> TaskIndex:
    index = TaskIndex(task_id)
    try:
        data = json.loads(read_bytes(path, MAX_TASK_INFO_BYTES).decode("utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        index.problem = EpisodeError(f"task_info unreadable ({exc})", file=str(path), field="(file)")
        return index
    if not isinstance(data, list):
        index.problem = EpisodeError("task_info must be a JSON list of episode entries", file=str(path),
                                     field="(root)")
        return index
    for i, entry in enumerate(data):
        if not isinstance(entry, dict) or "episode_id" not in entry:
            index.problem = EpisodeError("entry without episode_id", file=str(path), field=f"[{i}].episode_id")
            return index
        eid = str(entry["episode_id"])
        if eid in index.entries:
            index.duplicates.add(eid)
        index.entries[eid] = entry
    return index


def scan(root: Path | DatasetFiles) -> dict[str, TaskIndex]:
    """Index every task under ``root`` (task_info files and proprio_stats folders, extracted or archived).

    Raises:
        FileNotFoundError: ``root`` holds neither ``task_info/`` nor ``proprio_stats/``.
    """
    files = root if isinstance(root, DatasetFiles) else DatasetFiles(root)
    if not files.has_layout():
        raise FileNotFoundError(f"{files.root}: not an Agibot-World root (no task_info/ or proprio_stats/)")
    tasks: dict[str, TaskIndex] = {}
    for name, path in files.files("task_info", suffix=".json").items():
        if name.startswith("task_"):
            tid = name[len("task_"):-len(".json")]
            tasks[tid] = _read_task_info(path, tid)
    for tid in sorted(files.subdirs("proprio_stats")):
        index = tasks.setdefault(tid, TaskIndex(tid))
        try:
            index.proprio_dirs.update(files.subdirs("proprio_stats", tid))
        except OSError as exc:  # unreadable task folder: an error for each of its episodes, not the run
            index.problem = EpisodeError(f"folder unreadable ({exc.strerror or exc})",
                                         file=str(files.root / "proprio_stats" / tid), field="(folder)")
    return tasks
