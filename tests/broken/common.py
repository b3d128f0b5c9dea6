"""Components that break the rules every kind shares (built on the reference hand mapper)."""

from __future__ import annotations

from typing import Literal

import numpy as np
from pydantic import ConfigDict

from . import Broken
from .hands import LinearHand, LinearHandConfig


class NoKind(LinearHand):
    kind = ""


class WrongKind(LinearHand):
    kind = "source"


class DictConfig(LinearHand):
    """Holds a plain dict as its config (the checks that need no config still run)."""

    def __init__(self, config):
        super().__init__(LinearHandConfig())
        self.config = dict(config)

    def _closed(self):
        return LinearHand(LinearHandConfig())._closed()


class EmptyTypeConfig(LinearHandConfig):
    type: Literal["linear_hand", ""] = ""


class ArrayConfig(LinearHandConfig):
    """A config field holding a numpy array: not YAML-serialisable."""

    model_config = ConfigDict(arbitrary_types_allowed=True)
    offset: np.ndarray = np.zeros(2)


class NoneFromCheckConfig(LinearHand):
    @classmethod
    def check_config(cls, config):
        return None


class StringsFromCheckConfig(LinearHand):
    @classmethod
    def check_config(cls, config):
        return ["closed_left: looks odd"]


BROKEN = [
    Broken("check_kind", "empty kind", lambda: NoKind(LinearHandConfig())),
    Broken("check_kind", "kind of another interface", lambda: WrongKind(LinearHandConfig())),
    Broken("check_config_type", "dict config", lambda: DictConfig({"type": "linear_hand"})),
    Broken("check_config_type", "empty type", lambda: LinearHand(EmptyTypeConfig())),
    Broken("check_config_round_trip", "numpy array in the config", lambda: LinearHand(ArrayConfig())),
    Broken("check_check_config", "check_config returns None", lambda: NoneFromCheckConfig(LinearHandConfig())),
    Broken("check_check_config", "check_config returns bare strings", lambda: StringsFromCheckConfig(LinearHandConfig())),
]
