"""Training the learned manager (Algorithm 1: harmonized online DAgger, and its baselines)."""

from trajbooster_g1.training.trainer import ManagerTrainer, TrainConfig

__all__ = ["ManagerTrainer", "TrainConfig"]
