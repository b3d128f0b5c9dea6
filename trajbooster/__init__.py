"""TrajBooster: cross-embodiment trajectory retargeting and humanoid VLA training."""

__version__ = "0.1.0"
