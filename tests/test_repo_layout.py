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


def _plugin_packages() -> dict[Path, set[str]]:
    """Plugin folder -> the top-level packages it ships (folders with an __init__.py)."""
    return {p.parent: {d.name for d in p.parent.iterdir() if (d / "__init__.py").is_file()}
            for p in ROOT.glob("plugins/*/pyproject.toml")}


def test_no_plugin_imports_another_plugin():
    # a plugin is its own distribution: it reaches others only through the registry, never by import
    import ast

    packages = _plugin_packages()
    assert len(packages) >= 5
    offences = []
    for folder in packages:
        others = set().union(*(p for f, p in packages.items() if f != folder))
        for py in folder.rglob("*.py"):
            for node in ast.walk(ast.parse(py.read_text(), str(py))):
                names = [a.name for a in node.names] if isinstance(node, ast.Import) else \
                    [node.module or ""] if isinstance(node, ast.ImportFrom) and node.level == 0 else []
                offences += [f"{py.relative_to(ROOT)}: {n}" for n in names if n.split(".")[0] in others]
    assert offences == []
