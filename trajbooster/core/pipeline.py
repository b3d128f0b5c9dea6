"""The run: source -> workspace mapping -> end-effector mapping -> retargeting -> export -> policy.

Resumable: an episode with a retarget record in ``episodes.jsonl`` (and, when it was retargeted, its
``.npz``) is not retargeted again unless ``force``; exported shards are reused; policy stages resume from
their checkpoints. Each episode keeps one result per phase (retarget, export), so an episode skipped at
export keeps its retarget result and is exported once the cause is fixed and the run is repeated with
``retry_failed`` (which also retries episodes skipped or failed in the retarget phase). A run directory
remembers the settings of each stage (:mod:`.run_state`): changed retarget or training settings are
refused (they would mix old and new outputs), changed export settings re-export every episode.
"""

from __future__ import annotations

import contextlib
import logging
import time
from collections import Counter
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from trajbooster.core import exporter, progress
from trajbooster.core.config import RunConfig, dump_config
from trajbooster.core.episode_io import load_target_episode
from trajbooster.core.errors import ConfigError, EpisodeError
from trajbooster.core.retarget_runner import Components, Record, RetargetRunner, build_components
from trajbooster.core.run_dir import FAILED, INVALID, OK, SKIPPED, EpisodeRecords, RunPaths, write_json
from trajbooster.core.run_state import RunState

log = logging.getLogger(__name__)
STAGES = ("retarget", "export", "train", "evaluate", "report")


