"""Reference components that pass the contract kit, and broken ones that each break one rule.

Every module exposes ``REFERENCE`` (a zero-argument factory of a correct component) and ``BROKEN``, a list
of :class:`Broken` entries: a factory whose component has exactly one defect, and the check that must
catch it. ``tests/test_kit_*.py`` run the kit on all of them.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any


@dataclass(frozen=True)
class Broken:
    """A deliberately broken component.

    Attributes:
        check: Name of the check that must fail (and be the only one to fail).
        defect: The defect, in words (used as the test id).
        make: Zero-argument factory of the broken component.
    """

    check: str
    defect: str
    make: Callable[[], Any]
