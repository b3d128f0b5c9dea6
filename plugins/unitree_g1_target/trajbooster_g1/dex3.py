"""End-effector mapper ``dex3``: gripper-like closure in [0, 1] -> the 7 joints of each Dex-3 hand.

``q = open + closure * (closed - open)`` per hand, joints by name. Open is all zeros by default (the common
convention); the closed pose bends the fingers towards their non-zero limits. The right hand's closed pose
defaults to the mirror (sign flip) of the left's, as the URDF limits mirror between hands. The inverse projects
joint positions onto the open->closed segment.
"""

from __future__ import annotations

from typing import Literal

import numpy as np
from pydantic import Field

from trajbooster.core.config import ComponentConfig
from trajbooster.core.interfaces import EndEffectorMapper
from trajbooster.core.types import JointTrajectory
from trajbooster_g1.robot import assets, names

SHORT = ("thumb_0", "thumb_1", "thumb_2", "index_0", "index_1", "middle_0", "middle_1")
DEFAULT_CLOSED_LEFT = {"thumb_0": 0.0, "thumb_1": 0.6, "thumb_2": 1.2, "index_0": -1.2, "index_1": -1.2,
                       "middle_0": -1.2, "middle_1": -1.2}
"""Closed left-hand pose (rad) by short joint name."""


class Dex3MapperConfig(ComponentConfig):
    """Open and closed Dex-3 poses (rad) by short joint name (``thumb_0``, ..., ``middle_1``)."""

    type: Literal["dex3"] = "dex3"
    closed_left: dict[str, float] = Field(default_factory=lambda: dict(DEFAULT_CLOSED_LEFT),
                                          description="left hand joint angles at closure 1 (rad), by short name")
    closed_right: dict[str, float] | None = Field(None, description="None: mirror of closed_left")
    open_left: dict[str, float] = Field(default_factory=lambda: dict.fromkeys(SHORT, 0.0),
                                        description="left hand joint angles at closure 0 (rad); closure in between "
                                                    "interpolates linearly")
    open_right: dict[str, float] | None = Field(None, description="None: mirror of open_left")


class Dex3Mapper(EndEffectorMapper):
    """Dex-3 hand closure <-> joint positions (7 joints per hand, left then right)."""

    def __init__(self, config: Dex3MapperConfig):
        super().__init__(config)
        problems = self.check_config(config)
        if problems:
            raise ValueError("; ".join(f"{f}: {m}" for f, m in problems))
        mirror = {k: -v for k, v in config.closed_left.items()}
        mirror_open = {k: -v for k, v in config.open_left.items()}
        self.open = np.array([[config.open_left[s] for s in SHORT],
                              [(config.open_right or mirror_open)[s] for s in SHORT]])
        self.closed = np.array([[config.closed_left[s] for s in SHORT],
                                [(config.closed_right or mirror)[s] for s in SHORT]])

    @classmethod
    def check_config(cls, config: Dex3MapperConfig) -> list[tuple[str, str]]:
        info = assets.joint_info()
        problems = []
        poses = {"closed_left": ("left", config.closed_left), "open_left": ("left", config.open_left),
                 "closed_right": ("right", config.closed_right or {k: -v for k, v in config.closed_left.items()}),
                 "open_right": ("right", config.open_right or {k: -v for k, v in config.open_left.items()})}
        for field, (side, pose) in poses.items():
            if set(pose) != set(SHORT):
                problems.append((field, f"needs exactly the joints {list(SHORT)}, got {sorted(pose)}"))
                continue
            for s, v in pose.items():
                j = info[f"{side}_hand_{s}_joint"]
                if not j.lower - 1e-9 <= v <= j.upper + 1e-9:
                    problems.append((f"{field}.{s}", f"{v} outside the joint limits [{j.lower}, {j.upper}]"))
        if not problems:
            cl = np.array([[poses["closed_left"][1][s] for s in SHORT], [poses["closed_right"][1][s] for s in SHORT]])
            op = np.array([[poses["open_left"][1][s] for s in SHORT], [poses["open_right"][1][s] for s in SHORT]])
            for h, side in enumerate(names.SIDES):
                if np.allclose(cl[h], op[h]):
                    problems.append((f"closed_{side}", "equals the open pose"))
        return problems

    @property
    def joint_names(self) -> tuple[str, ...]:
        return tuple(f"{side}_hand_{s}_joint" for side in names.SIDES for s in SHORT)

    def map(self, closure: np.ndarray) -> JointTrajectory:
        c = self.checked_closure(closure)
        q = self.open[None] + c[:, :, None] * (self.closed - self.open)[None]
        return JointTrajectory(self.joint_names, q.reshape(len(c), 14))

    def inverse(self, joints: JointTrajectory) -> np.ndarray:
        q = joints.select(self.joint_names).reshape(-1, 2, 7)
        span = self.closed - self.open
        c = np.einsum("thj,hj->th", q - self.open[None], span) / np.sum(span ** 2, axis=1)[None]
        return np.clip(c, 0.0, 1.0)
