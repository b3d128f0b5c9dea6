"""The run directory: where a run's files live, and its per-episode records.

Layout::

    <output_dir>/
      config.resolved.yaml     the validated config with every default filled in
      episodes.jsonl           append-only per-episode records: each stage's result, the history kept
      run_state.json           the settings each stage's outputs were made with (see run_state.py)
      workspace_stats.json     fitted workspace-mapping statistics
      retargeted/<id>.npz      target episodes (atomic writes)
      export/shards/<shard>/   LeRobot datasets of a few episodes each (atomic)
      dataset/                 the aggregated LeRobot dataset of triplets (v3, or v2.1 with export.format)
      export/dataset_v3/       with export.format v2.1: the v3 dataset it was converted from (policy training reads it)
      policy/<stage>/          checkpoints, loss curves
      summary.json             what happened, with counts, reasons, metrics and paths
      logs/run.log             the full log
"""

from __future__ import annotations

import json
import os
import threading
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

OK, SKIPPED, INVALID, FAILED = "ok", "skipped", "invalid", "failed"
"""Episode statuses: retargeted fine; bad input (not retargeted); retargeted but invalid (fall,
unreachable); crashed in a component (a bug or environment problem, logged with its traceback)."""
PHASES = ("retarget", "export")
"""Per-episode phases with their own result: ``retarget`` (record stages load, map, ee_map, retarget) and
``export`` (record stage export)."""


def phase_of(record: dict[str, Any]) -> str:
    """The phase a record reports on."""
    return "export" if record.get("stage") == "export" else "retarget"


@dataclass(frozen=True)
class RunPaths:
    """Paths inside a run directory."""

    root: Path

    @property
    def config(self) -> Path:
        return self.root / "config.resolved.yaml"

    @property
    def records(self) -> Path:
        return self.root / "episodes.jsonl"

    @property
    def run_state(self) -> Path:
        return self.root / "run_state.json"

    @property
    def workspace_stats(self) -> Path:
        return self.root / "workspace_stats.json"

    @property
    def retargeted(self) -> Path:
        return self.root / "retargeted"

    def episode_file(self, episode_id: str) -> Path:
        return self.retargeted / f"{episode_id}.npz"

    @property
    def shards(self) -> Path:
        return self.root / "export" / "shards"

    @property
    def dataset(self) -> Path:
        return self.root / "dataset"

    @property
    def dataset_v3(self) -> Path:
        return self.root / "export" / "dataset_v3"

    def policy(self, stage: str) -> Path:
        return self.root / "policy" / stage

    @property
    def summary(self) -> Path:
        return self.root / "summary.json"

    @property
    def log(self) -> Path:
        return self.root / "logs" / "run.log"


class EpisodeRecords:
    """Append-only JSON-lines log of per-episode outcomes, safe to append from several threads."""

    def __init__(self, path: Path):
        self.path = Path(path)
        self._lock = threading.Lock()

    def append(self, record: dict[str, Any]) -> None:
        """Add one record (``episode_id`` and ``status`` required); flushed and fsynced at once."""
        rec = {"time": time.time(), **record}
        line = json.dumps(rec, default=_json_default) + "\n"
        with self._lock:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            with open(self.path, "a") as fh:
                fh.write(line)
                fh.flush()
                os.fsync(fh.fileno())

    def history(self) -> dict[str, list[dict[str, Any]]]:
        """Every record of each episode id, oldest first. A truncated last line (crash mid-write) is ignored."""
        out: dict[str, list[dict[str, Any]]] = {}
        if not self.path.is_file():
            return out
        for line in self.path.read_text().splitlines():
            try:
                rec = json.loads(line)
            except json.JSONDecodeError:
                continue
            if isinstance(rec, dict) and "episode_id" in rec:
                out.setdefault(rec["episode_id"], []).append(rec)
        return out

    def latest(self, phase: str = "retarget") -> dict[str, dict[str, Any]]:
        """The last record of each episode id in ``phase`` (see :data:`PHASES`)."""
        out: dict[str, dict[str, Any]] = {}
        for eid, recs in self.history().items():
            mine = [r for r in recs if phase_of(r) == phase]
            if mine:
                out[eid] = mine[-1]
        return out

    def outcome(self) -> dict[str, dict[str, Any]]:
        """Each episode's overall result: its retarget record, unless its last export record says it was
        skipped or failed at export."""
        out = self.latest("retarget")
        for eid, rec in self.latest("export").items():
            if rec["status"] in (SKIPPED, FAILED) or eid not in out:
                out[eid] = rec
        return out


def _json_default(o: Any) -> Any:
    import numpy as np

    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, Path):
        return str(o)
    raise TypeError(f"not JSON serialisable: {type(o).__name__}")


def write_json(path: Path, data: Any) -> None:
    """Write JSON atomically."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(data, indent=2, default=_json_default))
    os.replace(tmp, path)
