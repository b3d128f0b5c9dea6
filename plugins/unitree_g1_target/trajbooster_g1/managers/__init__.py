"""Managers (kind ``"g1.manager"``): wrist references and body state -> base command ``[vx, vy, vyaw, h]``."""

from trajbooster_g1.managers.base import ManagerBase, ManagerConfigBase
from trajbooster_g1.managers.planner import PlannerManager, PlannerManagerConfig

__all__ = ["ManagerBase", "ManagerConfigBase", "PlannerManager", "PlannerManagerConfig"]
