"""The ``model_based`` G1 worker: Pinocchio leg IK, CoM balance feedback and gravity feed-forward."""

from trajbooster_g1.workers.model_based.config import ModelBasedConfig
from trajbooster_g1.workers.model_based.worker import ModelBasedWorker

__all__ = ["ModelBasedConfig", "ModelBasedWorker"]
