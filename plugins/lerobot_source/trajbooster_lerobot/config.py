"""Configuration of the ``lerobot`` source: which columns of a LeRobot v3 dataset hold what, per arm.

Every channel is picked by its name in the feature's ``names`` (from ``meta/info.json``) or, for features
without names, by its index in the flattened feature. Positions and orientations of each end effector come
either from pose columns (``pose.kind: columns``) or from forward kinematics of joint columns through a URDF
(``pose.kind: fk``); each arm's base is then placed in the output frame by ``base``.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator

from trajbooster.core.config import ComponentConfig

Channel = str | int
"""A channel: its name in the feature's ``names``, or its index in the flattened feature."""


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class Placement(_Strict):
    """A rigid transform: where an arm's base frame sits in the source's output :attr:`~LeRobotSourceConfig.frame`.

    Attributes:
        position: Base origin in the output frame, m.
        quat_wxyz: Base orientation in the output frame, unit quaternion ``(w, x, y, z)``.
    """

    position: tuple[float, float, float] = (0.0, 0.0, 0.0)
    quat_wxyz: tuple[float, float, float, float] = (1.0, 0.0, 0.0, 0.0)


class Channels(_Strict):
    """Consecutive-meaning channels of one feature (e.g. ``x, y, z`` of a position).

    Attributes:
        column: Feature key, e.g. ``"observation.state"``.
        channels: Channel names (or flat indices), in the order the quantity needs them.
    """

    column: str
    channels: tuple[Channel, ...]


class ColumnPose(_Strict):
    """End-effector pose read from pose columns, expressed in the arm's base frame.

    Attributes:
        kind: ``columns`` selects this way of reading poses.
        position: 3 channels ``x, y, z``.
        position_scale: Metres per stored unit (``0.001`` for millimetres).
        rotation: 4 channels of a quaternion, or 3 of a rotation vector (rad), per :attr:`rotation_format`.
        rotation_format: ``quat_wxyz``, ``quat_xyzw`` (Agibot-World, ROS) or ``rotvec``.
    """

    kind: Literal["columns"] = "columns"
    position: Channels
    position_scale: float = 1.0
    rotation: Channels
    rotation_format: Literal["quat_wxyz", "quat_xyzw", "rotvec"]

    @model_validator(mode="after")
    def _widths(self) -> ColumnPose:
        if len(self.position.channels) != 3:
            raise ValueError(f"position needs 3 channels, got {len(self.position.channels)}")
        need = 3 if self.rotation_format == "rotvec" else 4
        if len(self.rotation.channels) != need:
            raise ValueError(f"rotation_format {self.rotation_format} needs {need} channels, "
                             f"got {len(self.rotation.channels)}")
        return self


class FkPose(_Strict):
    """End-effector pose by forward kinematics (Pinocchio) of joint columns through a URDF.

    Attributes:
        kind: ``fk`` selects this way of reading poses.
        robot: An ``example-robot-data`` robot by name (``so_arm``, ``panda``, ``ur``, ``z1``, ``kinova``...).
        urdf_file: File in that robot's ``urdf/`` folder, needed when it has several (``so101.urdf``).
        urdf: A URDF file of your own instead of ``robot``.
        ee_frame: URDF link or frame whose pose is the end effector (e.g. ``gripper_frame_link``).
        column: Feature holding the joint positions, e.g. ``"observation.state"``.
        joints: URDF joint name -> channel (name or index) in ``column``. URDF joints not listed stay at 0.
        joint_unit: ``rad`` or ``deg`` (LeRobot's SO-100/101 drivers with ``use_degrees`` write degrees).
        joint_offsets: Per URDF joint, rad added after the unit conversion (a calibration whose zero is not the
            URDF's zero).
    """

    kind: Literal["fk"] = "fk"
    robot: str | None = None
    urdf_file: str | None = None
    urdf: Path | None = None
    ee_frame: str
    column: str
    joints: dict[str, Channel]
    joint_unit: Literal["rad", "deg"] = "rad"
    joint_offsets: dict[str, float] = Field(default_factory=dict)

    @model_validator(mode="after")
    def _one_model(self) -> FkPose:
        if (self.robot is None) == (self.urdf is None):
            raise ValueError("give exactly one of robot (example-robot-data name) and urdf (a file)")
        if not self.joints:
            raise ValueError("joints is empty: map at least one URDF joint to a channel")
        return self


