"""Run-config parsing: discriminated components, full error paths, safe YAML."""

from __future__ import annotations

from typing import Literal

import pytest
from pydantic import Field

from trajbooster.core import ComponentConfig, ConfigError, component, hookimpl
from trajbooster.core.config import load_run_config, parse_run_config
from trajbooster.core.registry import Registry

from .test_registry import LinearHands


class WorkerBase:
    pass


class Pd(WorkerBase):
    def __init__(self, cfg):
        self.config = cfg


class PdCfg(ComponentConfig):
    type: Literal["pd"] = "pd"
    kp: float = 1.0


class LinCfg(ComponentConfig):
    type: Literal["lin"] = "lin"
    worker: component("toy.worker") = Field(default_factory=lambda: {"type": "pd"}, validate_default=True)


class Plugin:
    @hookimpl
    def trajbooster_register(self, registry: Registry):
        registry.add_kind("toy.worker", WorkerBase)
        registry.add("toy.worker", "pd", Pd, PdCfg)
        registry.add_ee_mapper("lin", LinearHands, LinCfg)


@pytest.fixture()
def reg():
    """A registry holding only the core kinds and this module's plugin (installed plugins excluded)."""
    from trajbooster.core.interfaces import INTERFACES

    registry = Registry()
    for kind, base in INTERFACES.items():
        registry.add_kind(kind, base)
    Plugin().trajbooster_register(registry)
    return registry


def base(**over):
    d = {"source": {"type": "lin"}, "workspace_mapper": {"type": "lin"}, "ee_mapper": {"type": "lin"},
         "retarget": {"type": "lin"}}
    d.update(over)
    return d


def paths(exc):
    return [p for p, _ in exc.value.problems]


def test_unknown_type_lists_known(reg):
    with pytest.raises(ConfigError) as exc:
        parse_run_config(base(ee_mapper={"type": "linear"}), reg)
    msgs = dict(exc.value.problems)
    assert "known: lin" in msgs["ee_mapper"]
    assert "(none installed)" in msgs["source"]


def test_nested_extra_key_has_full_path(reg):
    with pytest.raises(ConfigError) as exc:
        parse_run_config(base(ee_mapper={"type": "lin", "worker": {"type": "pd", "kpp": 2}}), reg)
    assert "ee_mapper.worker.kpp" in paths(exc)


def test_wrong_value_type_has_full_path(reg):
    with pytest.raises(ConfigError) as exc:
        parse_run_config(base(ee_mapper={"type": "lin", "worker": {"type": "pd", "kp": "soft"}},
                              export={"shard_size": 0}), reg)
    assert {"ee_mapper.worker.kp", "export.shard_size"} <= set(paths(exc))


def test_nested_default_is_resolved_and_dumped(reg):
    cfg = reg.parse_config("ee_mapper", {"type": "lin"})
    assert isinstance(cfg.worker, PdCfg) and cfg.worker.kp == 1.0
    assert cfg.model_dump() == {"type": "lin", "worker": {"type": "pd", "kp": 1.0}}


def test_missing_type_lists_known(reg):
    with pytest.raises(ConfigError) as exc:
        parse_run_config(base(ee_mapper={"worker": {"type": "pd"}}), reg)
    assert "missing 'type'; known ee_mapper types: lin" in dict(exc.value.problems)["ee_mapper"]


def test_yaml_is_loaded_safely(tmp_path, reg):
    p = tmp_path / "c.yaml"
    p.write_text("source: !!python/object/apply:os.system ['echo pwned']\n")
    with pytest.raises(ConfigError, match="not valid YAML"):
        load_run_config(p, reg)


def test_missing_file_named(tmp_path, reg):
    with pytest.raises(ConfigError, match="c.yaml"):
        load_run_config(tmp_path / "c.yaml", reg)
