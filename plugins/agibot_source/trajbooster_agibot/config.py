"""Pydantic configs of the Agibot source and of the Agibot -> target workspace mapper."""

from __future__ import annotations

from pathlib import Path
from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator

from trajbooster.core.config import ComponentConfig, component
from trajbooster_agibot.plausibility import PlausibilityConfig
from trajbooster_agibot.stats import RobustFitConfig

CAMERA_FILES = {"head": "head_color", "hand_left": "hand_left_color", "hand_right": "hand_right_color"}
"""Framework camera name -> Agibot video file stem under ``observations/<task>/<episode>/videos/``."""


class DexterousConfig(BaseModel):
    """How a dexterous-hand episode's ``/state/effector/position`` ``[N, 2 * joints_per_hand]`` (rad)
    becomes a closure.

    The closure is the thumb-index flexion normalised between the open and closed angles, averaged over
    the thumb and index joints: ``mean_j clip((q_j - open_j) / (closed_j - open_j), 0, 1)``. It is a
    joint-space proxy for the thumb-index aperture (0 = aperture fully open, 1 = thumb and index
    touching). Column ``h * joints_per_hand + j`` is joint ``j`` of hand ``h`` (0 left, 1 right).
    The defaults describe a 6-joint hand whose joint 3 is the index and joint 4 the thumb bend, both
    0 rad open; set them for the hand of your data.
    """

    model_config = ConfigDict(extra="forbid", frozen=True)
    joints_per_hand: int = Field(6, ge=1)
    thumb_joints: tuple[int, ...] = Field((4,), description="thumb joint indices within one hand")
    index_joints: tuple[int, ...] = Field((3,), description="index-finger joint indices within one hand")
    open_rad: float = Field(0.0, description="joint angle of the open hand, rad")
    closed_rad: float = Field(1.5, description="joint angle at which thumb and index meet, rad")

    @model_validator(mode="after")
    def _check(self) -> DexterousConfig:
        for j in self.thumb_joints + self.index_joints:
            if not 0 <= j < self.joints_per_hand:
                raise ValueError(f"joint index {j} outside [0, {self.joints_per_hand})")
        if not self.thumb_joints or not self.index_joints:
            raise ValueError("thumb_joints and index_joints must not be empty")
        if self.closed_rad == self.open_rad:
            raise ValueError("closed_rad must differ from open_rad")
        return self


class AgibotSourceConfig(ComponentConfig):
    """Reader of the raw Agibot-World layout (``task_info/``, ``proprio_stats/``, ``observations/``)."""

    type: Literal["agibot"] = "agibot"
    root: Path | None = Field(None, description="dataset root; None reads the bundled sample")
    task_ids: list[str] | None = Field(None, description="tasks to read (all when None)")
    episode_ids: list[str] | None = Field(
        None, description="episodes to read, as '<task>-<episode>' or the bare Agibot episode id")
    episodes_per_task: int | None = Field(
        None, ge=1, description="sample this many episodes per task, separately for gripper and hand episodes")
    seed: int = Field(0, description="seed of the per-task sampling")
    max_episodes: int | None = Field(None, ge=1, description="stop after this many selected episodes")
    fps: float = Field(30.0, gt=0, description="expected frame rate, Hz")
    fps_tolerance: float = Field(0.05, gt=0, description="allowed relative deviation of the measured rate")
    max_gap_s: float = Field(0.5, gt=0, description="largest allowed gap between two timestamps, s")
    quaternion_order: Literal["xyzw", "wxyz"] = Field(
        "xyzw", description="order in the files: xyzw for the real robot, wxyz for the simulated variant")
    quat_norm_tolerance: float = Field(0.01, gt=0, description="allowed | |q| - 1 | before an error")
    flange_to_ee_pos: tuple[float, float, float] = Field(
        (0.0, 0.0, 0.0), description="end-effector origin in the flange frame, m (the gripper's TCP)")
    flange_to_ee_quat: tuple[float, float, float, float] = Field(
        (1.0, 0.0, 0.0, 0.0), description="end-effector orientation in the flange frame, wxyz")
    gripper_full_opening_mm: float = Field(120.0, gt=0, description="gripper opening of a fully open hand, mm")
    dexterous: DexterousConfig = Field(default_factory=DexterousConfig)
    instruction_template: str = Field(
        "{task_name}", description="episode instruction; fields task_name and scene_text")
    cameras: list[Literal["head", "hand_left", "hand_right"]] = Field(
        default_factory=lambda: ["head"], description="camera streams to attach (opened lazily)")
    check_video: Literal["none", "probe", "decode"] = Field(
        "probe", description="at load time: probe each attached video's header, or decode it all (audits)")
    video_frame_tolerance: int = Field(3, ge=0, description="allowed |video frames - state frames|")
    check_actions: bool = Field(True, description="check /action/* lengths against the state (or their index)")
    clip_subtasks: bool = Field(False, description="clip out-of-range subtask frames instead of failing")
    plausibility: PlausibilityConfig = Field(
        default_factory=PlausibilityConfig, description="workspace box, speed and acceleration limits of the EE track")


class TargetDatasetConfig(BaseModel):
    """A target-domain LeRobot v3 dataset whose joint states give the target workspace statistics."""

    model_config = ConfigDict(extra="forbid", frozen=True)
    root: Path
    kinematics: component("kinematics")
    state_key: str = "observation.state"
    max_frames: int | None = Field(None, ge=1, description="subsample to at most this many frames")


class AgibotMapperConfig(ComponentConfig):
    """Agibot -> target workspace mapping (paper Sec. 1.1: x z-score, y scaled, z clipped)."""

    type: Literal["agibot_to_target"] = "agibot_to_target"
    beta: float = Field(0.6667, gt=0, description="y scale (target / source arm length)")
    z_min: float = Field(0.15, description="lowest allowed hand height, m")
    z_max: float = Field(1.25, description="highest allowed hand height, m")
    frame_rotation: tuple[float, float, float, float] = Field(
        (1.0, 0.0, 0.0, 0.0), description="wxyz rotation of the source base axes in the target frame")
    ee_axes_rotation: tuple[float, float, float, float] = Field(
        (1.0, 0.0, 0.0, 0.0), description="wxyz rotation from target wrist axes to source EE axes")
    target_stats: Path | None = Field(None, description="JSON with target per-hand statistics")
    target_dataset: TargetDatasetConfig | None = None
    stats: Path | None = Field(None, description="a fitted statistics JSON (source and target) to load")
    fit_max_episodes: int | None = Field(
        None, ge=1, description="fit on at most this many source episodes, in dataset order (None: all)")
    min_std: float = Field(1e-3, gt=0, description="floor on standard deviations, m")
    robust: RobustFitConfig = Field(
        default_factory=RobustFitConfig, description="outlier exclusion and the one-episode influence flag of fits")

    @model_validator(mode="after")
    def _check(self) -> AgibotMapperConfig:
        if self.target_stats is not None and self.target_dataset is not None:
            raise ValueError("give either target_stats or target_dataset, not both")
        if self.z_min >= self.z_max:
            raise ValueError(f"z_min {self.z_min} must be below z_max {self.z_max}")
        return self
