"""Checks every component must pass, whatever its kind."""

from __future__ import annotations

import json

from trajbooster.core.config import ComponentConfig
from trajbooster.core.interfaces import INTERFACES
from trajbooster.testing.base import check, ensure, fail


@check()
def check_kind(component) -> None:
    """``kind`` is a non-empty string, and the kind of the core interface the component implements."""
    kind = getattr(component, "kind", None)
    ensure(isinstance(kind, str) and kind, f"kind is {kind!r}, expected a non-empty string")
    for name, base in INTERFACES.items():
        if isinstance(component, base):
            ensure(kind == name, f"kind is {kind!r} but the component implements {base.__name__} "
                                 f"(kind {name!r})")


@check()
def check_config_type(component) -> None:
    """``config`` is a :class:`ComponentConfig` whose ``type`` is a non-empty string."""
    cfg = getattr(component, "config", None)
    ensure(isinstance(cfg, ComponentConfig),
           f"config is a {type(cfg).__name__}, expected a trajbooster ComponentConfig (pydantic) instance")
    ensure(isinstance(cfg.type, str) and cfg.type, f"config.type is {cfg.type!r}, expected the registered name")


@check()
def check_config_round_trip(component) -> None:
    """The config survives a JSON/YAML round trip unchanged (a run is one YAML file)."""
    cfg = getattr(component, "config", None)
    if not isinstance(cfg, ComponentConfig):
        return  # check_config_type's finding
    try:
        text = json.dumps(cfg.model_dump(mode="json"))
    except (TypeError, ValueError) as exc:
        fail(f"config does not serialise to JSON/YAML: {exc}")
    again = type(cfg).model_validate(json.loads(text))
    ensure(again == cfg, f"config changes in a round trip: {cfg!r} -> {again!r}")


@check()
def check_check_config(component) -> None:
    """``check_config(config)`` returns a list of ``(field path, message)`` string pairs."""
    out = component.check_config(component.config)
    ensure(isinstance(out, list), f"check_config returned {type(out).__name__}, expected a list")
    for item in out:
        ensure(isinstance(item, tuple) and len(item) == 2 and all(isinstance(s, str) for s in item),
               f"check_config item {item!r} is not a (field path, message) pair of strings")
