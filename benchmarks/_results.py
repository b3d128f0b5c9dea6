"""Shared output of the benchmarks: the JSON results file, and for flat metrics a two-column table on stdout."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any


def emit(results: dict[str, Any], out: Path) -> None:
    """Print ``results`` as a metric/value table and write them to ``out`` as JSON."""
    print(f"{'metric':32s} value")
    for k, v in results.items():
        print(f"{k:32s} {v:.4g}" if isinstance(v, float) else f"{k:32s} {v}")
    write_json(results, out)


def write_json(results: Any, out: Path) -> None:
    """Write ``results`` to ``out`` as indented JSON (creating its folder)."""
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(results, indent=2) + "\n")
