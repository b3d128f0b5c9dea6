"""Channel names of LeRobot features, and picking channels by name or index."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from math import prod
from typing import Any


def flat_names(feature: Mapping[str, Any]) -> list[str] | None:
    """Names of a feature's flattened channels, or None when ``meta/info.json`` gives none that fit.

    LeRobot writes ``names`` as a list (``["x", "y", "z"]``), a mapping of lists (``{"motors": [...]}``, taken
    in order) or None; a list whose length is not the feature's size (``["height", "width", "channels"]`` of
    an image) names axes, not channels.
    """
    names = feature.get("names")
    if isinstance(names, Mapping):
        names = [n for v in names.values() for n in (v if isinstance(v, list | tuple) else [v])]
    if not isinstance(names, list | tuple):
        return None
    size = prod(int(s) for s in feature.get("shape", [len(names)]))
    return [str(n) for n in names] if len(names) == size else None


def resolve(features: Mapping[str, Mapping[str, Any]], column: str, channels: Sequence[str | int]) -> list[int]:
    """Flat indices of ``channels`` in feature ``column``.

    Raises:
        ValueError: unknown column (the message lists the numeric features) or channel (lists the names).
    """
    if column not in features:
        numeric = sorted(k for k, f in features.items() if f.get("dtype") not in ("video", "image", "string"))
        raise ValueError(f"no feature {column!r}; numeric features are {numeric}")
    feature = features[column]
    size = prod(int(s) for s in feature.get("shape", [1]))
    names = flat_names(feature)
    out = []
    for ch in channels:
        if isinstance(ch, int):
            if not 0 <= ch < size:
                raise ValueError(f"{column}: channel index {ch} out of range (size {size})")
            out.append(ch)
        elif names is not None and ch in names:
            out.append(names.index(ch))
        else:
            known = names if names is not None else f"none (give indices 0..{size - 1})"
            raise ValueError(f"{column}: no channel {ch!r}; channel names are {known}")
    return out
