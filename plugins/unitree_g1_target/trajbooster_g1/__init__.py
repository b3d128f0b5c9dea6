"""TrajBooster target plugin for the Unitree G1 humanoid (29 body DoF + Dex-3 hands).

Subpackages:
    robot: joint names, limits, gains, the Pinocchio model and the MuJoCo model builder.
    sim: the vectorised MuJoCo simulation (one MjModel, one MjData per environment).
    ik: the arm policy (closed-loop IK), kind ``"g1.arm_ik"``.
    workers: lower-body workers ``(vx, vy, vyaw, h) -> 12 leg joint targets`` (kind ``"g1.worker"``).

MuJoCo reads ``MUJOCO_GL`` once, when it is first imported. On a machine without a display this package sets
``MUJOCO_GL=egl`` (headless offscreen rendering) unless the variable is already set.
"""

import os as _os

if "MUJOCO_GL" not in _os.environ and not _os.environ.get("DISPLAY"):
    _os.environ["MUJOCO_GL"] = "egl"

__version__ = "0.1.0"
