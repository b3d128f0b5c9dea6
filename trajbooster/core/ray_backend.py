"""Retargeting shards as Ray tasks.

Each task rebuilds the components from the run config in its own process, loads the fitted workspace
statistics the driver saved, and runs :class:`~trajbooster.core.retarget_runner.RetargetRunner` on its
shard. Tasks write their episode files themselves (atomically) and return the records, which the
driver appends to ``episodes.jsonl``; a shard re-run after a crash only redoes episodes without a
record, so shards are idempotent. ``execution.ray_address`` selects a cluster (``"auto"`` or
``"ray://host:10001"``); without one a local runtime with ``execution.num_workers`` CPUs is started.
"""

from __future__ import annotations

import json
import logging
from collections.abc import Callable, Sequence
from typing import Any

from trajbooster.core.config import RunConfig
from trajbooster.core.run_dir import RunPaths

log = logging.getLogger(__name__)


def _run_shard(cfg_json: dict[str, Any], root: str, ids: list[str], cwd: str) -> list[dict[str, Any]]:
    import os
    from pathlib import Path

    if os.path.isdir(cwd):  # relative paths in the config are relative to the driver's directory
        os.chdir(cwd)

    from trajbooster.core.plugins import get_registry
    from trajbooster.core.retarget_runner import RetargetRunner, build_components

    registry = get_registry()
    cfg = RunConfig.model_validate(cfg_json, context={"registry": registry})
    paths = RunPaths(Path(root))
    comps = build_components(cfg, registry)
    if "fittable" in comps.mapper.capabilities and paths.workspace_stats.is_file():
        comps.mapper.load_state_dict(json.loads(paths.workspace_stats.read_text()))
    out: list[dict[str, Any]] = []
    RetargetRunner(comps, paths, cfg.seed, out.append).run(ids)
    return out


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


def retarget_on_ray(cfg: RunConfig, paths: RunPaths, ids: Sequence[str],
                    emit: Callable[[dict[str, Any]], None], batch_size: int = 1) -> None:
    """Retarget ``ids`` in ``execution.num_workers`` Ray tasks, emitting records as shards finish."""
    try:
        import ray
    except ImportError:
        raise RuntimeError("execution.backend 'ray' needs Ray: pip install 'trajbooster[ray]'") from None
    ex = cfg.execution
    started = False
    if not ray.is_initialized():
        if ex.ray_address:
            ray.init(address=ex.ray_address, log_to_driver=False)
        else:
            ray.init(num_cpus=ex.num_workers, include_dashboard=False, log_to_driver=False)
        started = True
    try:
        task = ray.remote(num_cpus=1)(_run_shard)
        cfg_json = cfg.model_dump(mode="json")
        import os

        pending = [task.remote(cfg_json, str(paths.root.resolve()), s, os.getcwd())
                   for s in shard(ids, num_shards(len(ids), ex.num_workers, batch_size))]
        while pending:
            done, pending = ray.wait(pending, num_returns=1)
            for rec in ray.get(done[0]):
                emit(rec)
    finally:
        if started:
            ray.shutdown()
