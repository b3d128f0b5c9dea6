"""The core contract kit on every component of this plugin (the policy and both backbones)."""

from __future__ import annotations

from conftest import make_policy

from trajbooster.core.plugins import get_registry
from trajbooster.testing import parametrize_with_checks


@parametrize_with_checks([
    lambda: make_policy(ppt={"steps": 3, "batch_size": 8, "log_every": 1}),
    lambda: get_registry().create("gr00t.backbone", {"type": "small"}),
    lambda: get_registry().create("gr00t.backbone", {"type": "eagle"}),
])
def test_contract(component, check):
    check(component)
