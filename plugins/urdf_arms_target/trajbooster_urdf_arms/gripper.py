"""End-effector mapper ``parallel_gripper``: closure in [0, 1] -> the finger joints of two parallel grippers.

``q = open + closure * (closed - open)`` per joint (a parallel gripper's fingers move together), joints by
name: a preset's gripper joints (the same names ``urdf_arms`` exports) or the ones given. The inverse projects
joint positions onto each hand's open->closed segment (least squares over its joints), clipped to [0, 1].
"""

from __future__ import annotations

import numpy as np

from trajbooster.core.interfaces import EndEffectorMapper
from trajbooster.core.types import JointTrajectory
from trajbooster_urdf_arms.config import ParallelGripperConfig
from trajbooster_urdf_arms.presets import arms_of


def gripper_joints(config: ParallelGripperConfig) -> tuple[dict[str, tuple[float, float]], ...]:
    """(left, right) exported gripper joint name -> (open, closed).

    Raises:
        ValueError: unknown preset, a hand without joints, or a joint whose open and closed positions are equal.
    """
    hands = [config.left, config.right]
    if config.robot is not None:
        arms = arms_of(config.robot, None, None)
        hands = [h if h is not None else {a.joint_prefix + j: v for j, v in a.gripper.items()}
                 for h, a in zip(hands, arms, strict=True)]
    for side, h in zip(("left", "right"), hands, strict=True):
        if not h:
            raise ValueError(f"the {side} gripper has no joints")
        same = [j for j, (o, c) in h.items() if o == c]
        if same:
            raise ValueError(f"{side} gripper joints {same}: open equals closed")
    return tuple(dict(h) for h in hands)


class ParallelGripper(EndEffectorMapper):
    """Two parallel grippers: closure <-> finger joint positions (left hand's joints first)."""

    def __init__(self, config: ParallelGripperConfig):
        super().__init__(config)
        self.hands = gripper_joints(config)
        self._names = tuple(n for h in self.hands for n in h)
        self._open = [np.array([v[0] for v in h.values()]) for h in self.hands]
        self._closed = [np.array([v[1] for v in h.values()]) for h in self.hands]

    @classmethod
    def check_config(cls, config: ParallelGripperConfig) -> list[tuple[str, str]]:
        try:
            gripper_joints(config)
        except ValueError as exc:
            return [("robot", str(exc))]
        return []

    @property
    def joint_names(self) -> tuple[str, ...]:
        return self._names

    def map(self, closure: np.ndarray) -> JointTrajectory:
        c = self.checked_closure(closure)
        cols = [o[None] + c[:, h, None] * (k - o)[None] for h, (o, k) in enumerate(zip(self._open, self._closed,
                                                                                          strict=True))]
        return JointTrajectory(self._names, np.concatenate(cols, 1))

    def inverse(self, joints: JointTrajectory) -> np.ndarray:
        out = []
        for h, o, k in zip(self.hands, self._open, self._closed, strict=True):
            q = joints.select(tuple(h))
            span = k - o
            out.append(((q - o[None]) @ span) / float(span @ span))
        return np.clip(np.stack(out, 1), 0.0, 1.0)
