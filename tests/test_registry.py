"""Registry and plugin loading."""

from __future__ import annotations

from typing import Literal

import numpy as np
import pytest

from trajbooster.core import (
    ComponentConfig,
    EndEffectorMapper,
    JointTrajectory,
    RegistryError,
    SourceDataset,
    hookimpl,
)
from trajbooster.core.plugins import load_plugins


class GoodCfg(ComponentConfig):
    type: Literal["lin"] = "lin"


class LinearHands(EndEffectorMapper):
    """Closure times one radian on one joint per hand."""

    @property
    def joint_names(self):
        return ("l", "r")

    def map(self, closure):
        return JointTrajectory(self.joint_names, np.asarray(closure, float))

    def inverse(self, joints):
        return joints.select(self.joint_names)


class Plugin:
    @hookimpl
    def trajbooster_register(self, registry):
        registry.add_ee_mapper("lin", LinearHands, GoodCfg)


def test_extra_plugin_registers_and_creates():
    reg = load_plugins(extra=[Plugin()]).registry
    entry = reg.get("ee_mapper", "lin")
    assert entry.cls is LinearHands
    comp = reg.create("ee_mapper", {"type": "lin"})
    assert isinstance(comp, LinearHands) and comp.config.type == "lin"


def test_duplicate_name_is_refused_with_distribution():
    with pytest.raises(RegistryError, match="already registered"):
        load_plugins(extra=[Plugin(), Plugin()])


def test_wrong_base_and_abstract_class_refused():
    from trajbooster.core.registry import Registry

    reg = Registry()
    reg.add_kind("source", SourceDataset)
    with pytest.raises(RegistryError, match="does not implement SourceDataset"):
        reg.add("source", "lin", LinearHands, GoodCfg)

    class Half(SourceDataset):
        def episode_ids(self):
            return []

    class HalfCfg(ComponentConfig):
        type: Literal["half"] = "half"

    with pytest.raises(RegistryError, match="leaves abstract: load"):
        reg.add("source", "half", Half, HalfCfg)


def test_config_type_must_match_name():
    from trajbooster.core.registry import Registry

    reg = Registry()
    reg.add_kind("ee_mapper", EndEffectorMapper)
    with pytest.raises(RegistryError, match="must be Literal"):
        reg.add("ee_mapper", "other", LinearHands, GoodCfg)


def test_unknown_kind_and_name_list_known():
    reg = load_plugins(extra=[Plugin()]).registry
    with pytest.raises(RegistryError, match="known kinds"):
        reg.get("nope", "x")
    with pytest.raises(RegistryError, match="known: .*lin"):
        reg.get("ee_mapper", "linn")


def test_block_env_blocks_entry_point(monkeypatch):
    monkeypatch.setenv("TRAJBOOSTER_BLOCK_PLUGINS", "npz_source, unitree_g1")
    loaded = load_plugins()
    assert loaded.blocked == ("npz_source", "unitree_g1")
    assert not any(e.distribution == "trajbooster-unitree-g1" for e in loaded.registry.entries())


def test_trace_env_traces_hook_calls(monkeypatch, capsys):
    monkeypatch.setenv("TRAJBOOSTER_TRACE_HOOKS", "1")
    load_plugins(extra=[Plugin()])
    assert "trajbooster_register" in capsys.readouterr().err
