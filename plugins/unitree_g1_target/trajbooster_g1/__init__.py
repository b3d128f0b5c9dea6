"""TrajBooster target plugin for the Unitree G1 humanoid (29 body DoF + Dex-3 hands).

Subpackages:
    robot: joint names, limits, gains, the Pinocchio model and the MuJoCo model builder.
    sim: the vectorised MuJoCo simulation (one MjModel, one MjData per environment).
    workers: lower-body workers ``(vx, vy, vyaw, h) -> 12 leg joint targets`` (kind ``"g1.worker"``).
"""

__version__ = "0.1.0"