class Pipeline:
    """One configured run.

    Args:
        cfg: The validated run config.
        registry: The registry the config was validated against.
        force: Redo finished episodes and stages.
        retry_failed: Also redo episodes whose last result in a phase is skipped or failed.
    """

    def __init__(self, cfg: RunConfig, registry: Any, force: bool = False, retry_failed: bool = False):
        self.cfg, self.registry, self.force, self.retry_failed = cfg, registry, force, retry_failed
        self.paths = RunPaths(Path(cfg.output_dir))
        self.records = EpisodeRecords(self.paths.records)
        self.state = RunState(self.paths.run_state)
        self.timings: dict[str, float] = {}
        self.policy_metrics: dict[str, Any] = {}
        self.workspace_fit: dict[str, Any] = {}
        self._reexport = False

    def check_settings(self, stages: Sequence[str]) -> None:
        """Compare each requested stage's settings with those its outputs were made with.

        Raises:
            ConfigError: retarget or training settings changed while their outputs exist (use ``force``
                or another ``output_dir``).
        """
        if self.force:
            return
        problems = []
        uses = {"retarget": {"retarget", "export", "report"}, "train": {"train", "evaluate"}}
        for stage, has_output in (("retarget", self.paths.records.is_file()),
                                  ("train", (self.paths.root / "policy").is_dir())):
            if uses[stage] & set(stages) and has_output:
                problems += [(f"{stage} settings", f"{c} since {self.paths.root} was made")
                             for c in self.state.changes(self.cfg, stage)]
        if problems:
            raise ConfigError(problems + [("output_dir", "its outputs were made with the old settings: run with "
                                           "--force to redo them, or choose another output_dir")])
        changes = self.state.changes(self.cfg, "export") if "export" in stages else []
        if changes and (self.paths.shards.exists() or self.paths.dataset.exists()):
            log.warning("export settings changed (%s): every episode is exported again", "; ".join(changes))
            self._reexport = True

    # ------------------------------------------------------------------------------------------
    def run(self, stages: Sequence[str] = STAGES) -> dict[str, Any]:
        """Run the stages in order and return the summary (also written to ``summary.json``)."""
        self.check_settings(stages)
        self.paths.root.mkdir(parents=True, exist_ok=True)
        self.paths.config.write_text(dump_config(self.cfg))
        if self.force and self.paths.records.exists():
            self.paths.records.unlink()
        with progress.task("building components"):
            comps = build_components(self.cfg, self.registry)
        if self.cfg.policy is not None and ({"retarget", "export", "train"} & set(stages)):
            self.check_policy_fits(comps)
        ids = comps.source.episode_ids()
        if self.cfg.execution.max_episodes:
            ids = ids[: self.cfg.execution.max_episodes]
        if self.paths.summary.is_file() and not self.force:  # keep earlier policy results when stages are skipped
            import json

            earlier = json.loads(self.paths.summary.read_text())
            self.policy_metrics = dict(earlier.get("policy", {}))
            self.workspace_fit = dict(earlier.get("workspace_fit", {}))
        pool = None
        if "retarget" in stages:
            self.state.record(self.cfg, "retarget")   # before the fit: its statistics are an output too
            if self.cfg.execution.backend == "ray" and self.pending(ids):
                pool = self._ray_pool()   # the workers import and build while the driver fits the mapping
        try:
            if "retarget" in stages or "report" in stages:
                self.prepare_mapper(comps, ids)
            if "retarget" in stages:
                self._timed("retarget", self.retarget, comps, ids, pool)
        finally:
            if pool is not None:
                self.timings.update(pool.timings)
                pool.close()
        if "export" in stages and self.cfg.export.enabled:
            self._timed("export", self.export, comps, ids)
        if "train" in stages and self.cfg.policy is not None:
            self._timed("train", self.train)
        if "evaluate" in stages and self.cfg.policy is not None:
            self._timed("evaluate", self.evaluate)
        summary = self.summary(ids)
        if "report" in stages:
            from trajbooster.core.report import write_report

            with progress.task("writing report"):
                summary["paths"]["report"] = str(write_report(self.paths, comps, ids, summary))
        write_json(self.paths.summary, summary)
        return summary

    def check_policy_fits(self, comps: Components) -> None:
        """Fail before any retargeting when the policy cannot train on the retarget model's layouts.

        Raises:
            ConfigError: under ``policy`` and ``retarget``, with the policy's reasons.
        """
        entry = self.registry.get("policy", self.cfg.policy.type)
        problems = entry.cls.check_layouts(self.cfg.policy, comps.retarget.state_layout, comps.retarget.action_layout)
        if problems:
            what = f"{self.cfg.retarget.type} state / action layouts"
            raise ConfigError([("policy", f"{self.cfg.policy.type} cannot train on {what}: {p}") for p in problems]
                              + [("retarget", "choose a layout the policy takes, or another policy")])

    def _timed(self, name: str, fn: Any, *args: Any) -> None:
        t0 = time.perf_counter()
        log.info("stage %s", name)
        fn(*args)
        self.timings[name] = time.perf_counter() - t0

    # ------------------------------------------------------------------------------------------
    def prepare_mapper(self, comps: Components, ids: Sequence[str]) -> None:
        """Load fitted workspace statistics from the run directory, or fit and save them."""
        mapper = comps.mapper
        if "fittable" not in mapper.capabilities:
            return
        import json

        if self.paths.workspace_stats.is_file() and not self.force:
            mapper.load_state_dict(json.loads(self.paths.workspace_stats.read_text()))
        else:
            log.info("fitting workspace mapping on the episodes of %d that read and pass their checks", len(ids))
            with progress.task("fitting workspace mapping"):
                mapper.fit(self._good_episodes(comps, ids))
            write_json(self.paths.workspace_stats, mapper.state_dict())
        self.workspace_fit = mapper.fit_summary()

    def _good_episodes(self, comps: Components, ids: Sequence[str]):
        """Episodes that load (read and plausibility checks passed) and were not skipped at load before."""
        skipped = {e for e, r in self.records.latest().items() if r["status"] == SKIPPED and not self.force}
        for eid in ids:
            if eid in skipped:
                continue
            try:
                yield comps.source.load(eid)
            except (EpisodeError, OSError):
                continue  # recorded when the retarget stage reaches it

    def pending(self, ids: Sequence[str]) -> list[str]:
        """Ids without a retarget result, whose retargeted file went missing, or (``retry_failed``)
        whose last retarget result is skipped or failed."""
        done = self.records.latest("retarget")
        out = []
        for eid in ids:
            rec = done.get(eid)
            if rec is None:
                out.append(eid)
            elif rec["status"] in (OK, INVALID) and not self.paths.episode_file(eid).is_file():
                out.append(eid)
            elif rec["status"] in (SKIPPED, FAILED) and self.retry_failed:
                out.append(eid)
        return out

    def _ray_pool(self) -> Any:
        from trajbooster.core.ray_backend import RetargetPool

        with progress.task(f"starting {self.cfg.execution.num_workers} Ray workers"):
            return RetargetPool(self.cfg, self.paths)

    def retarget(self, comps: Components, ids: Sequence[str], pool: Any = None) -> None:
        """Retarget every pending episode (locally, or on Ray: on ``pool`` when given, a
        :class:`~trajbooster.core.ray_backend.RetargetPool`); the mapper is already prepared."""
        todo = self.pending(ids)
        log.info("%d episodes to retarget (%d already done)", len(todo), len(ids) - len(todo))
        if not todo:
            return
        own = pool is None and self.cfg.execution.backend == "ray"
        if own:
            pool = self._ray_pool()
        try:
            self._retarget(comps, todo, pool)
        finally:
            if own:
                pool.close()

    def _retarget(self, comps: Components, todo: list[str], pool: Any) -> None:
        with progress.task("retargeting", total=len(todo)) as bar:
            def emit(rec: Record) -> None:
                self.records.append(rec)
                bar.advance(1, status=rec["status"])

            if pool is not None:
                fitted = "fittable" in comps.mapper.capabilities
                pool.run(todo, emit, comps.retarget.batch_size, comps.mapper.state_dict() if fitted else None)
            else:
                RetargetRunner(comps, self.paths, self.cfg.seed, emit).run(todo)

    # ------------------------------------------------------------------------------------------
    def exportable(self, ids: Sequence[str]) -> list[str]:
        """Retargeted episodes good enough to export, in source order."""
        latest = self.records.latest("retarget")
        out = []
        for eid in ids:
            rec = latest.get(eid)
            if rec is None or rec["status"] not in (OK, INVALID):
                continue
            if rec["status"] == INVALID and rec.get("valid_fraction", 0.0) < self.cfg.export.min_valid_fraction:
                continue
            if rec["status"] == OK or self.cfg.export.min_valid_fraction < 1.0:
                out.append(eid)
        return out

    def export(self, comps: Components, ids: Sequence[str]) -> None:
        """Write new shards for episodes not yet exported, then aggregate all shards into ``dataset/``.

        An episode whose last export result is skipped or failed is tried again only with ``retry_failed``.
        """
        wanted = self.exportable(ids)
        if (self.force or self._reexport) and self.paths.shards.exists():
            import shutil

            shutil.rmtree(self.paths.shards)
        self.state.record(self.cfg, "export")
        have = exporter.exported_ids(self.paths.shards)
        refused = {e for e, r in self.records.latest("export").items()
                   if r["status"] in (SKIPPED, FAILED)} if not (self.retry_failed or self.force or self._reexport) else set()
        todo = [e for e in wanted if e not in have and e not in refused]
        size = self.cfg.export.shard_size
        next_index = len({s for s in have.values()})
        export_cfg = exporter.resolve_config(self.cfg.export, comps.retarget.robot_type)
        shard_cfg = export_cfg.model_copy(update={"format": "v3"})  # shards are merged by LeRobot: always v3

        def on_error(exc: EpisodeError) -> None:
            log.warning("not exported: %s", exc)
            self.records.append({"episode_id": exc.episode or "?", "status": SKIPPED, "stage": "export",
                                 "reason": str(exc), "error": exc.to_dict()})

        # nothing new (a resumed run): no bar, which would sit at 0/0 while its clock runs
        with progress.task("exporting", total=len(todo)) if todo else contextlib.nullcontext() as bar:
            for k in range(0, len(todo), size):
                chunk = todo[k:k + size]
                shard = self.paths.shards / f"shard-{next_index:05d}-{chunk[0]}"
                next_index += 1

                def episodes(chunk: list[str] = chunk):
                    for eid in chunk:
                        bar.advance(1)
                        try:
                            cams = comps.source.load(eid).cameras
                            yield load_target_episode(self.paths.episode_file(eid), cams)
                        except EpisodeError as exc:
                            exc.episode = exc.episode or eid
                            on_error(exc)
                        except OSError as exc:
                            on_error(EpisodeError(f"cannot read ({exc.strerror or exc})", episode=eid,
                                                  file=exc.filename, field="(file)"))

                try:
                    exporter.write_lerobot_dataset(episodes(), shard, shard_cfg, on_error=on_error)
                except EpisodeError as exc:  # every episode of the shard was bad: nothing to write
                    log.warning("shard %s: %s", shard.name, exc)
                    continue
                for row in exporter.read_manifest(shard):
                    self.records.append({"episode_id": row["episode_id"], "status": OK, "stage": "export",
                                         "shard": shard.name})
        shards = sorted({self.paths.shards / s for e, s in exporter.exported_ids(self.paths.shards).items()
                         if e in set(wanted)})
        if not shards:
            log.warning("no episode to export")
            return
        in_dataset = [r["episode_id"] for r in exporter.read_manifest(self.paths.dataset)]
        in_shards = [r["episode_id"] for s in shards for r in exporter.read_manifest(s)]
        v3_root = self.paths.dataset_v3 if export_cfg.format == "v2.1" else None
        v3_missing = v3_root is not None and not (v3_root / exporter.MANIFEST).is_file()
        if in_dataset != in_shards or self.force or self._reexport or v3_missing:
            with progress.task(f"aggregating {len(shards)} shards into the dataset"):
                exporter.aggregate(shards, self.paths.dataset, export_cfg, v3_root=v3_root)
        if v3_root is None and self.paths.dataset_v3.exists():  # left by an earlier v2.1 export
            import shutil

            shutil.rmtree(self.paths.dataset_v3)

    def lerobot_dataset(self) -> Path:
        """The exported dataset as LeRobot 0.4.4 reads it (v3): ``dataset/``, or its v3 copy with format v2.1."""
        return self.paths.dataset_v3 if self.cfg.export.format == "v2.1" else self.paths.dataset

    # ------------------------------------------------------------------------------------------
    def _policy(self) -> Any:
        return self.registry.create("policy", self.cfg.policy)

    def train(self) -> None:
        """Post-pre-train on the exported triplets, then post-train on target-domain data if given."""
        self.state.record(self.cfg, "train")
        with progress.task("loading the policy"):
            policy = self._policy()
        init = None
        if self.cfg.training.ppt and self.lerobot_dataset().is_dir():
            rep = policy.train(self.lerobot_dataset(), stage="ppt", output_dir=self.paths.policy("ppt"))
            self.policy_metrics["ppt"] = {"steps": rep.steps, "final_loss": rep.final_loss,
                                          "checkpoint": rep.checkpoint, **dict(rep.metrics),
                                          "artifacts": dict(rep.artifacts)}
            init = Path(rep.checkpoint)
        if self.cfg.training.post_train_dataset is not None:
            rep = policy.train(Path(self.cfg.training.post_train_dataset), stage="post_train",
                               output_dir=self.paths.policy("post_train"), init_from=init)
            self.policy_metrics["post_train"] = {"steps": rep.steps, "final_loss": rep.final_loss,
                                                 "checkpoint": rep.checkpoint, **dict(rep.metrics),
                                                 "artifacts": dict(rep.artifacts)}

    def evaluate(self) -> None:
        """Offline evaluation of the last trained checkpoint."""
        stage = "post_train" if "post_train" in self.policy_metrics else "ppt"
        if stage not in self.policy_metrics:
            return
        data = self.cfg.training.evaluate_dataset or self.cfg.training.post_train_dataset or self.lerobot_dataset()
        with progress.task("loading the policy checkpoint"):
            policy = self._policy()
            policy.load(Path(self.policy_metrics[stage]["checkpoint"]))
        metrics = policy.evaluate(Path(data), self.cfg.training.eval_episodes)
        self.policy_metrics["evaluation"] = {"dataset": str(data), "checkpoint_stage": stage, **metrics}
        write_json(self.paths.root / "evaluation.json", self.policy_metrics["evaluation"])
        cl = self.cfg.training.closed_loop
        if self.cfg.task_suite is not None and cl.episodes_per_cell > 0:
            from trajbooster.core.closed_loop import PolicyActor, evaluate, format_table

            suite = self.registry.create("task_suite", self.cfg.task_suite)
            res = evaluate(suite, {stage: PolicyActor(policy, self.cfg.seed, samples=cl.samples)}, cl.episodes_per_cell, cl.seed,
                           out_dir=self.paths.root / "closed_loop", video_per_task=cl.video_per_task, tasks=cl.tasks,
                           notes={stage: {"checkpoint": self.policy_metrics[stage]["checkpoint"]}})
            log.info("closed-loop success:\n%s", format_table(res))
            self.policy_metrics["closed_loop"] = {"actors": res["actors"], "videos": res["videos"],
                                                  "settings": res["settings"]}

    # ------------------------------------------------------------------------------------------
    def summary(self, ids: Sequence[str]) -> dict[str, Any]:
        """Counts, reasons, tracking errors, throughput, policy metrics and paths."""
        outcome = self.records.outcome()
        retarget = self.records.latest("retarget")
        recs = [outcome[i] for i in ids if i in outcome]
        status = Counter(r["status"] for r in recs)
        retargeted = [retarget[i] for i in ids if i in retarget and retarget[i]["status"] in (OK, INVALID)]
        frames = sum(r.get("num_frames", 0) for r in retargeted)
        sim_seconds = sum(r.get("seconds", 0.0) for r in retargeted)
        duration = sum(r.get("duration_s", 0.0) for r in retargeted)

        def mean(key: str) -> float | None:
            vals = [r[key] for r in retargeted if r.get(key) is not None]
            return float(np.mean(vals)) if vals else None

        exported = [r["episode_id"] for r in exporter.read_manifest(self.paths.dataset)]
        hints = []
        if status.get(SKIPPED, 0) + status.get(FAILED, 0):
            hints.append(f"{status.get(SKIPPED, 0) + status.get(FAILED, 0)} episodes were skipped or failed; fix the "
                         "cause and run again with --retry-failed to redo only those")
        hints += list(self.workspace_fit.get("flags", []))
        warned = {r["episode_id"]: r["warnings"] for r in retargeted if r.get("warnings")}
        warning_counts = Counter(w for ws in warned.values() for w in ws)
        if warned:
            hints.append(f"{len(warned)} episodes were accepted with {sum(warning_counts.values())} warnings "
                         f"(summary.json: warnings; episodes.jsonl: per episode)")
        return {
            "name": self.cfg.name,
            "episodes": {"selected": len(ids), "ok": status.get(OK, 0), "invalid": status.get(INVALID, 0),
                         "skipped": status.get(SKIPPED, 0), "failed": status.get(FAILED, 0),
                         "exported": len(exported), "not_processed": len(ids) - len(recs)},
            "problems": [{"episode_id": r["episode_id"], "status": r["status"], "stage": r.get("stage"),
                          "reason": r.get("reason")} for r in recs if r["status"] != OK],
            "tracking": {"pos_err_mean_cm": mean("pos_err_mean_cm"), "rot_err_mean_deg": mean("rot_err_mean_deg"),
                         "valid_fraction_mean": mean("valid_fraction")},
            "throughput": {"frames": frames, "retarget_seconds": sim_seconds,
                           "frames_per_s": frames / sim_seconds if sim_seconds > 0 else None,
                           "realtime_factor": duration / sim_seconds if sim_seconds > 0 else None},
            "stage_seconds": self.timings,
            "workspace_fit": self.workspace_fit,
            "warnings": {"episodes": len(warned), "total": sum(warning_counts.values()),
                         "most_common": [{"warning": w, "count": n} for w, n in warning_counts.most_common(20)]},
            "hints": hints,
            "policy": self.policy_metrics,
            "paths": {"run": str(self.paths.root), "dataset": str(self.paths.dataset) if exported else None,
                      "records": str(self.paths.records), "summary": str(self.paths.summary),
                      "log": str(self.paths.log)},
        }
