"""TrajBooster: cross-embodiment trajectory retargeting and humanoid VLA training."""

from trajbooster.threads import default_wait_policy

default_wait_policy()  # before any plugin imports torch: OpenMP reads it once, at load

__version__ = "0.1.0"
