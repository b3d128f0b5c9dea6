"""Per-dimension min-max normalisation to ``[-1, 1]`` and zero-padding to the head's fixed sizes."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import torch

CONSTANT_SPAN = 1e-8
"""A dimension whose max - min is at most this is constant (normalised to 0, restored to its value)."""
_EPS = CONSTANT_SPAN


@dataclass(frozen=True)
class MinMax:
    """Statistics of one feature.

    Attributes:
        min: ``(D,)`` per-dimension minimum, physical units.
        max: ``(D,)`` per-dimension maximum.
        mean: ``(D,)`` per-dimension mean (used for the predict-the-mean baseline).
    """

    min: np.ndarray
    max: np.ndarray
    mean: np.ndarray

    @property
    def dim(self) -> int:
        """``D``."""
        return int(self.min.shape[0])

    def normalize(self, x: torch.Tensor) -> torch.Tensor:
        """Physical ``(..., D)`` -> ``[-1, 1]``; constant dimensions map to 0; values are clipped."""
        lo, span = self._t(self.min, x), self._t(self.max - self.min, x)
        ok = span > _EPS
        out = torch.where(ok, 2.0 * (x - lo) / torch.where(ok, span, torch.ones_like(span)) - 1.0,
                          torch.zeros_like(x))
        return out.clamp(-1.0, 1.0)

    def unnormalize(self, x: torch.Tensor) -> torch.Tensor:
        """``[-1, 1]`` ``(..., D)`` -> physical units; constant dimensions give their value."""
        lo, span = self._t(self.min, x), self._t(self.max - self.min, x)
        return (x.clamp(-1.0, 1.0) + 1.0) * 0.5 * span + lo

    @staticmethod
    def _t(a: np.ndarray, like: torch.Tensor) -> torch.Tensor:
        return torch.as_tensor(a, dtype=like.dtype, device=like.device)

    def to_json(self) -> dict[str, list[float]]:
        """JSON form."""
        return {"min": self.min.tolist(), "max": self.max.tolist(), "mean": self.mean.tolist()}

    @classmethod
    def from_json(cls, data: dict[str, Any]) -> MinMax:
        """Inverse of :meth:`to_json`."""
        return cls(*(np.asarray(data[k], dtype=np.float64).reshape(-1) for k in ("min", "max", "mean")))

    @classmethod
    def from_stats(cls, stats: dict[str, Any], name: str) -> MinMax:
        """From a LeRobot ``meta/stats.json`` entry (``{"min", "max", "mean", ...}``).

        Raises:
            ValueError: a key is missing or holds non-finite values; the message names the feature.
        """
        try:
            mm = cls(*(np.asarray(stats[k], dtype=np.float64).reshape(-1) for k in ("min", "max", "mean")))
        except KeyError as exc:
            raise ValueError(f"stats of {name!r} lack {exc.args[0]!r}") from None
        if not (mm.min.shape == mm.max.shape == mm.mean.shape):
            raise ValueError(f"stats of {name!r} have mismatched shapes")
        if not all(np.isfinite(a).all() for a in (mm.min, mm.max, mm.mean)):
            raise ValueError(f"stats of {name!r} hold non-finite values")
        return mm


def pad_last(x: torch.Tensor, size: int, what: str) -> torch.Tensor:
    """Zero-pad the last axis of ``x`` to ``size``.

    Raises:
        ValueError: ``x`` is wider than ``size`` (never truncated silently).
    """
    d = x.shape[-1]
    if d > size:
        raise ValueError(f"{what} has {d} dimensions, more than the head's maximum of {size}")
    if d == size:
        return x
    return torch.nn.functional.pad(x, (0, size - d))
