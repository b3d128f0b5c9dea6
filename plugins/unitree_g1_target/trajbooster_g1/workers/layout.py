"""Observation layouts of trained lower-body policies, as data.

A layout says what a policy file reads and writes: the frame terms in order with their scales, how many
frames are stacked (oldest first), the observed joints and their default angles, the joints the actions
drive and the action scale, and what the policy needs from the rest of the model (joints held fixed, its
control period, its command envelope and dead band). Shipped presets live in ``layouts/*.yaml`` beside this
module (``homie``, ``unitree_rl_gym_g1``, ``gr00t_wbc``); a config may give a preset name, a YAML file or an
inline mapping, and a plugin may add presets with :func:`register_layout`.

Frame terms (``name``: values, what they hold):

===================  ==========  ====================================================================
``command``          3           ``[vx, vy, vyaw]`` (m/s, m/s, rad/s) times ``scale`` (one or three values)
``height``           1           commanded pelvis height (m) times ``scale``
``orientation_cmd``  3           roll / pitch / yaw commands of the pelvis: always 0 here (rad)
``ang_vel``          3           pelvis IMU angular velocity (rad/s, pelvis frame) times ``scale``
``lin_vel``          3           pelvis linear velocity (m/s, pelvis frame) times ``scale``
``gravity``          3           projected gravity (unit, pelvis frame)
``joint_pos``        len(joints) ``(q - q0) * scale`` for :attr:`ObservationLayout.joints`
``joint_vel``        len(joints) ``qdot * scale`` for the same joints
``last_action``      len(action) the previous step's raw network outputs
``phase``            2           ``sin, cos`` of ``2 pi t / gait_period`` (t: time since the episode's reset)
===================  ==========  ====================================================================
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Literal

import numpy as np
import yaml
from pydantic import BaseModel, ConfigDict, Field, model_validator

from trajbooster_g1.robot import names

TermName = Literal["command", "height", "orientation_cmd", "ang_vel", "lin_vel", "gravity", "joint_pos",
                   "joint_vel", "last_action", "phase"]
PRESET_DIR = Path(__file__).parent / "layouts"


class Term(BaseModel):
    """One term of an observation frame (see the module table)."""

    model_config = ConfigDict(extra="forbid", frozen=True)
    name: TermName
    scale: float | tuple[float, ...] = 1.0


class ObservationLayout(BaseModel):
    """What a trained lower-body policy reads and writes, and what it needs from the rest of the model.

    Attributes:
        terms: Frame terms in order.
        history: Frames stacked, oldest first (``history * frame_dim`` network inputs).
        history_init: ``zeros`` (the history starts empty after a reset) or ``repeat`` (the first frame fills it).
        joints: Observed joints, in the order the policy reads them.
        action_joints: Joints the actions drive, in the policy's output order: the 12 legs, optionally the waist.
        action_scale: ``target = q0 + action_scale * action`` (one value or one per action joint).
        default_angles: ``q0`` by joint name; joints not listed take the G1 defaults (``names.DEFAULT_ANGLES``).
        held_joints: Joints the rest of the model must leave alone: locked in training (HOMIE: waist roll and
            pitch) or driven by the policy itself; ``g1_hierarchical`` takes them out of the arm IK.
        control_dt: Control period the policy was trained at (s).
        vx, vy, vyaw, height: Command ranges it was trained on (m/s, m/s, rad/s, m).
        dead_band: ``(vx, vy, vyaw)`` magnitudes below which the policy does not move (0: none known); a
            calibration (``g1-calibrate-worker``) measures them for one policy file.
        height_offset: Achieved minus commanded pelvis height at rest (m), when known.
        switch_norm: With two policy files (balance / walk): the walk policy runs where ``|(vx, vy, vyaw)|``
            reaches this, the balance policy below; None: one file.
        gait_period: Period of the ``phase`` term (s).
        trained_mass: Robot mass the policy was trained with (kg), when known: a mismatch is warned about.
        trained_joints: Joints the training robot had (None: the full 29-DoF G1), for the same warning.
        note: What the layout is and where its facts come from.
    """

    model_config = ConfigDict(extra="forbid", frozen=True)
    terms: tuple[Term, ...]
    history: int = Field(1, ge=1)
    history_init: Literal["zeros", "repeat"] = "zeros"
    joints: tuple[str, ...]
    action_joints: tuple[str, ...] = names.LEG_JOINTS
    action_scale: float | tuple[float, ...] = 0.25
    default_angles: dict[str, float] = Field(default_factory=dict)
    held_joints: tuple[str, ...] = ()
    control_dt: float = Field(0.02, gt=0)
    vx: tuple[float, float] = (0.0, 0.0)
    vy: tuple[float, float] = (0.0, 0.0)
    vyaw: tuple[float, float] = (0.0, 0.0)
    height: tuple[float, float] = (names.NOMINAL_PELVIS_HEIGHT, names.NOMINAL_PELVIS_HEIGHT)
    dead_band: tuple[float, float, float] = (0.0, 0.0, 0.0)
    height_offset: float = 0.0
    switch_norm: float | None = Field(None, gt=0)
    gait_period: float = Field(0.8, gt=0)
    trained_mass: float | None = Field(None, gt=0)
    trained_joints: tuple[str, ...] | None = None
    note: str = ""

    @model_validator(mode="after")
    def _check(self) -> ObservationLayout:
        body = set(names.BODY_JOINTS)
        for field in ("joints", "action_joints", "held_joints"):
            unknown = [j for j in getattr(self, field) if j not in body]
            if unknown:
                raise ValueError(f"layout.{field}: {unknown} are not G1 body joints")
        legs_waist = set(names.LEG_JOINTS + names.WAIST_JOINTS)
        if not set(names.LEG_JOINTS) <= set(self.action_joints) or not set(self.action_joints) <= legs_waist:
            raise ValueError(f"layout.action_joints must hold the 12 leg joints and at most the waist, got "
                             f"{list(self.action_joints)}")
        both = set(self.held_joints) & set(self.action_joints) - set(names.WAIST_JOINTS)
        if both:
            raise ValueError(f"layout: {sorted(both)} are both held and driven by the actions")
        unknown = set(self.default_angles) - body
        if unknown:
            raise ValueError(f"layout.default_angles: {sorted(unknown)} are not G1 body joints")
        if isinstance(self.action_scale, tuple) and len(self.action_scale) != len(self.action_joints):
            raise ValueError(f"layout.action_scale has {len(self.action_scale)} values for "
                             f"{len(self.action_joints)} action joints")
        for t in self.terms:
            n = self.term_size(t.name)
            if isinstance(t.scale, tuple) and len(t.scale) not in (1, n):
                raise ValueError(f"layout term {t.name!r}: {len(t.scale)} scales for {n} values")
        return self

    def term_size(self, name: str) -> int:
        """Values of one term in a frame."""
        return {"command": 3, "height": 1, "orientation_cmd": 3, "ang_vel": 3, "lin_vel": 3, "gravity": 3,
                "joint_pos": len(self.joints), "joint_vel": len(self.joints),
                "last_action": len(self.action_joints), "phase": 2}[name]

    @property
    def frame_dim(self) -> int:
        """Values per frame."""
        return sum(self.term_size(t.name) for t in self.terms)

    @property
    def input_dim(self) -> int:
        """Network inputs per environment (``history * frame_dim``)."""
        return self.history * self.frame_dim

    def q0(self, joints: tuple[str, ...]) -> np.ndarray:
        """Default angles of ``joints`` (rad)."""
        return np.array([self.default_angles.get(j, names.DEFAULT_ANGLES.get(j, 0.0)) for j in joints])

    def action_scales(self) -> np.ndarray:
        """``(len(action_joints),)`` action scale."""
        return np.broadcast_to(np.asarray(self.action_scale, float), (len(self.action_joints),)).copy()


_EXTRA: dict[str, ObservationLayout] = {}


def register_layout(name: str, layout: ObservationLayout | dict[str, Any]) -> None:
    """Add a named layout preset (a plugin calls this from its registration hook).

    Raises:
        ValueError: the name is a shipped preset or already registered with a different layout.
    """
    layout = layout if isinstance(layout, ObservationLayout) else ObservationLayout.model_validate(layout)
    if name in preset_names() and (name not in _EXTRA or _EXTRA[name] != layout):
        raise ValueError(f"layout preset {name!r} already exists")
    _EXTRA[name] = layout


def preset_names() -> list[str]:
    """Names of the shipped and registered layout presets."""
    return sorted({p.stem for p in PRESET_DIR.glob("*.yaml")} | set(_EXTRA))


def preset(name: str) -> ObservationLayout:
    """A layout preset by name; the error lists the known ones."""
    if name in _EXTRA:
        return _EXTRA[name]
    path = PRESET_DIR / f"{name}.yaml"
    if not path.is_file():
        raise ValueError(f"unknown layout preset {name!r}; known: {', '.join(preset_names())}")
    return load_layout_file(path)


def load_layout_file(path: Path) -> ObservationLayout:
    """A layout from a YAML (or JSON) file; errors name the file."""
    try:
        data = yaml.safe_load(Path(path).read_text())
        return ObservationLayout.model_validate(data)
    except (OSError, yaml.YAMLError, ValueError) as exc:
        raise ValueError(f"{path}: not a valid observation layout: {exc}") from exc


def resolve_layout(spec: str | Path | dict[str, Any] | ObservationLayout) -> ObservationLayout:
    """A preset name, a layout file path or a mapping -> :class:`ObservationLayout`."""
    if isinstance(spec, ObservationLayout):
        return spec
    if isinstance(spec, dict):
        return ObservationLayout.model_validate(spec)
    s = str(spec)
    if s.endswith((".yaml", ".yml", ".json")):
        return load_layout_file(Path(s))
    return preset(s)


def _csv(value: str) -> list[str]:
    return [v.strip() for v in value.split(",") if v.strip()]


def layout_from_metadata(meta: dict[str, str], base: ObservationLayout) -> ObservationLayout:
    """``base`` with the joints, default angles and action scale written into a policy file's metadata.

    Keys read (as training frameworks such as mjlab write them, comma-separated lists): ``joint_names``
    (observed joints, in order), ``default_joint_pos`` (their default angles), ``action_scale`` (one value or
    one per joint) and ``action_joint_names`` (when the actions drive other joints than ``joint_names``; else
    the leg and waist joints of ``joint_names``, in that order). Joint names are matched as G1 URDF names
    with or without the ``_joint`` suffix. Keys that are absent keep ``base``'s values.

    Raises:
        ValueError: a joint name is not a G1 joint, or the lists disagree in length.
    """
    body = set(names.BODY_JOINTS)

    def joint(n: str) -> str:
        for cand in (n, f"{n}_joint"):
            if cand in body:
                return cand
        raise ValueError(f"policy metadata names joint {n!r}, which is not a G1 joint")

    upd: dict[str, Any] = {}
    joints = tuple(joint(n) for n in _csv(meta["joint_names"])) if "joint_names" in meta else base.joints
    if "joint_names" in meta:
        upd["joints"] = joints
    if "action_joint_names" in meta:
        upd["action_joints"] = tuple(joint(n) for n in _csv(meta["action_joint_names"]))
    elif "joint_names" in meta:
        upd["action_joints"] = tuple(j for j in joints if j in names.LEG_JOINTS + names.WAIST_JOINTS)
    if "default_joint_pos" in meta:
        vals = [float(v) for v in _csv(meta["default_joint_pos"])]
        if len(vals) != len(joints):
            raise ValueError(f"policy metadata: {len(vals)} default_joint_pos for {len(joints)} joint_names")
        upd["default_angles"] = dict(zip(joints, vals, strict=True))
    if "action_scale" in meta:
        vals = [float(v) for v in _csv(meta["action_scale"])]
        acts = upd.get("action_joints", base.action_joints)
        if len(vals) == 1:
            upd["action_scale"] = vals[0]
        elif len(vals) == len(joints):  # one per observed joint: keep the action joints' values
            upd["action_scale"] = tuple(vals[joints.index(j)] for j in acts)
        elif len(vals) == len(acts):
            upd["action_scale"] = tuple(vals)
        else:
            raise ValueError(f"policy metadata: {len(vals)} action_scale values for {len(acts)} action joints")
    return ObservationLayout.model_validate(base.model_dump() | upd)
