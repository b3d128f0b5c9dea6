"""Worker ``policy_file``: a trained lower-body policy from ONNX or TorchScript, any observation layout.

No trained weights ship with this package; the worker is for users who have one. What the file reads and
writes is an :class:`~.layout.ObservationLayout` (a preset, a YAML file or an inline mapping; ``homie`` by
default), updated from the ONNX metadata when the file carries joint names / default angles / action scale.
The file is checked on load: input ``(B, input_dim)`` float32, output ``(B, len(action_joints))``; the joint
targets are ``q0 + action_scale * a``. Recurrent policies keep one memory per environment
(:mod:`.runtime`). The worker declares what it needs (held joints, control period, dead band, height
offset: :class:`~.base.WorkerNeeds`), and ``g1_hierarchical`` applies it.
"""

from __future__ import annotations

import logging
from collections.abc import Sequence
from functools import lru_cache
from pathlib import Path
from typing import Any, ClassVar, Literal

import numpy as np
from pydantic import Field

from trajbooster.core.config import ComponentConfig
from trajbooster_g1.robot import names
from trajbooster_g1.sim.observation import Observation
from trajbooster_g1.workers.base import CommandLimits, WorkerBase, WorkerNeeds, WorkerOutput
from trajbooster_g1.workers.calibration import load_calibration
from trajbooster_g1.workers.frames import FrameHistory
from trajbooster_g1.workers.layout import ObservationLayout, layout_from_metadata, resolve_layout
from trajbooster_g1.workers.runtime import PolicyRunner

log = logging.getLogger(__name__)


class PolicyFileWorkerConfig(ComponentConfig):
    """A trained policy file, its observation layout and how it runs."""

    type: Literal["policy_file"] = "policy_file"
    path: Path = Field(description="ONNX (.onnx) or TorchScript (.pt/.pth/.jit) policy file; with walk_path: the "
                                   "balance policy")
    walk_path: Path | None = Field(None, description="the walk policy of a balance / walk pair (layout.switch_norm "
                                                     "picks per environment)")
    format: Literal["auto", "onnx", "torchscript"] = Field("auto", description="file format; auto: by the suffix "
                                                                    "(.onnx, else TorchScript)")
    layout: str | dict[str, Any] = Field("homie", description="observation layout: a preset (homie, "
                                         "unitree_rl_gym_g1, gr00t_wbc), a .yaml file or an inline mapping")
    layout_from_metadata: bool = Field(True, description="take joint names, default angles and action scale from "
                                                         "the ONNX metadata when the file has them")
    history_init: Literal["zeros", "repeat"] | None = Field(None, description="override of the layout's")
    threads: int = Field(1, ge=0, description="intra-op inference threads (0: the cores this process may use). "
                                              "1 by default: the simulation uses the other cores; on 2 cores "
                                              "onnxruntime's default "
                                              "made the retarget stage 1.8x slower with identical results "
                                              "(benchmarks/policy_file_threads.py)")
    state_names: Literal["auto"] | tuple[str, ...] = Field(
        "auto", description="TorchScript attributes holding recurrent memory (auto: hidden_state, cell_state, ...)")
    vx: tuple[float, float] | None = Field(None, description="command range override (m/s); None: the layout's")
    vy: tuple[float, float] | None = Field(None, description="command range override (m/s); None: the layout's")
    vyaw: tuple[float, float] | None = Field(None, description="command range override (rad/s); None: the layout's")
    height: tuple[float, float] | None = Field(None, description="pelvis height range override (m); None: the "
                                                                  "layout's")
    calibration: Path | None = Field(None, description="g1-calibrate-worker output: its dead band and height "
                                                       "offset replace the layout's")


@lru_cache(maxsize=32)
def _metadata(path: str, mtime: float) -> dict[str, str]:
    import onnx

    return {p.key: p.value for p in onnx.load(path, load_external_data=False).metadata_props}


def layout_of(config: PolicyFileWorkerConfig) -> ObservationLayout:
    """The effective layout of a config: preset / file / mapping, ONNX metadata, overrides."""
    lay = resolve_layout(config.layout)
    path = Path(config.path)
    is_onnx = config.format == "onnx" or (config.format == "auto" and path.suffix.lower() == ".onnx")
    if config.layout_from_metadata and is_onnx and path.is_file():
        meta = _metadata(str(path), path.stat().st_mtime)
        if any(k in meta for k in ("joint_names", "default_joint_pos", "action_scale", "action_joint_names")):
            lay = layout_from_metadata(meta, lay)
    upd = {k: getattr(config, k) for k in ("vx", "vy", "vyaw", "height", "history_init")
           if getattr(config, k) is not None}
    if config.calibration is not None and Path(config.calibration).is_file():
        cal = load_calibration(config.calibration)
        upd |= {"dead_band": cal.dead_band, "height_offset": cal.height_offset}
    return ObservationLayout.model_validate(lay.model_dump() | upd) if upd else lay


@lru_cache(maxsize=1)
def _robot_mass() -> float:
    from trajbooster_g1.robot.mj_model import MjModelOptions, compiled_model

    return float(compiled_model(MjModelOptions()).body_mass.sum())


