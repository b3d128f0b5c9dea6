"""Value types that cross the five interfaces.

Conventions (checked by :mod:`trajbooster.testing`):

* SI units: metres, radians, seconds. World z up, x forward, y left.
* Quaternions are ``(w, x, y, z)`` everywhere inside the framework. Readers convert at the IO boundary.
* Per-hand arrays put the hand on axis 1 with index ``0 = left`` and ``1 = right`` (see :data:`LEFT`,
  :data:`RIGHT`), the order Agibot-World uses.
* Joint vectors travel with their names (:class:`Layout`, :class:`JointTrajectory`); map by name.

All value types are frozen dataclasses. Arrays are not copied on construction; treat them as read-only.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from trajbooster.core.video import VideoStream

LEFT = 0
"""Index of the left hand on a per-hand axis."""
RIGHT = 1
"""Index of the right hand on a per-hand axis."""
HANDS = ("left", "right")
"""Hand names in per-hand axis order."""


ROTATION_SIZES = {"quaternion": 4, "axis_angle": 3, "rotation_6d": 6, "matrix": 9, "euler_angles_rpy": 3,
                  "euler_angles_ryp": 3, "euler_angles_pry": 3, "euler_angles_pyr": 3, "euler_angles_yrp": 3,
                  "euler_angles_ypr": 3}
"""Rotation representations a :class:`Group` may declare (GR00T's names), with their channel counts.
``quaternion`` is ``(w, x, y, z)``, the framework's order."""


@dataclass(frozen=True)
class Group:
    """A named, ordered block of scalar channels inside a :class:`Layout`.

    Attributes:
        name: Group name, e.g. ``"left_arm"`` or ``"base"``.
        names: Channel names in order, e.g. joint names or ``("vx", "vy", "vyaw", "height")``.
        absolute: False when the channels are relative (velocities, deltas, commands a controller
            integrates): a reader pads past an episode's end with zeros instead of the last value.
        rotation_type: The rotation representation when the whole group is one rotation (a key of
            :data:`ROTATION_SIZES`), else None.
        parts: Named contiguous runs of ``names`` with their own ``absolute`` / ``rotation_type``, e.g. the
            orientation inside a pose; exports list them beside the group (GR00T's ``modality.json``).
    """

    name: str
    names: tuple[str, ...]
    absolute: bool = True
    rotation_type: str | None = None
    parts: tuple[Group, ...] = ()

    def __post_init__(self) -> None:
        object.__setattr__(self, "names", tuple(self.names))
        object.__setattr__(self, "parts", tuple(self.parts))
        if self.rotation_type is not None:
            size = ROTATION_SIZES.get(self.rotation_type)
            if size is None:
                raise ValueError(f"group {self.name!r}: unknown rotation_type {self.rotation_type!r}; "
                                 f"known: {sorted(ROTATION_SIZES)}")
            if size != len(self.names):
                raise ValueError(f"group {self.name!r}: a {self.rotation_type} has {size} channels, "
                                 f"the group has {len(self.names)}")
        for part in self.parts:
            self.part_slice(part.name)

    def part_slice(self, name: str) -> slice:
        """Column slice of part ``name`` inside this group.

        Raises:
            KeyError: no such part. ValueError: the part's channels are not a contiguous run of the group's.
        """
        for part in self.parts:
            if part.name == name:
                n = len(part.names)
                for start in range(len(self.names) - n + 1):
                    if n and self.names[start:start + n] == part.names:
                        return slice(start, start + n)
                raise ValueError(f"group {self.name!r}: part {name!r} channels {list(part.names)} are not a "
                                 f"contiguous run of {list(self.names)}")
        raise KeyError(f"group {self.name!r} has no part {name!r}; parts are {[p.name for p in self.parts]}")

    def to_dict(self) -> dict[str, Any]:
        """JSON-serialisable form (metadata only when it differs from the defaults)."""
        out: dict[str, Any] = {"name": self.name, "names": list(self.names)}
        if not self.absolute:
            out["absolute"] = False
        if self.rotation_type is not None:
            out["rotation_type"] = self.rotation_type
        if self.parts:
            out["parts"] = [p.to_dict() for p in self.parts]
        return out

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> Group:
        """Inverse of :meth:`to_dict`."""
        return cls(d["name"], tuple(d["names"]), bool(d.get("absolute", True)), d.get("rotation_type"),
                   tuple(cls.from_dict(p) for p in d.get("parts", ())))


@dataclass(frozen=True)
class Layout:
    """An ordered list of named groups describing the columns of a state or action vector.

    Attributes:
        groups: The groups, in column order.
    """

    groups: tuple[Group, ...]

    def __post_init__(self) -> None:
        object.__setattr__(self, "groups", tuple(self.groups))
        seen: set[str] = set()
        for n in self.names:
            if n in seen:
                raise ValueError(f"Layout has duplicate channel name {n!r}")
            seen.add(n)
        gnames = [g.name for g in self.groups]
        if len(set(gnames)) != len(gnames):
            raise ValueError(f"Layout has duplicate group names: {gnames}")

    @classmethod
    def flat(cls, name: str, names: Sequence[str]) -> Layout:
        """A layout with a single group."""
        return cls((Group(name, tuple(names)),))

    @property
    def names(self) -> tuple[str, ...]:
        """All channel names in column order."""
        return tuple(n for g in self.groups for n in g.names)

    @property
    def dim(self) -> int:
        """Number of columns."""
        return sum(len(g.names) for g in self.groups)

    def group(self, name: str) -> Group:
        """Return the group called ``name``; the error lists the valid names."""
        for g in self.groups:
            if g.name == name:
                return g
        raise KeyError(f"no group {name!r}; groups are {[g.name for g in self.groups]}")

    def slice(self, name: str) -> slice:
        """Column slice of group ``name``."""
        start = 0
        for g in self.groups:
            if g.name == name:
                return slice(start, start + len(g.names))
            start += len(g.names)
        raise KeyError(f"no group {name!r}; groups are {[g.name for g in self.groups]}")

    def index(self, channel: str) -> int:
        """Column index of channel ``channel``."""
        try:
            return self.names.index(channel)
        except ValueError:
            raise KeyError(f"no channel {channel!r} in layout; channels are {list(self.names)}") from None

    def indices(self, channels: Sequence[str]) -> np.ndarray:
        """Column indices of ``channels`` (in the given order)."""
        return np.array([self.index(c) for c in channels], dtype=np.int64)

    def to_dict(self) -> list[dict[str, Any]]:
        """JSON-serialisable form."""
        return [g.to_dict() for g in self.groups]

    @classmethod
    def from_dict(cls, data: Sequence[Mapping[str, Any]]) -> Layout:
        """Inverse of :meth:`to_dict`."""
        return cls(tuple(Group.from_dict(d) for d in data))


@dataclass(frozen=True)
class JointTrajectory:
    """Joint positions over time, with their names.

    Attributes:
        names: Joint names, length ``J``.
        positions: ``(T, J)`` float64 joint positions in rad (or m for prismatic joints).
    """

    names: tuple[str, ...]
    positions: np.ndarray

    def __post_init__(self) -> None:
        object.__setattr__(self, "names", tuple(self.names))
        if self.positions.ndim != 2 or self.positions.shape[1] != len(self.names):
            raise ValueError(
                f"JointTrajectory positions must be (T, {len(self.names)}), got {self.positions.shape}"
            )

    def select(self, names: Sequence[str]) -> np.ndarray:
        """``(T, len(names))`` columns picked by name; the error names the missing joint."""
        idx = []
        for n in names:
            try:
                idx.append(self.names.index(n))
            except ValueError:
                raise KeyError(f"joint {n!r} not in trajectory; joints are {list(self.names)}") from None
        return self.positions[:, idx]


@dataclass(frozen=True)
class Subtask:
    """A frame-level annotation inside an episode (Agibot ``label_info.action_config``).

    Attributes:
        start_frame: First frame (inclusive).
        end_frame: Last frame (inclusive).
        text: Natural-language description of the step.
        skill: Skill label, e.g. ``"Pick"``; empty when the source has none.
    """

    start_frame: int
    end_frame: int
    text: str
    skill: str = ""


@dataclass(frozen=True)
class SourceEpisode:
    """One episode of a source dataset: dual-arm end-effector trajectory, language and cameras.

    Attributes:
        episode_id: Identifier unique within the dataset, safe as a file name (``[A-Za-z0-9_.-]``).
        task_id: Task identifier (episodes of one task share it).
        timestamps: ``(T,)`` float64 seconds from the first frame, strictly increasing.
        ee_pos: ``(T, 2, 3)`` float64 end-effector positions in metres, hand axis ``[left, right]``,
            expressed in :attr:`frame`.
        ee_quat: ``(T, 2, 4)`` float64 unit quaternions ``(w, x, y, z)`` of the end-effector frames in
            :attr:`frame`.
        closure: ``(T, 2)`` float64 hand closure in ``[0, 1]``: 0 fully open, 1 fully closed.
        instruction: The language instruction for the whole episode.
        frame: Name of the frame positions are expressed in, e.g. ``"agibot_base"`` (source robot base)
            or ``"target_workspace"`` (target ground frame: origin on the floor below the target's
            pelvis at the start, x forward, z up). Rules for a source's frame:

            * It is one fixed frame for the whole episode (an inertial frame: the robot base at the first
              frame, a table, the world), never one that moves with the robot during the episode.
            * A source whose robot moves its base (walks, drives, lifts its torso) reports the hands in that
              fixed frame, so the base motion shows in the hand trajectories; the target then walks to follow
              (e.g. ``g1_hierarchical`` with a walking worker). Base poses may go in ``meta``.
            * Both hands are in the same frame; a source with two separately mounted arms places both bases
              in one frame first (the ``lerobot`` source's per-arm ``base``).
            * A source may emit ``"target_workspace"`` directly when it already knows where the target should
              put the hands; map it with the pass-through mapper ``identity``. Otherwise a
              :class:`~trajbooster.core.interfaces.WorkspaceMapper` for the source's frame name maps it; mappers
              refuse frames they do not know with an :class:`~trajbooster.core.errors.EpisodeError`.
            * The name is a plain string agreed between a source and its mapper; use ``<robot>_base`` for a
              robot's base frame.
        fps: Nominal frame rate in Hz.
        end_effector: ``"gripper"`` or ``"dexterous"``: what the source robot had.
        subtasks: Frame-level annotations.
        cameras: Lazily decoded camera streams by name (e.g. ``"head"``); decoding happens only when a
            stream is read.
        clipped: ``(T,)`` bool, True where a workspace mapping clipped the frame; None before mapping.
        meta: Extra per-episode data (source waist/head/base arrays, file paths); never needed by the
            core, except ``meta["warnings"]``: sentences about input accepted with a doubt (values
            clipped, a rate that differs), which the run records per episode and counts in its summary.
    """

    episode_id: str
    task_id: str
    timestamps: np.ndarray
    ee_pos: np.ndarray
    ee_quat: np.ndarray
    closure: np.ndarray
    instruction: str
    frame: str
    fps: float
    end_effector: str = "gripper"
    subtasks: tuple[Subtask, ...] = ()
    cameras: Mapping[str, VideoStream] = field(default_factory=dict)
    clipped: np.ndarray | None = None
    meta: Mapping[str, Any] = field(default_factory=dict)

    @property
    def num_frames(self) -> int:
        """Number of frames ``T``."""
        return int(self.timestamps.shape[0])

    @property
    def duration(self) -> float:
        """Duration in seconds (last timestamp minus first)."""
        return float(self.timestamps[-1] - self.timestamps[0]) if self.num_frames else 0.0

    def replace(self, **changes: Any) -> SourceEpisode:
        """A copy with some fields replaced."""
        from dataclasses import replace

        return replace(self, **changes)


@dataclass(frozen=True)
class TargetEpisode:
    """A retargeted episode of the target robot, at the source frame rate.

    Attributes:
        episode_id: Same id as the source episode it came from.
        task_id: Source task id.
        instruction: Source language instruction.
        fps: Frame rate in Hz (the source's).
        timestamps: ``(T,)`` float64 seconds.
        state: ``(T, S)`` float32 target robot state; columns described by :attr:`state_layout`.
        action: ``(T, A)`` float32 target action; columns described by :attr:`action_layout`.
        state_layout: Names and groups of the state columns.
        action_layout: Names and groups of the action columns.
        ee_target_pos: ``(T, 2, 3)`` wrist targets in the target workspace frame, metres.
        ee_target_quat: ``(T, 2, 4)`` wrist target orientations, ``(w, x, y, z)``.
        ee_pos: ``(T, 2, 3)`` achieved wrist positions in the same frame.
        ee_quat: ``(T, 2, 4)`` achieved wrist orientations.
        pos_err: ``(T, 2)`` position error per hand, metres.
        rot_err: ``(T, 2)`` rotation error per hand, ``2 * acos(|<q, q*>|)`` in radians.
        valid: ``(T,)`` bool per-frame validity.
        reason: Why the episode (or its first invalid frame) is invalid; None when all frames are valid.
        cameras: Source camera streams to export with the episode.
        extras: Further named ``(T, ...)`` arrays (e.g. commanded base velocity, pelvis pose).
    """

    episode_id: str
    task_id: str
    instruction: str
    fps: float
    timestamps: np.ndarray
    state: np.ndarray
    action: np.ndarray
    state_layout: Layout
    action_layout: Layout
    ee_target_pos: np.ndarray
    ee_target_quat: np.ndarray
    ee_pos: np.ndarray
    ee_quat: np.ndarray
    pos_err: np.ndarray
    rot_err: np.ndarray
    valid: np.ndarray
    reason: str | None = None
    cameras: Mapping[str, VideoStream] = field(default_factory=dict)
    extras: Mapping[str, np.ndarray] = field(default_factory=dict)

    @property
    def num_frames(self) -> int:
        """Number of frames ``T``."""
        return int(self.timestamps.shape[0])

    @property
    def ok(self) -> bool:
        """True when every frame is valid."""
        return bool(np.all(self.valid)) and self.reason is None


@dataclass(frozen=True)
class TrainReport:
    """What a policy training stage produced.

    Attributes:
        checkpoint: Path of the final checkpoint directory.
        steps: Optimiser steps run in this call (0 when resumed at the end).
        final_loss: Training loss averaged over the last logged window.
        metrics: Further scalar metrics.
        artifacts: Named files written (loss curve PNG/CSV, logs).
    """

    checkpoint: str
    steps: int
    final_loss: float
    metrics: Mapping[str, float] = field(default_factory=dict)
    artifacts: Mapping[str, str] = field(default_factory=dict)


@dataclass(frozen=True)
class TaskOutcome:
    """One closed-loop episode of a :class:`~trajbooster.core.interfaces.TaskSuite`.

    Attributes:
        task: Task name.
        layout_id: Identifies the layout (its seed), so runs can be compared episode by episode.
        bucket: Condition label (one of the suite's buckets).
        success: Judged from the physics state.
        fell: The robot fell.
        time_to_success: Time (s) from the episode's start to lasting success; None when it failed.
        duration: Simulated length of the episode (s).
        info: Further per-episode numbers (e.g. final distance to the goal, m).
        frames: ``(T, H, W, 3)`` uint8 head-camera frames when requested, else None.
    """

    task: str
    layout_id: str
    bucket: str
    success: bool
    fell: bool
    time_to_success: float | None
    duration: float
    info: Mapping[str, float] = field(default_factory=dict)
    frames: np.ndarray | None = None
