"""Worker ``policy_file``: a trained HOMIE-layout lower-body policy from ONNX or TorchScript.

No trained weights ship with this package; the worker is for users who have one. The file is checked on
load: its input must take ``(B, 456)`` float32 (the observation of :mod:`.homie_obs`) and its output must be
``(B, 12)`` leg actions; the joint targets are ``q0 + action_scale * a`` for the legs in Unitree order.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import ClassVar, Literal

import numpy as np
from pydantic import Field

from trajbooster.core.config import ComponentConfig
from trajbooster_g1.robot import names
from trajbooster_g1.sim.observation import Observation
from trajbooster_g1.workers.base import CommandLimits, WorkerBase, WorkerOutput
from trajbooster_g1.workers.homie_obs import NUM_ACTIONS, HomieObservation


class PolicyFileWorkerConfig(ComponentConfig):
    """A trained policy file and how its observation is scaled."""

    type: Literal["policy_file"] = "policy_file"
    path: Path = Field(description="ONNX (.onnx) or TorchScript (.pt/.pth/.jit) policy file")
    format: Literal["auto", "onnx", "torchscript"] = "auto"
    history: int = Field(6, ge=1, description="frames stacked in the observation")
    yaw_scale: float = Field(0.5, gt=0, description="scale of the yaw command (0.5 worked; 0.25 did not)")
    action_scale: float = Field(0.25, gt=0, description="target = q0 + action_scale * action")
    history_init: Literal["zeros", "repeat"] = "zeros"
    vx: tuple[float, float] = (-0.8, 1.2)
    vy: tuple[float, float] = (-0.5, 0.5)
    vyaw: tuple[float, float] = (-0.8, 0.8)
    height: tuple[float, float] = (0.24, 0.74)


class PolicyFileWorker(WorkerBase):
    """Runs a trained HOMIE-layout worker policy (ONNX via onnxruntime, or TorchScript)."""

    capabilities: ClassVar[frozenset[str]] = frozenset({"walk", "turn", "squat"})

    def __init__(self, config: PolicyFileWorkerConfig):
        super().__init__(config)
        self._limits = CommandLimits(vx=config.vx, vy=config.vy, vyaw=config.vyaw, height=config.height)
        self.check_capabilities(self._limits, self.capabilities)
        self.input_dim = config.history * 76
        self._run = _load(Path(config.path), config.format, self.input_dim)
        self.q0 = names.default_pose(self.joint_names)
        self.buffer = HomieObservation(1, config.history, config.yaw_scale, config.history_init)

    @classmethod
    def check_config(cls, config: PolicyFileWorkerConfig) -> list[tuple[str, str]]:
        if not Path(config.path).is_file():
            return [("path", f"file not found: {config.path}")]
        return []

    @property
    def command_limits(self) -> CommandLimits:
        return self._limits

    def reset(self, num_envs: int, env_ids: Sequence[int] | None = None, obs: Observation | None = None) -> None:
        if self.buffer.frames.shape[0] != num_envs:
            c = self.config
            self.buffer = HomieObservation(num_envs, c.history, c.yaw_scale, c.history_init)
        else:
            self.buffer.reset(env_ids)

    def observation(self, obs: Observation, command: np.ndarray) -> np.ndarray:
        """Push one frame and return the ``(N, 456)`` network input (exposed for inspection and tests)."""
        if self.buffer.frames.shape[0] != obs.num_envs:
            raise RuntimeError(f"worker was reset for {self.buffer.frames.shape[0]} envs, got {obs.num_envs}")
        return self.buffer.push(obs, command)

    def _act(self, obs: Observation, command: np.ndarray, dt: float) -> WorkerOutput:
        x = self.observation(obs, command)
        a = self._run(x)
        self.buffer.last_action[:] = a
        return WorkerOutput(self.q0 + self.config.action_scale * a.astype(np.float64))


def _load(path: Path, fmt: str, input_dim: int):
    """A function ``(B, input_dim) float32 -> (B, 12) float32`` for the policy file, shape-checked."""
    if not path.is_file():
        raise FileNotFoundError(f"worker policy file not found: {path}")
    if fmt == "auto":
        fmt = "onnx" if path.suffix.lower() == ".onnx" else "torchscript"
    if fmt == "onnx":
        import onnxruntime as ort

        sess = ort.InferenceSession(str(path), providers=["CPUExecutionProvider"])
        ins, outs = sess.get_inputs(), sess.get_outputs()
        if len(ins) != 1:
            raise ValueError(f"{path}: expected one input, the model has {[i.name for i in ins]}")
        shape = ins[0].shape
        if len(shape) != 2 or (isinstance(shape[1], int) and shape[1] != input_dim):
            raise ValueError(f"{path}: input {ins[0].name!r} has shape {shape}, expected [B, {input_dim}]")
        name, out_name = ins[0].name, outs[0].name

        def run(x: np.ndarray) -> np.ndarray:
            return sess.run([out_name], {name: x.astype(np.float32)})[0]
    else:
        import torch

        module = torch.jit.load(str(path), map_location="cpu")
        module.eval()

        def run(x: np.ndarray) -> np.ndarray:
            with torch.inference_mode():
                return module(torch.from_numpy(x.astype(np.float32))).numpy()
    for b in (1, 2):
        try:
            y = np.asarray(run(np.zeros((b, input_dim), np.float32)))
        except Exception as exc:  # onnxruntime / torch raise their own types for shape mismatches
            raise ValueError(f"{path}: the policy does not accept a ({b}, {input_dim}) input: {exc}") from exc
        if y.shape != (b, NUM_ACTIONS):
            raise ValueError(f"{path}: output shape {y.shape} for a ({b}, {input_dim}) input, "
                             f"expected ({b}, {NUM_ACTIONS})")
    return run
