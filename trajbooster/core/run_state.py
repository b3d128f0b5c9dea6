"""Which settings made a run directory's outputs, so a resumed run notices a changed config.

``<output_dir>/run_state.json`` holds, per stage, the resolved config sections that decide that
stage's output and their hash, written when the stage starts producing output. On the next run the
current sections are compared with the stored ones: a stage whose settings changed would otherwise
mix old and new outputs silently (episodes retargeted with two mappings in one dataset).
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from trajbooster.core.config import RunConfig
from trajbooster.core.run_dir import write_json

STAGE_SECTIONS: dict[str, tuple[str, ...]] = {
    "retarget": ("seed", "source", "workspace_mapper", "ee_mapper", "retarget"),
    "export": ("export",),
    "train": ("policy", "training"),
}
"""Config sections that decide each stage's output. Not listed on purpose: ``name``, ``output_dir`` and
``execution`` (backend, workers and ``max_episodes`` change where and how much, not what an episode
becomes)."""
IGNORED_KEYS = {"export": ("enabled",)}


def stage_settings(cfg: RunConfig, stage: str) -> dict[str, Any]:
    """The resolved sections of ``cfg`` that decide ``stage``'s output (JSON form)."""
    data = cfg.model_dump(mode="json")
    out = {k: data[k] for k in STAGE_SECTIONS[stage]}
    for section in STAGE_SECTIONS[stage]:
        for key in IGNORED_KEYS.get(section, ()):
            if isinstance(out.get(section), dict):
                out[section] = {k: v for k, v in out[section].items() if k != key}
    return out


def settings_hash(settings: Mapping[str, Any]) -> str:
    """SHA-256 of the canonical JSON of ``settings``."""
    return hashlib.sha256(json.dumps(settings, sort_keys=True, separators=(",", ":")).encode()).hexdigest()


def _flatten(data: Any, prefix: str = "") -> dict[str, Any]:
    if isinstance(data, dict):
        out: dict[str, Any] = {}
        for k, v in data.items():
            out.update(_flatten(v, f"{prefix}.{k}" if prefix else str(k)))
        return out
    return {prefix: data}


def changed_keys(old: Mapping[str, Any], new: Mapping[str, Any]) -> list[str]:
    """``"key: old -> new"`` for every dotted key whose value differs."""
    a, b = _flatten(dict(old)), _flatten(dict(new))
    return [f"{k}: {a.get(k, '(unset)')!r} -> {b.get(k, '(unset)')!r}" for k in sorted(set(a) | set(b))
            if a.get(k, "(unset)") != b.get(k, "(unset)")]


class RunState:
    """The stored per-stage settings of one run directory."""

    def __init__(self, path: Path):
        self.path = Path(path)

    def read(self) -> dict[str, Any]:
        """The stored state (empty when absent or unreadable: an older run directory)."""
        try:
            data = json.loads(self.path.read_text())
        except (OSError, ValueError):
            return {}
        return data if isinstance(data, dict) else {}

    def changes(self, cfg: RunConfig, stage: str) -> list[str]:
        """What changed in ``stage``'s settings since its outputs were made (empty: nothing, or no record)."""
        stored = self.read().get(stage)
        if not isinstance(stored, dict) or "settings" not in stored:
            return []
        new = stage_settings(cfg, stage)
        if stored.get("hash") == settings_hash(new):
            return []
        return changed_keys(stored["settings"], new)

    def record(self, cfg: RunConfig, stage: str) -> None:
        """Store ``stage``'s current settings and hash."""
        data = self.read()
        settings = stage_settings(cfg, stage)
        data[stage] = {"hash": settings_hash(settings), "settings": settings}
        write_json(self.path, data)

    def forget(self, stage: str) -> None:
        data = self.read()
        if data.pop(stage, None) is not None:
            write_json(self.path, data)
