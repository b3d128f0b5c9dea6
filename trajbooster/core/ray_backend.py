"""Retargeting on a pool of long-lived Ray actors.

Each actor (one CPU) builds the run's components once (plugin registry, source, mapper, retarget model),
then retargets the shards it is handed, writing each episode file itself (atomically) and returning the
records, which the driver appends to ``episodes.jsonl`` as each shard finishes. The pool is started
before the driver fits the workspace mapping, so the actors import and build while the driver fits; the
fitted statistics travel with every shard. A shard re-run after a crash only redoes episodes without a
record, so shards are idempotent; an actor that dies mid-shard is restarted by Ray and its shard is split
into single episodes, so only the episode that kills a worker is recorded as failed.

Worker log messages (skip warnings, tracebacks) come back with the records and are logged on the driver,
so they reach the terminal and ``logs/run.log``. ``execution.ray_address`` selects a cluster (``"auto"`` or
``"ray://host:10001"``); without one a local runtime with ``execution.num_workers`` CPUs is started.
"""

from __future__ import annotations

import logging
import os
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from pydantic import BaseModel

from trajbooster.core.config import RunConfig
from trajbooster.core.run_dir import FAILED, RunPaths

log = logging.getLogger(__name__)
Record = dict[str, Any]


def absolute_paths(model: BaseModel, base: Path) -> list[tuple[str, Path]]:
    """Make every relative ``Path`` in ``model`` (recursively, in place) absolute against ``base``.

    Returns ``(field, path)`` for each path set in the config, so a worker node can check it sees them.
    A config's relative paths mean the driver's working directory; a node elsewhere has another one.
    """
    found: list[tuple[str, Path]] = []

    def fix(value: Any, where: str) -> Any:
        if isinstance(value, Path):
            value = value if value.is_absolute() else (base / value)
            found.append((where, value))
            return value
        if isinstance(value, BaseModel):
            for name in type(value).model_fields:
                new = fix(getattr(value, name), f"{where}.{name}" if where else name)
                object.__setattr__(value, name, new)   # frozen or validated models alike; the type is kept
            return value
        if isinstance(value, list):
            return [fix(v, f"{where}[{i}]") for i, v in enumerate(value)]
        if isinstance(value, tuple):
            return tuple(fix(v, f"{where}[{i}]") for i, v in enumerate(value))
        if isinstance(value, dict):
            return {k: fix(v, f"{where}.{k}") for k, v in value.items()}
        return value

    fix(model, "")
    return found


class _Collect(logging.Handler):
    """Keeps a worker's log messages to send back to the driver with the shard's records."""

    def __init__(self) -> None:
        super().__init__(logging.INFO)
        self.lines: list[tuple[int, str, str]] = []

    def emit(self, record: logging.LogRecord) -> None:
        text = record.getMessage()
        if record.exc_info:
            text += "\n" + logging.Formatter().formatException(record.exc_info)
        self.lines.append((record.levelno, record.name, text))


class RetargetWorker:
    """The actor: components built once in ``__init__``, one shard per :meth:`run` call."""

    def __init__(self, cfg_json: dict[str, Any], root: str, cwd: str, visible: list[tuple[str, str]]):
        import socket

        from trajbooster.core.errors import ConfigError

        if os.path.isdir(cwd):  # plugin settings that are plain strings may still be relative paths
            os.chdir(cwd)
        self.node = socket.gethostname()
        missing = [(f, f"{p} exists on the driver but not on node {self.node}: make it visible at the same "
                       "path on every node (shared storage)") for f, p in visible if not os.path.exists(p)]
        if missing:
            raise ConfigError(missing)
        self.handler = _Collect()
        root_log = logging.getLogger()
        for h in list(root_log.handlers):
            root_log.removeHandler(h)
        root_log.addHandler(self.handler)
        root_log.setLevel(logging.INFO)

        from trajbooster.core.plugins import get_registry
        from trajbooster.core.retarget_runner import build_components

        registry = get_registry()
        self.cfg = RunConfig.model_validate(cfg_json, context={"registry": registry})
        self.paths = RunPaths(Path(root))
        self.comps = build_components(self.cfg, registry)

    def ready(self) -> str:
        """Returns once the components are built (the node's host name)."""
        return self.node

    def run(self, ids: list[str], mapper_state: dict[str, Any] | None) -> tuple[list[Record], list]:
        """Retarget ``ids``; returns their records and the log messages written meanwhile."""
        from trajbooster.core.retarget_runner import RetargetRunner

        self.handler.lines = []
        if mapper_state is not None and "fittable" in self.comps.mapper.capabilities:
            self.comps.mapper.load_state_dict(mapper_state)
        out: list[Record] = []
        RetargetRunner(self.comps, self.paths, self.cfg.seed, out.append).run(ids)
        return out, self.handler.lines


def shard(ids: Sequence[str], n: int) -> list[list[str]]:
    """Split ids into ``n`` contiguous, nearly equal shards (empty shards dropped)."""
    n = max(1, min(n, len(ids)))
    k, r = divmod(len(ids), n)
    out, start = [], 0
    for i in range(n):
        end = start + k + (1 if i < r else 0)
        out.append(list(ids[start:end]))
        start = end
    return [s for s in out if s]


