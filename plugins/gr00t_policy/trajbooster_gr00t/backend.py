"""``gr00t_flow``: the PolicyBackend built on lerobot's GR00T N1.5 flow-matching action head."""

from __future__ import annotations

import logging
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any, ClassVar

import numpy as np
import torch

from trajbooster.core.types import TrainReport
from trajbooster_gr00t import checkpoint
from trajbooster_gr00t.augment import ImageTransform
from trajbooster_gr00t.backbones.base import Backbone
from trajbooster_gr00t.checks import Gr00tFlowChecks, width_problems
from trajbooster_gr00t.config import Gr00tFlowConfig
from trajbooster_gr00t.data import STATE_KEY, DataSpec, as_numpy, image_key
from trajbooster_gr00t.model import FlowPolicyModel
from trajbooster_gr00t.normalize import pad_last
from trajbooster_gr00t.presets import MAX_ACTION_DIM, MAX_STATE_DIM, PRESETS

log = logging.getLogger(__name__)


def resolve_device(name: str) -> torch.device:
    """``"auto"`` -> CUDA when available, else CPU."""
    if name == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    if name == "cuda" and not torch.cuda.is_available():
        raise RuntimeError("device 'cuda' requested but torch sees no CUDA device")
    return torch.device(name)


class Gr00tFlowPolicy(Gr00tFlowChecks):
    """GR00T N1.5 flow-matching action head (lerobot) over a registered vision-language backbone.

    Predicts ``(B, horizon, A)`` chunks in physical units from LeRobot-style observations. States are
    min-max normalised to ``[-1, 1]`` and zero-padded to 64, actions likewise to 32, with the statistics
    of the training dataset stored in the checkpoint. Wider actions fit when their constant columns leave at
    most 32 varying ones (:attr:`DataSpec.action_slots`).
    """

    capabilities: ClassVar[frozenset[str]] = frozenset({"trainable"})

    def __init__(self, config: Gr00tFlowConfig):
        super().__init__(config)
        self.config: Gr00tFlowConfig = config
        self.spec: DataSpec | None = None
        self.model: FlowPolicyModel | None = None
        self.device = resolve_device(config.device)
        self._scene_memory: torch.Tensor | None = None   # (B, D) read-out per batch row, from its frame 0

    # construction ------------------------------------------------------------------------------
    @property
    def action_horizon(self) -> int:
        """Steps per predicted chunk (16 by default)."""
        return self.config.action_horizon

    @property
    def state_names(self) -> tuple[str, ...] | None:
        """State channel names of the data it was trained on (None before training or loading)."""
        return tuple(self.spec.state_names) if self.spec is not None else None

    @property
    def action_names(self) -> tuple[str, ...] | None:
        """Action channel names it predicts (None before training or loading)."""
        return tuple(self.spec.action_names) if self.spec is not None else None

    def backbone_component(self) -> Backbone:
        """The configured backbone component."""
        from trajbooster.core.plugins import get_registry

        return get_registry().create("gr00t.backbone", self.config.backbone)

    def build_model(self) -> FlowPolicyModel:
        """A freshly initialised model for this config (seeded with ``config.seed``)."""
        preset = PRESETS[self.config.preset]
        with torch.random.fork_rng(devices=[]):
            torch.manual_seed(self.config.seed)
            vl = self.backbone_component().build(preset.vl_dim, self.config.cameras, self.config.image_size)
            model = FlowPolicyModel(vl, preset, self.config.action_horizon, self.config.num_inference_steps)
        return model.to(self.device)

    def setup(self, spec: DataSpec) -> None:
        """Adopt a data spec and build the model if there is none yet.

        Raises:
            ValueError: the state or action is wider than the head's 64 / 32 dimensions.
        """
        problems = width_problems(spec.state.dim, spec.action.dim, varying=len(spec.action_slots)
                                  if spec.action.dim > MAX_ACTION_DIM else None)
        clock_slots = 1 + 2 * self.config.clock_bands if self.config.clock_s is not None else 0
        scene_slots = spec.scene.dim if spec.scene is not None else 0
        if self.scene_start(spec) + scene_slots + clock_slots > MAX_STATE_DIM:
            problems.append(f"{scene_slots} scene and {clock_slots} clock slots (clock_s with {self.config.clock_bands} "
                            f"clock_bands) do not fit beside the state's {spec.state.dim} of {MAX_STATE_DIM}")
        if problems:
            raise ValueError("; ".join(problems))
        self.spec = spec
        if self.model is None:
            self.model = self.build_model()
        self.model.set_scene_head(scene_slots, self.config.seed + 1)
        self._scene_memory = None

    def _require(self) -> tuple[FlowPolicyModel, DataSpec]:
        if self.model is None or self.spec is None:
            raise RuntimeError("gr00t_flow policy has no weights or statistics yet: call train() or load() first")
        return self.model, self.spec

    # tensors ------------------------------------------------------------------------------------
    def embodiment(self, batch: int) -> torch.Tensor:
        """``(B,)`` embodiment ids."""
        return torch.full((batch,), self.config.embodiment_id, dtype=torch.long, device=self.device)

    def norm_state(self, state: torch.Tensor) -> torch.Tensor:
        """Raw ``(B, S)`` -> normalised, padded ``(B, 64)``."""
        _, spec = self._require()
        return pad_last(spec.state.normalize(state), MAX_STATE_DIM, STATE_KEY)

    def scene_start(self, spec: DataSpec) -> int:
        """First state slot of the scene: after the state, or 0 with ``state_dropout`` 1 (the state is never
        read, so its slots are free)."""
        return 0 if self.config.state_dropout >= 1.0 else spec.state.dim

    def norm_scene(self, scene: torch.Tensor) -> torch.Tensor:
        """Raw ``(B, D)`` scene -> normalised ``[-1, 1]``."""
        _, spec = self._require()
        return spec.scene.normalize(scene)

    def add_scene(self, state_n: torch.Tensor, scene_n: torch.Tensor | None) -> torch.Tensor:
        """``state_n`` ``(B, 64)`` with the normalised scene ``(B, D)`` from :meth:`scene_start` on; unchanged for
        a policy without a scene.

        Raises:
            ValueError: the policy reads a scene and none was given.
        """
        _, spec = self._require()
        if spec.scene is None:
            return state_n
        if scene_n is None:
            raise ValueError(f"this gr00t_flow policy reads a scene ({spec.scene_key}): give its estimate")
        out = state_n.clone()
        start = self.scene_start(spec)
        out[:, start:start + spec.scene.dim] = scene_n.clamp(-1.0, 1.0).to(out.dtype)
        return out

    def scene_from_observation(self, observation: Mapping[str, Any], images: torch.Tensor, texts: list[str],
                               frames: torch.Tensor | None) -> torch.Tensor | None:
        """Normalised ``(B, D)`` scene for :meth:`predict`: ``observation[scene_key]`` when the caller gives it
        (e.g. the true layout), else the read-out of each row's first frame, made when the row's
        ``frame_index`` is 0 and remembered for its later queries. None for a policy without a scene.

        Raises:
            ValueError: a row's first query is not at frame_index 0 (its first frame was never seen).
        """
        model, spec = self._require()
        if spec.scene is None:
            return None
        if spec.scene_key in observation:
            given = torch.as_tensor(np.asarray(observation[spec.scene_key], np.float32), device=self.device)
            if given.shape != (len(texts), spec.scene.dim):
                raise ValueError(f"{spec.scene_key} must be (B={len(texts)}, {spec.scene.dim}), got {tuple(given.shape)}")
            return self.norm_scene(given)
        if frames is None:
            raise ValueError(f"this gr00t_flow policy reads the scene ({spec.scene_key}) off each episode's first "
                             "frame: the observation needs 'frame_index' (or the scene itself)")
        fresh = frames.reshape(-1) == 0
        memory = self._scene_memory
        if memory is None or len(memory) != len(texts):
            if not bool(fresh.all()):
                raise ValueError(f"this gr00t_flow policy reads the scene ({spec.scene_key}) at frame_index 0; rows "
                                 f"{torch.nonzero(~fresh).flatten().tolist()} start at a later frame")
            memory = torch.zeros((len(texts), spec.scene.dim), device=self.device)
        if bool(fresh.any()):
            model.eval()
            with torch.no_grad():
                memory = memory.clone()
                memory[fresh] = model.read_scene(images[fresh], [t for t, f in zip(texts, fresh.tolist(), strict=True)
                                                                 if f])
        self._scene_memory = memory
        return memory

    def add_clock(self, state_n: torch.Tensor, frame_index: torch.Tensor | None) -> torch.Tensor:
        """``state_n`` ``(B, 64)`` with the episode clock (``clock_s``) in its last slot and its ``clock_bands``
        sine / cosine pairs before it; unchanged without a clock.

        Raises:
            ValueError: ``clock_s`` is set and no ``frame_index`` was given.
        """
        if self.config.clock_s is None:
            return state_n
        if frame_index is None:
            raise ValueError("this gr00t_flow policy reads an episode clock (clock_s): the observation needs "
                             "'frame_index' (frames since the episode's first)")
        _, spec = self._require()
        seconds = torch.as_tensor(frame_index, device=state_n.device).reshape(-1).to(state_n.dtype) / spec.fps
        out = state_n.clone()
        clock = 2.0 * (seconds / self.config.clock_s).clamp(0.0, 1.0) - 1.0
        out[:, -1] = clock
        bands = self.config.clock_bands
        if bands:
            phase = torch.pi * clock[:, None] * (2.0 ** torch.arange(bands, device=clock.device, dtype=clock.dtype))
            out[:, -1 - 2 * bands:-1] = torch.stack([phase.sin(), phase.cos()], dim=-1).reshape(len(clock), 2 * bands)
        return out

    def norm_action(self, action: torch.Tensor, is_pad: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Raw ``(B, H, A)`` and ``(B, H)`` pad flags -> padded normalised action and loss mask ``(B, H, 32)``."""
        _, spec = self._require()
        slots = spec.action_slots
        a = pad_last(spec.action.normalize(action)[..., torch.as_tensor(slots, device=action.device)],
                     MAX_ACTION_DIM, "action")
        mask = torch.zeros_like(a)
        mask[..., : len(slots)] = 1.0
        return a, mask * (~is_pad.bool()).unsqueeze(-1).to(a.dtype)

    def images_from_observation(self, observation: Mapping[str, Any], batch: int) -> torch.Tensor:
        """``(B, K, 3, h, w)`` float images from ``observation.images.<camera>`` ``(B, H, W, 3)`` uint8."""
        tf = ImageTransform(self.config.image_size, train=False)
        out = []
        for cam in self.config.cameras:
            key = image_key(cam)
            if key not in observation:
                raise KeyError(f"observation lacks {key!r} (cameras: {list(self.config.cameras)})")
            img = torch.as_tensor(np.asarray(observation[key]))
            if img.ndim != 4 or img.shape[0] != batch or img.shape[-1] != 3:
                raise ValueError(f"{key} must be (B={batch}, H, W, 3) uint8, got {tuple(img.shape)}")
            if img.dtype != torch.uint8:
                raise ValueError(f"{key} must be uint8, got {img.dtype}")
            out.append(tf(img.to(self.device).permute(0, 3, 1, 2).float() / 255.0))
        return torch.stack(out, dim=1)

    # inference -----------------------------------------------------------------------------------
    def predict_normalized(self, images: torch.Tensor, texts: list[str], state_raw: torch.Tensor,
                           seed: int | None = None, frame_index: torch.Tensor | None = None,
                           scene_n: torch.Tensor | None = None) -> torch.Tensor:
        """``(B, H, A)`` normalised chunks from prepared tensors (used by predict and evaluate);
        ``frame_index`` ``(B,)``: frames since each episode's start, for a policy with ``clock_s``;
        ``scene_n`` ``(B, D)``: the normalised scene, for a policy with ``scene_key``."""
        model, spec = self._require()
        model.eval()
        state_n = self.norm_state(state_raw)
        if self.config.state_dropout >= 1.0:   # trained without the state: it never saw one
            state_n = torch.zeros_like(state_n)
        state_n = self.add_clock(self.add_scene(state_n, scene_n), frame_index)
        out = model.sample(images, texts, state_n, self.embodiment(len(texts)), seed=seed)
        slots = spec.action_slots
        if len(slots) == spec.action.dim:
            return out[..., : spec.action.dim]
        full = torch.zeros(out.shape[:-1] + (spec.action.dim,), dtype=out.dtype, device=out.device)
        full[..., torch.as_tensor(slots, device=out.device)] = out[..., : len(slots)]
        return full   # constant columns stay 0 (normalised), i.e. their value once unnormalised

    def predict(self, observation: Mapping[str, Any], seed: int | None = None) -> np.ndarray:
        """``(B, horizon, A)`` float32 chunks in physical units.

        Args:
            observation: ``observation.state`` ``(B, S)``, ``observation.images.<camera>``
                ``(B, H, W, 3)`` uint8 for every configured camera, ``task`` a list of B strings, and for a
                policy with ``clock_s`` or ``scene_key`` ``frame_index`` ``(B,)``. A policy with ``scene_key``
                reads the scene off each row's first query (``frame_index`` 0) and keeps it, unless the
                observation gives it (``scene_key``, raw ``(B, D)``).
            seed: Seeds the initial noise; the same seed and weights give the same chunk.
        """
        _, spec = self._require()
        state = torch.as_tensor(np.asarray(observation[STATE_KEY], dtype=np.float32), device=self.device)
        if state.ndim != 2 or state.shape[1] != spec.state.dim:
            raise ValueError(f"{STATE_KEY} must be (B, {spec.state.dim}), got {tuple(state.shape)}")
        tasks = observation.get("task")
        if isinstance(tasks, str) or tasks is None or len(tasks) != state.shape[0]:
            raise ValueError(f"'task' must be a list of {state.shape[0]} instructions, got {tasks!r}")
        images = self.images_from_observation(observation, state.shape[0])
        frames = observation.get("frame_index")
        if frames is not None:
            frames = torch.as_tensor(np.asarray(frames), device=self.device)
        scene_n = self.scene_from_observation(observation, images, list(tasks), frames)
        chunk = spec.action.unnormalize(self.predict_normalized(images, list(tasks), state, seed=seed,
                                                                frame_index=frames, scene_n=scene_n))
        return as_numpy(chunk)

    # persistence -----------------------------------------------------------------------------------
    def save(self, path: Path) -> None:
        """Write ``model.safetensors`` and ``policy.json`` (config, data spec) to folder ``path``."""
        model, spec = self._require()
        checkpoint.write(Path(path), model, {"config": self.config.model_dump(mode="json"), "spec": spec.to_json()})

    def load(self, path: Path) -> None:
        """Restore a checkpoint written by :meth:`save`; the architecture comes from its config."""
        meta = checkpoint.read_meta(Path(path))
        cfg = Gr00tFlowConfig.model_validate(meta["config"])
        arch = ("preset", "backbone", "cameras", "image_size", "action_horizon")
        if any(getattr(cfg, k) != getattr(self.config, k) for k in arch) or self.model is None:
            self.config = self.config.model_copy(update={k: getattr(cfg, k) for k in arch})
            self.model = self.build_model()
        self.config = self.config.model_copy(update={"num_inference_steps": cfg.num_inference_steps,
                                                     "state_dropout": cfg.state_dropout, "clock_s": cfg.clock_s,
                                                     "clock_bands": cfg.clock_bands, "scene_key": cfg.scene_key})
        self.model.head.num_inference_timesteps = cfg.num_inference_steps
        scene = meta["spec"].get("scene") if isinstance(meta["spec"], dict) else None
        self.model.set_scene_head(len(scene["min"]) if scene else 0, self.config.seed + 1)
        checkpoint.load_into(self.model, Path(path))   # before the spec: a broken weights file is the first error
        self.spec, self._scene_memory = DataSpec.from_json(meta["spec"]), None

    # training / evaluation ---------------------------------------------------------------------------
    def train(self, dataset_root: Path, *, stage: str, output_dir: Path, init_from: Path | None = None) -> TrainReport:
        """Train one stage (``"ppt"`` or ``"post_train"``); see :mod:`trajbooster_gr00t.training`."""
        from trajbooster_gr00t.training import run_stage

        return run_stage(self, Path(dataset_root), stage, Path(output_dir), Path(init_from) if init_from else None)

    def evaluate(self, dataset_root: Path, episodes: Sequence[int] | None = None,
                 train_episodes: Sequence[int] | None = None) -> dict[str, float]:
        """Offline metrics on held-out ``episodes``, beside bars from ``train_episodes`` (default: the
        dataset's other episodes); see :mod:`trajbooster_gr00t.evaluation`."""
        from trajbooster_gr00t.evaluation import evaluate
        from trajbooster_gr00t.threads import torch_threads

        with torch_threads(self.config.threads):
            return evaluate(self, Path(dataset_root), episodes, train_episodes)
