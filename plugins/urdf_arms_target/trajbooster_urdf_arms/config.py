"""Settings of the ``urdf_arms`` retarget model and the ``parallel_gripper`` hand mapper (pydantic only, light).

Units: metres, radians; rotations are wxyz quaternions. A robot is either a preset by name (``robot``, see
:mod:`trajbooster_urdf_arms.presets`) or two arms given in full (``left`` and ``right``); arms given next to a
preset replace the preset's arm of that side.
"""

from __future__ import annotations

from pathlib import Path
from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator

from trajbooster.core.config import ComponentConfig


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class Placement(_Strict):
    """Pose of an arm's URDF root frame in ``target_workspace`` (origin on the floor below the robot, x forward,
    z up)."""

    position: tuple[float, float, float] = Field((0.0, 0.0, 0.0), description="root frame origin, m")
    rotation: tuple[float, float, float, float] = Field((1.0, 0.0, 0.0, 0.0), description="root frame axes, wxyz")


class ArmConfig(_Strict):
    """One arm: which URDF, which frame is the hand, which joints move, where the root stands.

    Two arms may name the same URDF with the same ``joint_prefix`` (Baxter, Talos: one robot, so joints on both
    chains are shared) or be separate copies (two Pandas: the same URDF under different prefixes).
    """

    robot: str | None = Field(None, description="example-robot-data robot name (e.g. baxter, panda, talos)")
    urdf_file: str | None = Field(None, description="URDF file name inside that robot's folder, when it has several")
    urdf: Path | None = Field(None, description="a user's URDF file (instead of robot)")
    ee_frame: str = Field(description="URDF link or frame the hand target is for (the grasp frame)")
    joints: tuple[str, ...] | None = Field(
        None, description="URDF joints the IK moves, root to hand. None: every 1-DoF joint on the chain from the "
                          "root to ee_frame that is not on the other arm's chain when both are one robot (shared "
                          "joints, e.g. a torso, stay at their posture)")
    base: Placement = Field(default_factory=Placement, description="the URDF root in target_workspace")
    joint_prefix: str = Field("", description="prefix of this arm's joint names in layouts and the export (e.g. "
                                              "'left_' when both arms are the same URDF with the same joint names)")
    gripper: dict[str, tuple[float, float]] = Field(
        default_factory=dict, description="gripper joint (URDF name) -> (open, closed) position, rad or m")
    posture: dict[str, float] = Field(default_factory=dict, description="start pose of the IK (rad), by URDF "
                                                                       "joint name; other joints start at 0")

    @model_validator(mode="after")
    def _source(self) -> ArmConfig:
        if (self.robot is None) == (self.urdf is None):
            raise ValueError("give exactly one of robot (example-robot-data name) or urdf (a file)")
        return self


class IKConfig(_Strict):
    """Damped least squares on both hands, one frame after another, warm-started at the previous solution."""

    max_iterations: int = Field(60, ge=1, description="iterations per frame (the first frame gets 5 times as many)")
    pos_tolerance: float = Field(1e-4, gt=0, description="stop iterating below this position error, m")
    rot_tolerance: float = Field(1e-3, gt=0, description="... and below this rotation error, rad")
    rot_weight: float = Field(0.2, ge=0, description="metres one radian of hand rotation error weighs against "
                                                     "position error (0.2: 10 deg count like 3.5 cm)")
    damping: float = Field(1e-4, gt=0, description="Levenberg-Marquardt damping floor, m^2")
    error_damping: float = Field(1e-2, ge=0, description="damping added per squared weighted error (stays "
                                                         "stable when a target is out of reach)")
    max_step: float = Field(0.2, gt=0, description="largest joint change per iteration, rad")


class UrdfArmsConfig(ComponentConfig):
    """Retarget model ``urdf_arms``: both hand poses per frame by inverse kinematics, joint limits kept."""

    type: Literal["urdf_arms"] = "urdf_arms"
    robot: str | None = Field("baxter", description="preset name (baxter, panda_pair, talos); None: left and right "
                                                    "give the arms")
    left: ArmConfig | None = Field(None, description="left arm (replaces the preset's)")
    right: ArmConfig | None = Field(None, description="right arm (replaces the preset's)")
    ik: IKConfig = Field(default_factory=IKConfig, description="inverse kinematics settings")
    max_pos_err: float = Field(0.05, gt=0, description="a hand farther than this from its target makes the frame "
                                                       "invalid, m (5 cm: a grasp is lost beyond that)")
    max_rot_err_deg: float | None = Field(None, gt=0, description="a hand turned more than this from its target "
                                                                  "makes the frame invalid, deg; None: no limit")
    limit_tolerance: float = Field(1e-3, ge=0, description="a joint this close to a limit counts as at the limit "
                                                           "when an invalid frame's cause is named, rad")
    self_collision: bool = Field(True, description="also invalidate frames where the robot's collision meshes touch "
                                                   "each other (Pinocchio + coal, ~0.2 ms a frame for Baxter)")
    robot_type: str | None = Field(None, description="LeRobot robot_type of the export; None: the preset's name")

    @model_validator(mode="after")
    def _arms(self) -> UrdfArmsConfig:
        if self.robot is None and (self.left is None or self.right is None):
            raise ValueError("without a preset robot both left and right arms must be given")
        return self


class UrdfArmsKinematicsConfig(ComponentConfig):
    """Kinematics ``urdf_arms``: the hands of the same robot description as the retarget model's."""

    type: Literal["urdf_arms"] = "urdf_arms"
    robot: str | None = Field("baxter", description="preset name (baxter, panda_pair, talos); None: left and right")
    left: ArmConfig | None = Field(None, description="left arm (replaces the preset's)")
    right: ArmConfig | None = Field(None, description="right arm (replaces the preset's)")


class ParallelGripperConfig(ComponentConfig):
    """Hand mapper ``parallel_gripper``: closure 0 (open) .. 1 (closed) -> gripper joints, linearly."""

    type: Literal["parallel_gripper"] = "parallel_gripper"
    robot: str | None = Field("baxter", description="preset whose arms' gripper joints are used; None: left/right")
    left: dict[str, tuple[float, float]] | None = Field(
        None, description="left gripper joint (exported name) -> (open, closed) position; replaces the preset's")
    right: dict[str, tuple[float, float]] | None = Field(None, description="the same for the right gripper")

    @model_validator(mode="after")
    def _hands(self) -> ParallelGripperConfig:
        if self.robot is None and (not self.left or not self.right):
            raise ValueError("without a preset robot both left and right gripper joints must be given")
        return self
