"""Kinds and components registered in any order across plugins (a plugin may extend another's kind)."""

from __future__ import annotations

import types
from typing import ClassVar, Literal

import pytest

from trajbooster.core.config import ComponentConfig
from trajbooster.core.errors import RegistryError
from trajbooster.core.hookspecs import hookimpl
from trajbooster.core.interfaces import Component
from trajbooster.core.plugins import load_plugins


class Filter(Component):
    """Base of the toy kind ``toy.filter``: ``apply(x) -> y``."""

    kind: ClassVar[str] = "toy.filter"

    def apply(self, x: float) -> float:
        raise NotImplementedError


class IdentityConfig(ComponentConfig):
    type: Literal["identity"] = "identity"


class Identity(Filter):
    def apply(self, x: float) -> float:
        return x


class ScaleConfig(ComponentConfig):
    type: Literal["scale"] = "scale"
    factor: float = 2.0


class Scale(Filter):
    def apply(self, x: float) -> float:
        return self.config.factor * x


def _declarer(name: str) -> types.ModuleType:
    """A plugin module that declares ``toy.filter`` and adds ``identity`` to it."""
    mod = types.ModuleType(name)

    @hookimpl
    def trajbooster_register(registry):
        registry.add_kind("toy.filter", Filter, "toy filters")
        registry.add("toy.filter", "identity", Identity, IdentityConfig)

    mod.trajbooster_register = trajbooster_register
    return mod


def _adder(name: str, kind: str = "toy.filter") -> types.ModuleType:
    """A plugin module that only adds ``scale`` to a kind another plugin declares."""
    mod = types.ModuleType(name)

    @hookimpl
    def trajbooster_register(registry):
        registry.add(kind, "scale", Scale, ScaleConfig)

    mod.trajbooster_register = trajbooster_register
    return mod


# the loader registers plugins sorted by name: "aaa_*" goes before "zzz_*"
@pytest.mark.parametrize("first", ["declarer", "adder"])
def test_kind_extended_by_another_plugin_in_both_orders(first):
    names = ("aaa_toy_decl", "zzz_toy_add") if first == "declarer" else ("zzz_toy_decl", "aaa_toy_add")
    decl, add = _declarer(names[0]), _adder(names[1])
    reg = load_plugins(extra=[decl, add]).registry
    assert reg.names("toy.filter") == ["identity", "scale"]
    assert reg.create("toy.filter", {"type": "scale", "factor": 3.0}).apply(2.0) == 6.0
    assert reg.get("toy.filter", "scale").distribution == names[1]
    assert reg.kind("toy.filter").distribution == names[0]
    assert reg.pending() == []


def test_adding_to_a_worker_kind_before_the_g1_plugin_registers():
    """A third-party worker whose plugin sorts before ``unitree_g1`` (the issue's case)."""
    from trajbooster_g1.workers.model_based import ModelBasedConfig, ModelBasedWorker

    class MyWorkerConfig(ModelBasedConfig):
        type: Literal["my_worker"] = "my_worker"

    class MyWorker(ModelBasedWorker):
        pass

    mod = types.ModuleType("aaa_my_worker")

    @hookimpl
    def trajbooster_register(registry):
        registry.add("g1.worker", "my_worker", MyWorker, MyWorkerConfig)

    mod.trajbooster_register = trajbooster_register
    reg = load_plugins(extra=[mod]).registry
    assert reg.get("g1.worker", "my_worker").distribution == "aaa_my_worker"
    assert "model_based" in reg.names("g1.worker")


def test_kind_never_declared_is_reported_with_its_distribution():
    with pytest.raises(RegistryError, match=r"aaa_lost: toy.nothing 'scale' was added to kind 'toy.nothing', "
                                            r"which no installed plugin declares"):
        load_plugins(extra=[_adder("aaa_lost", kind="toy.nothing")])


def test_waiting_component_is_still_checked_against_the_base():
    class NotAFilter(Component):
        pass

    mod = types.ModuleType("aaa_bad_add")

    @hookimpl
    def trajbooster_register(registry):
        registry.add("toy.filter", "scale", NotAFilter, ScaleConfig)

    mod.trajbooster_register = trajbooster_register
    with pytest.raises(RegistryError, match=r"aaa_bad_add: .* does not implement Filter"):
        load_plugins(extra=[mod, _declarer("zzz_toy_decl")])