class Gripper(_Strict):
    """The gripper channel and its calibration: ``closure = clip((v - open) / (closed - open), 0, 1)``.

    Attributes:
        column: Feature key.
        channel: Channel name or index.
        open: Stored value of the fully open gripper (0 closure).
        closed: Stored value of the fully closed gripper (1 closure); may be below ``open``.
    """

    column: str
    channel: Channel
    open: float
    closed: float

    @model_validator(mode="after")
    def _distinct(self) -> Gripper:
        if self.open == self.closed:
            raise ValueError("gripper open and closed values must differ")
        return self


class Arm(_Strict):
    """One arm: its pose source, its base in the output frame, tool offset and gripper.

    Attributes:
        pose: ``{kind: columns, ...}`` or ``{kind: fk, ...}``.
        base: The arm's base frame (that of its pose columns, or the URDF root) in the output frame.
        tool_offset: Point along the end-effector frame reported instead of its origin, m (Agibot-World's
            flange to grasp centre is ``[0, 0, 0.143]``).
        ee_rotation: Rotation applied on the right of the end-effector orientation (wxyz): re-expresses the
            source's end-effector axes in the axes the target expects (the G1 hand: x along the forearm).
        gripper: Gripper channel; None reports the hand open (closure 0).
    """

    pose: Annotated[ColumnPose | FkPose, Field(discriminator="kind")]
    base: Placement = Placement()
    tool_offset: tuple[float, float, float] = (0.0, 0.0, 0.0)
    ee_rotation: tuple[float, float, float, float] = (1.0, 0.0, 0.0, 0.0)
    gripper: Gripper | None = None


class LeRobotSourceConfig(ComponentConfig):
    """Source ``lerobot``: episodes of a local LeRobot v3 dataset (lerobot 0.4.4's ``LeRobotDataset``).

    Attributes:
        root: Dataset folder (holds ``meta/info.json``). A v2.1 dataset converts first with
            ``python -m lerobot.datasets.v30.convert_dataset_v21_to_v30``.
        repo_id: Dataset id given to LeRobot; default ``local/<root folder name>``.
        frame: Name of the frame the episodes are reported in (:attr:`SourceEpisode.frame`). Use the
            target's frame ``target_workspace`` when ``base`` places the arms in the target's workspace
            (then map with the ``identity`` workspace mapper), or the name a mapper expects
            (``agibot_base`` for the ``agibot_to_target`` mapper).
        left: The left arm (hand index 0); None for a one-arm dataset.
        right: The right arm (hand index 1); None for a one-arm dataset.
        idle_hand: Fixed pose (in ``frame``) reported for the hand of a missing arm, closure 0. Required
            with one arm.
        cameras: Camera name -> video feature key (``{head: observation.images.front}``); decoded lazily.
        episodes: Episode indices to read; None reads all.
        end_effector: What the source robot had: ``gripper`` or ``dexterous``.
        video_backend: LeRobot's decoder; ``pyav`` needs no system FFmpeg libraries.
    """

    type: Literal["lerobot"] = "lerobot"
    root: Path
    repo_id: str | None = None
    frame: str = "lerobot_base"
    left: Arm | None = None
    right: Arm | None = None
    idle_hand: Placement | None = None
    cameras: dict[str, str] = Field(default_factory=dict)
    episodes: list[int] | None = None
    end_effector: Literal["gripper", "dexterous"] = "gripper"
    video_backend: Literal["pyav"] = "pyav"

    @model_validator(mode="after")
    def _arms(self) -> LeRobotSourceConfig:
        if self.left is None and self.right is None:
            raise ValueError("configure at least one arm (left or right)")
        if (self.left is None or self.right is None) and self.idle_hand is None:
            raise ValueError("with one arm, idle_hand gives the pose reported for the other hand")
        return self
