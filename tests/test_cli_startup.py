"""Lazy plugins: ``--help``, ``plugins`` and ``validate`` never import torch; implementations load when built."""

from __future__ import annotations

import subprocess
import sys
import textwrap
from pathlib import Path
from typing import Literal

import pytest

from trajbooster.core import ComponentConfig, EndEffectorMapper, JointTrajectory, RegistryError
from trajbooster.core.registry import Registry

ROOT = Path(__file__).resolve().parents[1]
HEAVY = ("torch", "torchvision", "lerobot")

_PROBE = textwrap.dedent("""
    import sys
    from click.testing import CliRunner
    from trajbooster.core.cli import build_cli

    HEAVY = {heavy!r}
    for args in (["--help"], ["plugins"], ["validate", {config!r}]):
        res = CliRunner().invoke(build_cli(), args, catch_exceptions=False)
        assert res.exit_code == 0, (args, res.output)
        print(" ".join(args[:1]), "->", ",".join(m for m in HEAVY if m in sys.modules) or "-")
""")


def test_help_plugins_and_validate_import_no_torch():
    """One fresh interpreter runs the three commands in turn, reading ``sys.modules`` after each."""
    code = _PROBE.format(heavy=HEAVY, config=str(ROOT / "configs" / "default.yaml"))
    proc = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert proc.stdout.split("\n")[-4:-1] == ["--help -> -", "plugins -> -", "validate -> -"], proc.stdout


# --- the registry's lazy references ----------------------------------------------------------------------------
class LinCfg(ComponentConfig):
    type: Literal["lin"] = "lin"


@pytest.fixture
def lazy_module(tmp_path, monkeypatch):
    """A module on sys.path, not imported yet, holding an implementation, a checks class and a non-mapper."""
    (tmp_path / "tb_lazy_impl.py").write_text(textwrap.dedent('''
        """A module the registry must not import before a component is built."""
        import numpy as np
        from trajbooster.core import EndEffectorMapper, JointTrajectory

        class LinChecks(EndEffectorMapper):
            """Checks of lin."""

            @classmethod
            def check_config(cls, config):
                return [("type", "checked without building")]

        class Lin(LinChecks):
            """Closure times one radian on one joint per hand.

            More text.
            """

            @property
            def joint_names(self):
                return ("l", "r")

            def map(self, closure):
                return JointTrajectory(self.joint_names, np.asarray(closure, float))

            def inverse(self, joints):
                return joints.select(self.joint_names)

        class NotAMapper:
            """Nothing."""
    '''))
    monkeypatch.syspath_prepend(str(tmp_path))
    yield "tb_lazy_impl"
    sys.modules.pop("tb_lazy_impl", None)


def _registry() -> Registry:
    reg = Registry()._bound("tb-lazy", "1.2")
    reg.add_kind("ee_mapper", EndEffectorMapper)
    return reg


def test_reference_is_imported_only_when_built(lazy_module):
    reg = _registry()
    entry = reg.add("ee_mapper", "lin", f"{lazy_module}:Lin", LinCfg)
    assert entry.summary == "Closure times one radian on one joint per hand."  # read from the source
    assert entry.class_path == f"{lazy_module}.Lin"
    assert reg.parse_config("ee_mapper", {"type": "lin"}) == LinCfg()
    assert lazy_module not in sys.modules and not entry.loaded
    comp = reg.create("ee_mapper", {"type": "lin"})
    assert lazy_module in sys.modules and entry.loaded
    assert type(comp).__name__ == "Lin"
    np_out = comp.map([[0.5, 1.0]])
    assert isinstance(np_out, JointTrajectory) and np_out.names == ("l", "r")


def test_checks_class_answers_without_importing_the_implementation(lazy_module, tmp_path):
    (tmp_path / "tb_lazy_checks.py").write_text(
        "from trajbooster.core import EndEffectorMapper\n\n"
        "class Checks(EndEffectorMapper):\n"
        "    @classmethod\n"
        "    def check_config(cls, config):\n"
        "        return [('x', 'light')]\n")
    reg = _registry()
    entry = reg.add("ee_mapper", "lin", f"{lazy_module}:Lin", LinCfg, checks="tb_lazy_checks:Checks")
    try:
        assert entry.checks.check_config(LinCfg()) == [("x", "light")]
        assert lazy_module not in sys.modules
        # the implementation must subclass its checks class: Lin does not subclass tb_lazy_checks.Checks
        with pytest.raises(RegistryError, match=r"tb-lazy: Lin registered as ee_mapper 'lin' does not subclass "
                                                r"its checks class Checks"):
            _ = entry.cls
    finally:
        sys.modules.pop("tb_lazy_checks", None)


def test_bad_reference_fails_when_built_naming_the_distribution(lazy_module):
    reg = _registry()
    entry = reg.add("ee_mapper", "lin", f"{lazy_module}:NotAMapper", LinCfg)
    with pytest.raises(RegistryError, match=r"tb-lazy: .*NotAMapper.* registered as ee_mapper 'lin' does not "
                                            r"implement EndEffectorMapper"):
        _ = entry.cls
    reg.add("ee_mapper", "lin2", "tb_no_such_module:X", _cfg("lin2"))
    with pytest.raises(RegistryError, match=r"tb-lazy: ee_mapper 'lin2' 'tb_no_such_module:X' cannot be imported"):
        reg.create("ee_mapper", {"type": "lin2"})
    with pytest.raises(RegistryError, match=r"must be a class or 'module:Class'"):
        reg.add("ee_mapper", "lin3", "no_colon_here", _cfg("lin3"))


def _cfg(name: str) -> type[ComponentConfig]:
    return type(f"Cfg_{name}", (ComponentConfig,), {"__annotations__": {"type": Literal[name]}, "type": name})


def test_kind_base_by_reference(lazy_module):
    reg = Registry()._bound("tb-lazy", "1.2")
    reg.add_kind("tb.mapper", f"{lazy_module}:LinChecks", "mappers by reference")
    entry = reg.add("tb.mapper", "lin", f"{lazy_module}:Lin", LinCfg)
    assert lazy_module not in sys.modules
    assert entry.cls.__name__ == "Lin" and reg.kind("tb.mapper").base.__name__ == "LinChecks"
    reg.add_kind("tb.mapper", f"{lazy_module}:LinChecks")  # the same base again: fine
    with pytest.raises(RegistryError, match="already declared"):
        reg.add_kind("tb.mapper", EndEffectorMapper)


def test_installed_plugins_register_without_importing_their_implementations():
    """In this process torch may already be loaded by other tests; the entries themselves must be unloaded."""
    from trajbooster.core.plugins import load_plugins

    reg = load_plugins().registry
    lazy = {(e.kind, e.name) for e in reg.entries() if not e.loaded}
    assert {("policy", "gr00t_flow"), ("gr00t.backbone", "small"), ("g1.manager", "learned"),
            ("source", "agibot"), ("retarget", "g1_hierarchical")} <= lazy
    assert reg.get("policy", "gr00t_flow").checks.__name__ == "Gr00tFlowChecks"
    assert reg.get("policy", "gr00t_flow").cls.__name__ == "Gr00tFlowPolicy"
