"""Load -> map -> end-effector map -> retarget -> save, for a list of episode ids.

Used by the local pipeline and, unchanged, inside each Ray worker (:mod:`.ray_backend`). Every episode
ends with exactly one record; a bad episode is recorded and skipped, never fatal.
"""

from __future__ import annotations

import logging
import time
import traceback
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from trajbooster.core.config import RunConfig
from trajbooster.core.episode_io import save_target_episode
from trajbooster.core.errors import EpisodeError
from trajbooster.core.interfaces import EndEffectorMapper, RetargetModel, SourceDataset, WorkspaceMapper
from trajbooster.core.run_dir import FAILED, INVALID, OK, SKIPPED, RunPaths
from trajbooster.core.seeding import derive_seed
from trajbooster.core.types import JointTrajectory, SourceEpisode, TargetEpisode

log = logging.getLogger(__name__)
Record = dict[str, Any]


@dataclass
class Components:
    """The built components of a run."""

    source: SourceDataset
    mapper: WorkspaceMapper
    ee_mapper: EndEffectorMapper
    retarget: RetargetModel


def build_components(cfg: RunConfig, registry: Any) -> Components:
    """Instantiate the four data components of a run config."""
    return Components(
        source=registry.create("source", cfg.source),
        mapper=registry.create("workspace_mapper", cfg.workspace_mapper),
        ee_mapper=registry.create("ee_mapper", cfg.ee_mapper),
        retarget=registry.create("retarget", cfg.retarget),
    )


def error_record(eid: str, stage: str, exc: EpisodeError) -> Record:
    """The record of an episode skipped for bad input."""
    return {"episode_id": eid, "status": SKIPPED, "stage": stage, "reason": str(exc), "error": exc.to_dict()}


def target_record(out: TargetEpisode, seconds: float) -> Record:
    """The record of a retargeted episode."""
    pos = np.asarray(out.pos_err, dtype=float)
    rot = np.asarray(out.rot_err, dtype=float)
    valid = np.asarray(out.valid, dtype=bool)
    return {
        "episode_id": out.episode_id, "task_id": out.task_id, "stage": "retarget",
        "status": OK if out.ok else INVALID, "reason": out.reason,
        "num_frames": out.num_frames, "valid_fraction": float(valid.mean()) if valid.size else 0.0,
        "pos_err_mean_cm": float(pos.mean() * 100) if pos.size else None,
        "rot_err_mean_deg": float(np.degrees(rot.mean())) if rot.size else None,
        "seconds": seconds, "duration_s": float(out.timestamps[-1] - out.timestamps[0]) if out.num_frames else 0.0,
    }


def _check_hands(hands: JointTrajectory, needed: Sequence[str], ep: SourceEpisode) -> JointTrajectory:
    missing = [n for n in needed if n not in hands.names]
    if missing:
        raise EpisodeError(f"end-effector mapper does not produce joints {missing} needed by the retarget model",
                           episode=ep.episode_id, field="hands")
    return JointTrajectory(tuple(needed), hands.select(needed))


class RetargetRunner:
    """Processes episode ids in batches of the retarget model's preferred size.

    Args:
        comps: Built components (the mapper already fitted).
        paths: The run directory.
        seed: Run seed; each episode's seed is derived from it and the episode id.
        emit: Receives every record (write it, count it, show progress).
    """

    def __init__(self, comps: Components, paths: RunPaths, seed: int, emit: Callable[[Record], None]):
        self.comps, self.paths, self.seed, self.emit = comps, paths, seed, emit

    def run(self, ids: Sequence[str]) -> None:
        """Retarget every id; each id gets exactly one record through ``emit``."""
        batch: list[tuple[SourceEpisode, JointTrajectory]] = []
        size = max(1, self.comps.retarget.batch_size)
        for eid in ids:
            item = self._prepare(eid)
            if item is not None:
                batch.append(item)
            if len(batch) >= size:
                self._flush(batch)
                batch = []
        if batch:
            self._flush(batch)

    def _prepare(self, eid: str) -> tuple[SourceEpisode, JointTrajectory] | None:
        stage = "load"
        try:
            ep = self.comps.source.load(eid)
            stage = "map"
            mapped = self.comps.mapper.map(ep)
            stage = "ee_map"
            hands = _check_hands(self.comps.ee_mapper.map(mapped.closure),
                                 self.comps.retarget.hand_joint_names, mapped)
            return mapped, hands
        except EpisodeError as exc:
            if exc.episode is None:
                exc.episode = eid
            log.warning("skipping %s: %s", eid, exc)
            self.emit(error_record(eid, stage, exc))
        except OSError as exc:  # unreadable file or folder (permissions, a vanished mount): bad input
            err = EpisodeError(f"cannot read ({exc.strerror or exc})", episode=eid, file=exc.filename, field="(file)")
            log.warning("skipping %s: %s", eid, err)
            self.emit(error_record(eid, stage, err))
        except Exception as exc:  # a component bug: record it with its traceback and go on
            log.error("episode %s crashed in %s:\n%s", eid, stage, traceback.format_exc())
            self.emit({"episode_id": eid, "status": FAILED, "stage": stage,
                       "reason": f"{type(exc).__name__}: {exc}"})
        return None

    def _flush(self, batch: list[tuple[SourceEpisode, JointTrajectory]]) -> None:
        eps = [b[0] for b in batch]
        seeds = [derive_seed(self.seed, e.episode_id) for e in eps]
        t0 = time.perf_counter()
        try:
            outs = self.comps.retarget.retarget(eps, [b[1] for b in batch], seeds)
            if len(outs) != len(eps):
                raise RuntimeError(f"retarget returned {len(outs)} episodes for {len(eps)}")
        except Exception as exc:
            if len(batch) > 1:  # isolate the culprit: run each episode alone
                log.warning("batch of %d failed (%s); retrying one by one", len(batch), exc)
                for item in batch:
                    self._flush([item])
                return
            log.error("episode %s crashed in retarget:\n%s", eps[0].episode_id, traceback.format_exc())
            self.emit({"episode_id": eps[0].episode_id, "status": FAILED, "stage": "retarget",
                       "reason": f"{type(exc).__name__}: {exc}"})
            return
        per = (time.perf_counter() - t0) / len(eps)
        warnings = {e.episode_id: [str(w) for w in e.meta.get("warnings", ())] for e in eps}
        for out in outs:
            save_target_episode(self.paths.episode_file(out.episode_id), out)
            rec = target_record(out, per)
            if warnings.get(out.episode_id):
                rec["warnings"] = warnings[out.episode_id]
            self.emit(rec)
