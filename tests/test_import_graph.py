"""No import circle inside ``trajbooster/core`` or inside any plugin package.

The graph is built from the source with :mod:`ast` (nothing is imported): an edge ``a -> b`` for every
``import b`` / ``from b import x`` / ``from . import x`` in module ``a``, at module level, inside a function or under
``if TYPE_CHECKING:`` (type checkers and documentation tools follow those). ``from pkg import name`` counts as an edge to
``pkg.name`` when that is a module, else to ``pkg``. Circles are the graph's strongly connected components
with more than one module; a package's implicit import of its ``__init__`` is not an edge.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = {
    "trajbooster.core": ROOT / "trajbooster" / "core",
    "trajbooster_agibot": ROOT / "plugins" / "agibot_source" / "trajbooster_agibot",
    "trajbooster_g1": ROOT / "plugins" / "unitree_g1_target" / "trajbooster_g1",
    "trajbooster_gr00t": ROOT / "plugins" / "gr00t_policy" / "trajbooster_gr00t",
    "trajbooster_lerobot": ROOT / "plugins" / "lerobot_source" / "trajbooster_lerobot",
    "trajbooster_urdf_arms": ROOT / "plugins" / "urdf_arms_target" / "trajbooster_urdf_arms",
}


def modules(package: str, folder: Path) -> dict[str, Path]:
    """Dotted module name -> file for every ``.py`` below ``folder`` (tests excluded)."""
    out = {}
    for path in sorted(folder.rglob("*.py")):
        rel = path.relative_to(folder).with_suffix("")
        if "tests" in rel.parts:
            continue
        parts = [p for p in rel.parts if p != "__init__"]
        out[".".join([package, *parts])] = path
    return out


def imported_names(tree: ast.AST, module: str, is_package: bool) -> list[str]:
    """Absolute names each import statement of ``module`` refers to (``from x import y`` gives ``x.y``)."""
    found: list[str] = []

    def visit(node: ast.AST) -> None:
        if isinstance(node, ast.Import):
            found.extend(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = module.split(".") if is_package else module.split(".")[:-1]
                base = base[: len(base) - (node.level - 1)]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            found.extend(f"{target}.{a.name}" for a in node.names)  # falls back to target when not a module
        for child in ast.iter_child_nodes(node):
            visit(child)

    visit(tree)
    return found


def import_graph(mods: dict[str, Path]) -> dict[str, set[str]]:
    """``module -> modules of the same set it imports``."""
    graph: dict[str, set[str]] = {}
    for name, path in mods.items():
        tree = ast.parse(path.read_text(), str(path))
        edges = set()
        for target in imported_names(tree, name, path.name == "__init__.py"):
            # "from pkg import name": the submodule when it is one, else the package
            while target and target not in mods:
                target = target.rpartition(".")[0]
            if target and target != name:
                edges.add(target)
        graph[name] = edges
    return graph


def circles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components with more than one node (Tarjan), each sorted."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    out: list[list[str]] = []
    counter = [0]

    def strong(v: str) -> None:  # recursion depth is bounded by the module count (a few hundred)
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph[v]):
            if w not in index:
                strong(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            strong(v)
    return out


def test_checker_finds_a_planted_circle(tmp_path):
    """The checker itself: a three-module circle through a function-level relative import is found, and a
    TYPE_CHECKING import is an edge."""
    pkg = tmp_path / "pkg"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("")
    (pkg / "a.py").write_text("from pkg.b import x\n")
    (pkg / "b.py").write_text("def f():\n    from . import c\n")
    (pkg / "c.py").write_text("import pkg.a\n")
    (pkg / "d.py").write_text("from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    from pkg import a\n")
    (pkg / "e.py").write_text("from pkg import d\n")
    (pkg / "f.py").write_text("from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    from pkg.g import G\n")
    (pkg / "g.py").write_text("from pkg import f\n")
    graph = import_graph(modules("pkg", pkg))
    assert circles(graph) == [["pkg.a", "pkg.b", "pkg.c"], ["pkg.f", "pkg.g"]]
    assert graph["pkg.d"] == {"pkg.a"} and graph["pkg.e"] == {"pkg.d"}


@pytest.mark.parametrize("package", sorted(PACKAGES))
def test_no_import_circle(package):
    found = circles(import_graph(modules(package, PACKAGES[package])))
    assert not found, f"import circles in {package}: " + "; ".join(" <-> ".join(c) for c in found)
