"""Semantic checks of a run config, run by ``trajbooster validate`` and before ``trajbooster run``.

Every component config in the run, nested ones included (a retarget model's worker and manager, a
policy's backbone), gets its class's ``check_config``; then the checks that need two components at
once: cameras the exporter wants against those the source attaches, the policy against the retarget
model's state / action layouts, and an ``output_dir`` that can be written.
"""

from __future__ import annotations

import os
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from pydantic import BaseModel

from trajbooster.core.config import ComponentConfig, RunConfig


def iter_components(model: BaseModel, prefix: str = "") -> Iterator[tuple[str, ComponentConfig]]:
    """``(dotted path, config)`` of every component config inside ``model``, outermost first."""
    for name in type(model).model_fields:
        value = getattr(model, name)
        path = f"{prefix}.{name}" if prefix else name
        yield from _walk(value, path)


def _walk(value: Any, path: str) -> Iterator[tuple[str, ComponentConfig]]:
    if isinstance(value, ComponentConfig):
        yield path, value
    if isinstance(value, BaseModel):
        yield from iter_components(value, path)
    elif isinstance(value, list | tuple):
        for i, item in enumerate(value):
            yield from _walk(item, f"{path}[{i}]")
    elif isinstance(value, dict):
        for k, item in value.items():
            yield from _walk(item, f"{path}.{k}")


def _entry_for(registry: Any, config: ComponentConfig) -> Any:
    for entry in registry.entries():
        if type(config) is entry.config_cls:
            return entry
    return None


def component_problems(cfg: RunConfig, registry: Any) -> list[tuple[str, str]]:
    """``check_config`` of every component config in ``cfg`` (nested ones included)."""
    problems: list[tuple[str, str]] = []
    for path, sub in iter_components(cfg):
        entry = _entry_for(registry, sub)
        if entry is None:
            continue
        try:
            found = entry.checks.check_config(sub)
        except Exception as exc:  # a plugin's check itself broke: say so instead of passing
            found = [("", f"check_config of {entry.kind} {entry.name!r} raised {type(exc).__name__}: {exc}")]
        problems += [(f"{path}.{p}" if p else path, m) for p, m in found]
    return problems


def camera_problems(cfg: RunConfig, registry: Any) -> list[tuple[str, str]]:
    """Cameras named in ``export.cameras`` that the source does not attach."""
    if not cfg.export.enabled:
        return []
    cls = registry.get("source", cfg.source.type).checks
    attached = cls.camera_names(cfg.source)
    if attached is None:
        return []
    missing = [c for c in cfg.export.cameras if c not in attached]
    if not missing:
        return []
    return [("export.cameras", f"camera {c!r} is not attached by source {cfg.source.type!r} (it attaches "
                               f"{list(attached) or 'none'}); add it to the source's cameras or remove it here")
            for c in missing]


def policy_problems(cfg: RunConfig, registry: Any) -> list[tuple[str, str]]:
    """The policy against the retarget model's state and action layouts."""
    if cfg.policy is None:
        return []
    try:
        model = registry.create("retarget", cfg.retarget)
        state, action = model.state_layout, model.action_layout
    except Exception as exc:
        return [("retarget", f"cannot be built to read its layouts ({type(exc).__name__}: {exc})")]
    cls = registry.get("policy", cfg.policy.type).checks
    return [("policy", f"{cfg.policy.type} cannot train on {cfg.retarget.type} state / action layouts: {p}")
            for p in cls.check_layouts(cfg.policy, state, action)]


def output_dir_problems(cfg: RunConfig) -> list[tuple[str, str]]:
    """``output_dir`` must be a folder, or creatable in a writable folder."""
    out = Path(cfg.output_dir)
    if out.exists():
        if not out.is_dir():
            return [("output_dir", f"{out} exists and is not a folder")]
        if not os.access(out, os.W_OK | os.X_OK):
            return [("output_dir", f"{out} is not writable")]
        return []
    parent = out.parent
    while not parent.exists() and parent != parent.parent:
        parent = parent.parent
    if not parent.is_dir():
        return [("output_dir", f"{parent} is not a folder, so {out} cannot be created")]
    if not os.access(parent, os.W_OK | os.X_OK):
        return [("output_dir", f"{parent} is not writable, so {out} cannot be created")]
    return []


def dataset_problems(cfg: RunConfig) -> list[tuple[str, str]]:
    problems = []
    for name in ("post_train_dataset", "evaluate_dataset"):
        p = getattr(cfg.training, name)
        if p is not None and not (Path(p) / "meta" / "info.json").is_file():
            problems.append((f"training.{name}", f"{p} is not a LeRobot dataset (no meta/info.json)"))
    return problems


def semantic_problems(cfg: RunConfig, registry: Any) -> list[tuple[str, str]]:
    """Every semantic problem of ``cfg``, each once, in the order found."""
    found = component_problems(cfg, registry)
    found += camera_problems(cfg, registry)
    if not found:  # the layouts need a built retarget model, which a bad nested config would only repeat
        found += policy_problems(cfg, registry)
    found += output_dir_problems(cfg) + dataset_problems(cfg)
    return list(dict.fromkeys(found))