def mismatch_warnings(layout: ObservationLayout) -> tuple[str, ...]:
    """What about this robot the policy never saw in training (mass, joint set)."""
    out = []
    if layout.trained_mass is not None and abs(_robot_mass() - layout.trained_mass) > 0.03 * layout.trained_mass:
        out.append(f"the policy was trained on a {layout.trained_mass:.1f} kg robot; this G1 with Dex-3 hands weighs "
                   f"{_robot_mass():.1f} kg")
    if layout.trained_joints is not None:
        rigid = [j for j in names.BODY_JOINTS if j not in layout.trained_joints]
        if rigid:
            out.append(f"the policy was trained on a {len(layout.trained_joints)}-DoF G1 with {len(rigid)} joints rigid "
                       f"(upper body); here they move ({', '.join(rigid[:3])}, ...)")
    if out:
        out.append("falls from this mismatch are the policy's property (they happen in its authors' simulator too), "
                   "not a retargeting error")
    return tuple(out)


class PolicyFileWorker(WorkerBase):
    """Runs a trained lower-body policy file (ONNX via onnxruntime, or TorchScript), any observation layout."""

    capabilities: ClassVar[frozenset[str]] = frozenset({"walk", "turn", "squat"})

    def __init__(self, config: PolicyFileWorkerConfig):
        super().__init__(config)
        self.layout = lay = layout_of(config)
        self.joint_names = lay.action_joints
        self._limits = CommandLimits(vx=lay.vx, vy=lay.vy, vyaw=lay.vyaw, height=lay.height, dead_band=lay.dead_band)
        stand = names.NOMINAL_PELVIS_HEIGHT
        self.capabilities = frozenset(
            c for c, on in (("walk", lay.vx != (0, 0) or lay.vy != (0, 0)), ("turn", lay.vyaw != (0, 0)),
                            ("squat", lay.height[0] < stand - 0.05)) if on)
        self.check_capabilities(self._limits, self.capabilities)
        if lay.switch_norm is not None and config.walk_path is None:
            raise ValueError(f"layout has a balance / walk switch (switch_norm {lay.switch_norm}): give the walk "
                             f"policy as walk_path")
        paths = [Path(config.path)] + ([Path(config.walk_path)] if config.walk_path is not None else [])
        self.runners = [PolicyRunner(p, config.format, config.threads, config.state_names) for p in paths]
        for r in self.runners:
            r.check(lay.input_dim, len(lay.action_joints))
        self.q0 = lay.q0(lay.action_joints)
        self.scale = lay.action_scales()
        self.buffer = FrameHistory(lay, 1)
        for r in self.runners:
            r.reset(1)
        for w in self.needs.warnings:
            log.warning("%s: %s", config.path, w)

    @classmethod
    def check_config(cls, config: PolicyFileWorkerConfig) -> list[tuple[str, str]]:
        problems = []
        for field in ("path", "walk_path", "calibration"):
            p = getattr(config, field)
            if p is not None and not Path(p).is_file():
                # run configs resolve relative paths against the working directory, not the YAML's folder
                where = "" if Path(p).is_absolute() else f" (relative to the working directory {Path.cwd()})"
                problems.append((field, f"file not found: {p}{where}"))
        try:
            lay = layout_of(config)
        except (ValueError, OSError) as exc:
            return problems + [("layout", str(exc))]
        if lay.switch_norm is not None and config.walk_path is None:
            problems.append(("walk_path", f"the layout switches balance / walk at a command norm of "
                                          f"{lay.switch_norm}: give the walk policy file"))
        return problems

    @classmethod
    def declared_needs(cls, config: PolicyFileWorkerConfig) -> WorkerNeeds:
        lay = layout_of(config)
        return WorkerNeeds(held_joints=lay.held_joints, control_dt=lay.control_dt, height_offset=lay.height_offset,
                           warnings=mismatch_warnings(lay))

    @property
    def command_limits(self) -> CommandLimits:
        return self._limits

    def reset(self, num_envs: int, env_ids: Sequence[int] | None = None, obs: Observation | None = None) -> None:
        if self.buffer.num_envs != num_envs:
            self.buffer = FrameHistory(self.layout, num_envs)
        else:
            self.buffer.reset(env_ids)
        for r in self.runners:
            r.reset(num_envs, env_ids)

    def observation(self, obs: Observation, command: np.ndarray) -> np.ndarray:
        """Push one frame and return the ``(N, input_dim)`` network input (exposed for inspection and tests)."""
        if self.buffer.num_envs != obs.num_envs:
            raise RuntimeError(f"worker was reset for {self.buffer.num_envs} envs, got {obs.num_envs}")
        return self.buffer.push(obs, command)

    def _act(self, obs: Observation, command: np.ndarray, dt: float) -> WorkerOutput:
        x = self.observation(obs, command)
        if len(self.runners) == 1:
            a = self.runners[0](x)
        else:  # balance below the switch norm, walk from it (each env keeps its own memory in both)
            walk = np.linalg.norm(command[:, :3], axis=1) >= self.layout.switch_norm
            a = np.empty((len(x), len(self.joint_names)), np.float32)
            for runner, sel in ((self.runners[0], ~walk), (self.runners[1], walk)):
                ids = np.flatnonzero(sel)
                if len(ids):
                    a[ids] = runner(x[ids], ids)
        self.buffer.last_action[:] = a
        return WorkerOutput(self.q0 + self.scale * a.astype(np.float64))
