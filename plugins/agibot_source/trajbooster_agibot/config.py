"""Pydantic configs of the Agibot source and of the Agibot -> target workspace mapper."""

from __future__ import annotations

from pathlib import Path
from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

from trajbooster.core.config import ComponentConfig, component
from trajbooster_agibot.plausibility import PlausibilityConfig
from trajbooster_agibot.stats import RobustFitConfig

CAMERA_FILES: dict[str, tuple[str, ...]] = {
    "head": ("head_color",),
    "hand_left": ("hand_left_color", "hand_left_fisheye_color"),
    "hand_right": ("hand_right_color", "hand_right_fisheye_color"),
    "head_center_fisheye": ("head_center_fisheye_color",),
    "head_left_fisheye": ("head_left_fisheye_color",),
    "head_right_fisheye": ("head_right_fisheye_color",),
    "back_left_fisheye": ("back_left_fisheye_color",),
    "back_right_fisheye": ("back_right_fisheye_color",),
}
"""Framework camera name -> Agibot video file stems under ``observations/<task>/<episode>/videos/``, in order of
preference. Gripper tasks record the wrist cameras as ``hand_*_color``, dexterous-hand tasks as
``hand_*_fisheye_color`` (AgiBot-World Beta); the first stem present is used."""

CameraName = Literal["head", "hand_left", "hand_right", "head_center_fisheye", "head_left_fisheye",
                     "head_right_fisheye", "back_left_fisheye", "back_right_fisheye"]

GRASP_CENTRE_M = 0.143
"""Flange -> grasp centre of the AgiBot G1 gripper along the flange z axis, m (a third-party comparison of
joint-space forward kinematics plus this tool offset with ``/state/end`` matched it to the millimetre)."""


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
    joints_per_hand: int = Field(6, ge=1, description="joints of one hand in the effector state")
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


class GripperConfig(BaseModel):
    """How a gripper episode's closure (0 open .. 1 closed) is obtained.

    ``closure_from: auto`` (default) takes ``/action/effector/position``, the commanded closure normalised
    0 = open .. 1 = closed that other trainers on this data use, when it is present, non-empty and has one
    row per frame; otherwise the measured ``/state/effector/position`` opening in mm, mapped linearly from
    ``open_mm`` (closure 0) to ``closed_mm`` (closure 1). The defaults describe AgiBot-World Beta, where the
    state is observed between about 35 and 120 mm and a *larger* value means *more closed* (the opposite of
    the documentation; swap the two for data where larger means more open). ``calibration: per_episode``
    instead maps each episode's own state range onto 0..1 in that direction (when it spans at least
    ``min_span_mm``). Which one was used is recorded in the episode's ``meta["closure"]``.
    """

    model_config = ConfigDict(extra="forbid", frozen=True)
    closure_from: Literal["auto", "action", "state"] = Field(
        "auto", description="auto: the action's 0..1 closure when usable, else the state opening")
    open_mm: float = Field(35.0, description="state opening of open jaws, mm (Beta: the smaller value)")
    closed_mm: float = Field(120.0, description="state opening of closed jaws, mm (Beta: the larger value)")
    calibration: Literal["fixed", "per_episode"] = Field(
        "fixed", description="state mapping: fixed open_mm/closed_mm, or each episode's own min..max")
    min_span_mm: float = Field(
        20.0, gt=0, description="per_episode: a smaller state range falls back to the fixed mapping, mm")

    @model_validator(mode="after")
    def _check(self) -> GripperConfig:
        if self.open_mm == self.closed_mm:
            raise ValueError("open_mm must differ from closed_mm")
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
        (0.0, 0.0, GRASP_CENTRE_M), description="end-effector origin in the flange frame, m (default: the "
        "AgiBot G1 gripper's grasp centre, 0.143 m along the flange z axis)")
    flange_to_ee_quat: tuple[float, float, float, float] = Field(
        (1.0, 0.0, 0.0, 0.0), description="end-effector orientation in the flange frame, wxyz")
    gripper: GripperConfig = Field(default_factory=GripperConfig, description="how gripper episodes' closure is read")
    dexterous: DexterousConfig = Field(default_factory=DexterousConfig,
                                       description="how dexterous-hand episodes' closure is read")
    instruction_template: str = Field(
        "{task_name}", description="episode instruction; fields task_name and scene_text")
    cameras: list[CameraName] = Field(
        default_factory=lambda: ["head"], description="camera streams to attach (opened lazily)")
    check_video: Literal["none", "probe", "decode"] = Field(
        "probe", description="at load time: probe each attached video's header, or decode it all (audits)")
    video_frame_tolerance: int = Field(3, ge=0, description="allowed |video frames - state frames|")
    check_actions: Literal["error", "warn", "off"] = Field(
        "warn", description="an /action/* array whose length is neither the state's nor its index's: "
        "reject the episode, or note it in meta['warnings'] and leave that array unused (real tasks 352, 354, ... "
        "have actions longer than the state; only the effector action is ever used)")
    clip_subtasks: bool = Field(False, description="clip subtask frames beyond the episode instead of failing")

    @field_validator("check_actions", mode="before")
    @classmethod
    def _legacy_bool(cls, value: object) -> object:
        # Configs written before the three modes said true / false.
        return {True: "error", False: "off"}.get(value, value) if isinstance(value, bool) else value
    plausibility: PlausibilityConfig = Field(
        default_factory=PlausibilityConfig, description="workspace box, speed and acceleration limits of the EE track")


class TargetDatasetConfig(BaseModel):
    """A target-domain LeRobot v3 dataset whose joint states give the target workspace statistics."""

    model_config = ConfigDict(extra="forbid", frozen=True)
    root: Path = Field(description="folder of the LeRobot v3 dataset (holding meta/info.json)")
    kinematics: component("kinematics") = Field(description="forward kinematics giving the wrist positions of its "
                                                            "joint states (for the G1: {type: g1})")
    state_key: str = Field("observation.state", description="feature holding the joint positions, matched to the "
                                                           "kinematics' joints by the names in meta/info.json")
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
        (0.5, -0.5, -0.5, -0.5), description="wxyz orientation of the target's wrist frame in the source EE frame. "
        "Default: Agibot flange axes (z = approach, x = jaw axis) -> a target wrist whose x axis points out of "
        "the hand (the G1's wrist_yaw_link): target x = source z, y = source x, z = source y")
    target_stats: Path | None = Field(None, description="JSON with target per-hand statistics")
    target_dataset: TargetDatasetConfig | None = Field(None, description="target statistics from a target-domain "
                                                                         "dataset (instead of target_stats)")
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