def num_shards(num_ids: int, workers: int, batch_size: int) -> int:
    """Shards for ``num_ids`` episodes: enough to keep every worker busy (up to four per worker, so progress
    shows and stragglers even out) but never smaller than one retarget batch when there is enough work,
    since a shard of one episode would waste the model's parallel environments."""
    by_batch = -(-num_ids // max(1, batch_size))
    return max(1, min(num_ids, max(workers, min(workers * 4, by_batch))))


class RetargetPool:
    """``execution.num_workers`` retarget actors; they start building as soon as the pool is made.

    Args:
        cfg: The run config (its relative paths are resolved against the driver's working directory).
        paths: The run directory, visible at the same path on every node.
    """

    def __init__(self, cfg: RunConfig, paths: RunPaths):
        try:
            import ray
        except ImportError:
            raise RuntimeError("execution.backend 'ray' needs Ray: pip install 'trajbooster[ray]'") from None
        import time

        self.ray, ex = ray, cfg.execution
        self._started = False
        self.timings: dict[str, float] = {}
        """Seconds spent starting or connecting to Ray (``ray_init``) and waiting, once the driver needed
        them, for the workers to finish building (``ray_workers_wait``)."""
        t0 = time.perf_counter()
        if not ray.is_initialized():
            kw: dict[str, Any] = {"runtime_env": ex.ray_runtime_env} if ex.ray_runtime_env else {}
            if ex.ray_address:
                ray.init(address=ex.ray_address, **kw)
            else:
                # "local": a runtime of our own, even where `ray start` left a cluster behind on this machine
                ray.init(address="local", num_cpus=ex.num_workers, include_dashboard=False, **kw)
            self._started = True
        self.timings["ray_init"] = time.perf_counter() - t0
        try:
            cfg = cfg.model_copy(deep=True)
            cwd = Path.cwd()
            visible = [(f, str(p)) for f, p in absolute_paths(cfg, cwd) if p.exists()]
            cfg_json = cfg.model_dump(mode="json")
            actor = ray.remote(num_cpus=1, max_restarts=-1, max_task_retries=0)(RetargetWorker)
            self.actors = [actor.remote(cfg_json, str(paths.root.resolve()), str(cwd), visible)
                           for _ in range(ex.num_workers)]
        except BaseException:
            self.close()
            raise

    def run(self, ids: Sequence[str], emit: Callable[[Record], None], batch_size: int = 1,
            mapper_state: dict[str, Any] | None = None) -> None:
        """Retarget ``ids`` on the actors, emitting records as shards finish."""
        ray = self.ray
        from ray.exceptions import RayActorError

        self.wait_ready()
        state = ray.put(mapper_state)
        todo = [(s, True) for s in shard(ids, num_shards(len(ids), len(self.actors), batch_size))]
        idle, running = list(self.actors), {}
        while todo or running:
            while todo and idle:
                a = idle.pop()
                ids_, splittable = todo.pop(0)
                running[a.run.remote(ids_, state)] = (a, ids_, splittable)
            done, _ = ray.wait(list(running), num_returns=1)
            a, ids_, splittable = running.pop(done[0])
            try:
                records, lines = ray.get(done[0])
                idle.append(a)
            except RayActorError as exc:  # the process died (a segfault, out of memory): isolate the episode
                if self._revive(a):
                    idle.append(a)
                elif not idle and not running:
                    raise RuntimeError(f"every Ray retarget worker died; the last error: {exc}") from None
                if splittable and len(ids_) > 1:
                    log.warning("a Ray worker died on a shard of %d episodes (%s); retrying them one by one",
                                len(ids_), type(exc).__name__)
                    todo += [([e], False) for e in ids_]
                    continue
                log.error("a Ray worker died retargeting %s: %s", ids_[0], exc)
                records, lines = [{"episode_id": ids_[0], "status": FAILED, "stage": "retarget",
                                   "reason": f"the Ray worker process died ({type(exc).__name__})"}], []
            for level, name, text in lines:
                logging.getLogger(name).log(level, "[ray worker] %s", text)
            for rec in records:
                emit(rec)

    def _revive(self, actor: Any, timeout_s: float = 300.0) -> bool:
        """Wait for Ray to restart a dead actor (it rebuilds its components); False if it does not come back."""
        import time

        from ray.exceptions import ActorUnavailableError, GetTimeoutError, RayActorError

        t0 = time.perf_counter()
        while time.perf_counter() - t0 < timeout_s:
            try:
                self.ray.get(actor.ready.remote(), timeout=timeout_s)
                return True
            except ActorUnavailableError:   # being restarted
                time.sleep(0.5)
            except RayActorError as exc:    # gone for good (its constructor failed on restart)
                log.error("a Ray retarget worker is gone for good: %s", exc)
                return False
            except GetTimeoutError:
                break
        return False

    def wait_ready(self) -> list[str]:
        """Wait until every actor has built its components; the node names.

        Raises:
            RuntimeError: an actor could not start (a path a node cannot see, a missing plugin), with the
                worker's error.
        """
        import time

        from ray.exceptions import RayActorError

        t0 = time.perf_counter()
        try:
            nodes = self.ray.get([a.ready.remote() for a in self.actors])
            self.timings.setdefault("ray_workers_wait", time.perf_counter() - t0)
            return nodes
        except RayActorError as exc:
            raise RuntimeError(f"the Ray retarget workers could not start: {exc}") from None

    def close(self) -> None:
        """Stop the actors (and the runtime, when this pool started it)."""
        for a in getattr(self, "actors", []):
            self.ray.kill(a)
        self.actors = []
        if self._started:
            self.ray.shutdown()
            self._started = False
