"""Shared output of the flat-metric benchmarks: a two-column table on stdout and the JSON results file."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any


def emit(results: dict[str, Any], out: Path) -> None:
    """Print ``results`` as a metric/value table and write them to ``out`` as JSON."""
    print(f"{'metric':32s} value")
    for k, v in results.items():
        print(f"{k:32s} {v:.4g}" if isinstance(v, float) else f"{k:32s} {v}")
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(results, indent=2) + "\n")
