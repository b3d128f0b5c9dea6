"""The machinery under every check: :class:`CheckFailure`, the ``@check`` decorator and its catalogue.

A check is a plain function ``check_<rule>(component) -> None`` that raises :class:`CheckFailure` when the
component breaks the rule. The :func:`check` decorator files it in :data:`CATALOGUE` under a component kind
(``"*"`` for every kind) and an optional capability, and makes every failure name the check and the
component. Any other exception the component raises inside a check becomes a :class:`CheckFailure` too,
chained to the original, so a crash is reported the same way as a broken rule.
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

Check = Callable[[Any], None]
"""A check function: takes a component, returns None or raises :class:`CheckFailure`."""


class CheckFailure(AssertionError):
    """A component broke a contract rule.

    Attributes:
        check: Name of the (first) failing check, e.g. ``"check_ee_inverse_round_trip"``.
        component: Label of the component, e.g. ``"Dex3Mapper(dex3)"``.
        detail: What was wrong, in words.
        failures: ``(check name, detail)`` for every failing check (several when raised by
            :func:`~trajbooster.testing.check_component`).
    """

    def __init__(self, check: str, component: str, detail: str,
                 failures: list[tuple[str, str]] | None = None):
        self.check = check
        self.component = component
        self.detail = detail
        self.failures = failures if failures is not None else [(check, detail)]
        if len(self.failures) == 1:
            text = f"{check} failed for {component}: {detail}"
        else:
            lines = "\n".join(f"  {name}: {msg}" for name, msg in self.failures)
            text = f"{len(self.failures)} checks failed for {component}:\n{lines}"
        super().__init__(text)


class _Rule(AssertionError):
    """Raised by :func:`fail` inside a check; the decorator turns it into a :class:`CheckFailure`."""


def fail(detail: str) -> None:
    """Stop the running check with ``detail`` as the reason."""
    raise _Rule(detail)


def ensure(condition: Any, detail: str) -> None:
    """:func:`fail` with ``detail`` unless ``condition`` is true."""
    if not condition:
        raise _Rule(detail)


def component_label(component: Any) -> str:
    """``ClassName(type)`` from the component's config, or the class name when it has no usable config."""
    name = type(component).__name__
    cfg_type = getattr(getattr(component, "config", None), "type", None)
    return f"{name}({cfg_type})" if isinstance(cfg_type, str) and cfg_type else name


@dataclass(frozen=True)
class CheckSpec:
    """A catalogued check.

    Attributes:
        func: The check (already wrapped by :func:`check`).
        kind: Component kind it applies to, ``"*"`` for all.
        requires: Capability the component must declare, or None.
    """

    func: Check
    kind: str
    requires: str | None

    @property
    def name(self) -> str:
        """The check's function name."""
        return self.func.__name__


CATALOGUE: list[CheckSpec] = []
"""Every check in definition order (common checks first, then per kind)."""


def check(kind: str = "*", requires: str | None = None) -> Callable[[Check], Check]:
    """Decorator that catalogues a check and makes its failures name the check and the component.

    Args:
        kind: Component kind (``"source"``, ``"ee_mapper"``, ...) or ``"*"`` for every component.
        requires: A capability (``"video"``, ``"fittable"``, ``"batched"``, ``"trainable"``) the component
            must declare for the check to apply.
    """

    def register(func: Check) -> Check:
        @functools.wraps(func)
        def run(component: Any) -> None:
            label = component_label(component)
            try:
                func(component)
            except CheckFailure:
                raise
            except _Rule as exc:
                raise CheckFailure(func.__name__, label, str(exc)) from None
            except Exception as exc:  # the component crashed inside the check
                detail = f"raised {type(exc).__name__}: {exc}"
                raise CheckFailure(func.__name__, label, detail) from exc

        CATALOGUE.append(CheckSpec(run, kind, requires))
        return run

    return register


# Small shared assertions --------------------------------------------------------------------------------

def max_abs_diff(a: np.ndarray, b: np.ndarray) -> float:
    """Largest absolute element difference (inf when shapes differ)."""
    a, b = np.asarray(a), np.asarray(b)
    if a.shape != b.shape:
        return float("inf")
    if a.size == 0:
        return 0.0
    return float(np.max(np.abs(a.astype(np.float64) - b.astype(np.float64))))


def ensure_identical(a: np.ndarray, b: np.ndarray, what: str) -> None:
    """Fail unless ``a`` and ``b`` have the same shape and equal elements (NaN equal to NaN)."""
    a, b = np.asarray(a), np.asarray(b)
    if a.shape != b.shape:
        fail(f"{what}: shapes differ, {a.shape} vs {b.shape}")
    if not np.array_equal(a, b, equal_nan=a.dtype.kind == "f" and b.dtype.kind == "f"):
        fail(f"{what}: not identical (max abs difference {max_abs_diff(a, b):.3g})")


def ensure_close(a: np.ndarray, b: np.ndarray, what: str, atol: float, rtol: float = 0.0) -> None:
    """Fail unless ``a`` and ``b`` have the same shape and agree within ``atol + rtol * |b|``."""
    a, b = np.asarray(a), np.asarray(b)
    if a.shape != b.shape:
        fail(f"{what}: shapes differ, {a.shape} vs {b.shape}")
    if not np.allclose(a, b, atol=atol, rtol=rtol):
        fail(f"{what}: differ by up to {max_abs_diff(a, b):.3g} (tolerance {atol:g})")
