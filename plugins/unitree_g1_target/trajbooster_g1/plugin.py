"""Entry point of the ``trajbooster-unitree-g1`` distribution (group ``trajbooster``, name ``unitree_g1``)."""

from __future__ import annotations

from trajbooster.core.hookspecs import hookimpl
from trajbooster_g1.workers.base import WorkerBase
from trajbooster_g1.workers.model_based import ModelBasedConfig, ModelBasedWorker


@hookimpl
def trajbooster_register(registry) -> None:
    """Declare the ``g1.worker`` kind and register the plugin's components."""
    registry.add_kind("g1.worker", WorkerBase, "G1 lower-body worker: (vx, vy, vyaw, h) -> 12 leg joint targets")
    registry.add("g1.worker", "model_based", ModelBasedWorker, ModelBasedConfig)
