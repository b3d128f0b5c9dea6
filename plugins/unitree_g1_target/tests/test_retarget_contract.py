"""The contract kit on g1_hierarchical with each manager (real model_based worker) and on both managers
(the learned one loads the committed default checkpoint)."""

from __future__ import annotations

from trajbooster.core.plugins import get_registry
from trajbooster.testing import parametrize_with_checks
from trajbooster_g1.managers import PlannerManager, PlannerManagerConfig
from trajbooster_g1.managers.learned import LearnedManager, LearnedManagerConfig


def _retarget(manager: str, **extra):
    return lambda: get_registry().create("retarget", {"type": "g1_hierarchical", "num_envs": 2,
                                                      "manager": {"type": manager}, **extra})


@parametrize_with_checks([_retarget("learned"), _retarget("planner"), _retarget("planner", export_waist=True),
                          lambda: PlannerManager(PlannerManagerConfig()),
                          lambda: LearnedManager(LearnedManagerConfig())])
def test_contract(component, check):
    check(component)
