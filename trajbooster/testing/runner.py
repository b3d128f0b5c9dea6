"""Running the catalogue on a component: :func:`iter_checks`, :func:`check_component`,
:func:`parametrize_with_checks`.

Components are given as instances or as zero-argument factories. A factory is called once to learn the
component's kind and capabilities, and again for each further check, so every check of a stateful
component (a fitted mapper, a trained policy) starts from a fresh instance.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Iterator
from typing import Any

# Importing the check modules fills the catalogue, common checks first.
from trajbooster.testing import (  # noqa: F401
    checks_common,
    checks_ee,
    checks_kinematics,
    checks_policy,
    checks_retarget,
    checks_semantic_hands,
    checks_semantic_values,
    checks_source,
    checks_task_suite,
    checks_workspace,
)
from trajbooster.testing.base import CATALOGUE, Check, CheckFailure, CheckSpec, component_label


def component_kind(component: Any) -> str | None:
    """The kind of the core interface ``component`` implements, else its ``kind`` attribute."""
    from trajbooster.core.interfaces import INTERFACES

    for name, base in INTERFACES.items():
        if isinstance(component, base):
            return name
    return getattr(component, "kind", None)


def _applies(spec: CheckSpec, component: Any) -> bool:
    if spec.kind != "*" and spec.kind != component_kind(component):
        return False
    return spec.requires is None or spec.requires in getattr(component, "capabilities", frozenset())


def ordered_catalogue() -> list[CheckSpec]:
    """The catalogue with common checks first, then by core interface (source, mapper, ... order), the
    structural checks of a kind before its semantic ones (``checks_semantic_*`` modules)."""
    from trajbooster.core.interfaces import INTERFACES

    order = {kind: i + 1 for i, kind in enumerate(INTERFACES)}
    return sorted(CATALOGUE, key=lambda s: (order.get(s.kind, 0), ".checks_semantic_" in s.func.__module__))


def iter_checks(component: Any) -> Iterator[Check]:
    """Yield the checks that apply to ``component``: the common ones, then those of its kind (the core
    interface it implements, else ``component.kind``) whose required capability (if any) is in ``component.capabilities``."""
    for spec in ordered_catalogue():
        if _applies(spec, component):
            yield spec.func


def _is_factory(obj: Any) -> bool:
    """A factory is a callable that is not itself a component (classes count as factories)."""
    from trajbooster.core.interfaces import Component

    return callable(obj) and not isinstance(obj, Component) and (isinstance(obj, type) or not hasattr(obj, "kind"))


def _instances(item: Any) -> tuple[Any, Callable[[], Any]]:
    """The first instance of ``item`` and a callable giving the instance for each further check."""
    if not _is_factory(item):
        return item, lambda: item
    first = item()
    return first, item


def check_component(component: Any) -> None:
    """Run every applicable check on ``component`` (an instance or a zero-argument factory).

    Raises:
        CheckFailure: naming the component and every failing check with its reason.
    """
    first, make = _instances(component)
    label = component_label(first)
    failures: list[tuple[str, str]] = []
    for i, chk in enumerate(iter_checks(first)):
        try:
            chk(first if i == 0 else make())
        except CheckFailure as exc:
            failures.append((chk.__name__, exc.detail))
    if failures:
        raise CheckFailure(failures[0][0], label, failures[0][1], failures)


def check_params(components: Iterable[Any]) -> list[tuple[Any, Check, str]]:
    """``(component instance, check, test id)`` for every applicable check of every component."""
    out = []
    for item in components:
        first, make = _instances(item)
        label = component_label(first)
        for i, chk in enumerate(iter_checks(first)):
            out.append((first if i == 0 else make(), chk, f"{label}-{chk.__name__}"))
    return out


def parametrize_with_checks(components: Iterable[Any]):
    """A ``pytest.mark.parametrize("component, check", ...)`` over every applicable check.

    Args:
        components: Component instances or zero-argument factories (a fresh instance per check).

    Example::

        @parametrize_with_checks([lambda: Dex3Mapper(Dex3Config())])
        def test_contract(component, check):
            check(component)

    Test ids read ``Dex3Mapper(dex3)-check_ee_inverse_round_trip``.
    """
    import pytest

    params = check_params(components)
    return pytest.mark.parametrize("component, check", [(c, k) for c, k, _ in params],
                                   ids=[i for _, _, i in params])
