"""Shared helpers of the retarget / manager / training tests.

``StandStillWorker`` is a real (if trivial) worker for a welded pelvis (``MjModelOptions(fixed_base=True)``):
it holds the legs at the default standing pose and accepts only the standing command. It lets the
hierarchical model be tested without a balance controller.
"""

from __future__ import annotations

from typing import ClassVar, Literal

import numpy as np

from trajbooster.core.config import ComponentConfig
from trajbooster.core.plugins import get_registry
from trajbooster_g1.retarget.reference import Reference
from trajbooster_g1.robot import names
from trajbooster_g1.workers.base import CommandLimits, WorkerBase, WorkerOutput


class StandStillConfig(ComponentConfig):
    type: Literal["test_stand_still"] = "test_stand_still"


class StandStillWorker(WorkerBase):
    """Legs held at the default pose (for a welded pelvis)."""

    capabilities: ClassVar[frozenset[str]] = frozenset()

    @property
    def command_limits(self) -> CommandLimits:
        return CommandLimits()

    def reset(self, num_envs, env_ids=None, obs=None) -> None:
        self.n = num_envs

    def _act(self, obs, command, dt) -> WorkerOutput:
        return WorkerOutput(np.tile(names.default_pose(names.LEG_JOINTS), (obs.num_envs, 1)))


def registry():
    """The global registry with the test worker added (once)."""
    reg = get_registry()
    if "test_stand_still" not in reg.names("g1.worker"):
        reg.add("g1.worker", "test_stand_still", StandStillWorker, StandStillConfig)
    return reg


FIXED = {"model": {"fixed_base": True}}
"""Sim settings with a welded pelvis."""


def wrist_reference(pos: np.ndarray, quat: np.ndarray, dt: float = 0.02) -> Reference:
    """A reference of wrist targets only (``(K, 2, 3)`` positions, ``(K, 2, 4)`` wxyz), no hands, tracked from
    step 0."""
    k = pos.shape[0]
    return Reference(dt=dt, pos=pos, quat=quat, hands=np.zeros((k, 0)), hand_names=(), traj_start=0,
                     source_times=np.arange(k) * dt)
