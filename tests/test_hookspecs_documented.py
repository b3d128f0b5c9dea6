"""Every hook in the plugin contract is documented for plugin authors and exercised by a test."""

from __future__ import annotations

import inspect
from pathlib import Path

from trajbooster.core import hookspecs

ROOT = Path(__file__).resolve().parents[1]


def hook_names() -> list[str]:
    return [n for n, f in inspect.getmembers(hookspecs, inspect.isfunction) if n.startswith("trajbooster_")]


def test_there_are_hooks():
    assert hook_names() == ["trajbooster_cli", "trajbooster_register"]


def test_every_hook_has_a_docstring_and_a_docs_entry():
    docs = (ROOT / "docs" / "writing_plugins.md").read_text()
    for name in hook_names():
        assert (getattr(hookspecs, name).__doc__ or "").strip(), f"{name} has no docstring"
        assert name in docs, f"{name} is not documented in docs/writing_plugins.md"


def test_every_hook_is_called_by_some_test():
    tests = "".join(p.read_text() for p in ROOT.glob("tests/**/*.py") if p.name != Path(__file__).name)
    for name in hook_names():
        assert name in tests, f"no test exercises {name}"
