"""Repository conventions that keep one `pytest` run over core and all plugins working."""

from __future__ import annotations

from collections import Counter
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_test_module_names_are_unique():
    # pytest's default import mode needs unique basenames across the plugin test folders.
    names = Counter(p.name for p in [*ROOT.glob("tests/**/test_*.py"), *ROOT.glob("plugins/*/tests/**/test_*.py")])
    assert [n for n, c in names.items() if c > 1] == []


def test_every_plugin_is_a_distribution_with_an_entry_point():
    for pyproject in ROOT.glob("plugins/*/pyproject.toml"):
        text = pyproject.read_text()
        assert "[project.entry-points.trajbooster]" in text, pyproject
