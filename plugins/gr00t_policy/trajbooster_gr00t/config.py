"""Configuration of the ``gr00t_flow`` policy backend and its training stages."""

from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, field_validator

from trajbooster.core.config import ComponentConfig, component
from trajbooster_gr00t.presets import MAX_EMBODIMENTS, NEW_EMBODIMENT_ID, PRESETS

FREEZABLE = ("backbone", "backbone.vision", "backbone.text", "vl_self_attention", "dit", "projector",
             "future_tokens", "scene_head")
"""Parts that a stage can freeze: the whole backbone or its image/text encoders, the VL self-attention
(with its LayerNorm), the DiT, the projector (state/action encoders, decoder, position embedding), the
future tokens and the scene read-out (``scene_key``)."""


class StageConfig(BaseModel):
    """Optimisation settings of one training stage.

    The learning rate warms up linearly for ``warmup_ratio * steps`` steps, then decays with a cosine to
    ``min_lr_ratio * lr`` (GR00T's recipe: AdamW, betas (0.95, 0.999), weight decay 1e-5, 5 % warm-up).
    """

    model_config = ConfigDict(extra="forbid", frozen=True)

    steps: int = Field(300, ge=1, description="optimiser steps of the stage")
    batch_size: int = Field(16, ge=1, description="samples per step (per process)")
    lr: float = Field(1e-3, gt=0, description="peak learning rate")
    weight_decay: float = Field(1e-5, ge=0, description="AdamW weight decay (GR00T's 1e-5)")
    betas: tuple[float, float] = Field((0.95, 0.999), description="AdamW betas (GR00T's)")
    warmup_ratio: float = Field(0.05, ge=0, lt=1, description="share of the steps with a linear lr warm-up")
    min_lr_ratio: float = Field(0.1, ge=0, le=1, description="final lr as a fraction of lr")
    grad_clip: float | None = Field(1.0, gt=0, description="max gradient norm; None disables clipping")
    save_every: int = Field(0, ge=0, description="checkpoint every N steps (0: only at the end)")
    log_every: int = Field(10, ge=1, description="loss-curve row every N steps")
    num_workers: int = Field(0, ge=0, description="DataLoader worker processes preparing batches beside the training "
                             "process. 0 by default: with the frame cache a batch is a gather, a crop and one jitter "
                             "call, and on 2 cores a worker competes with training; the weights do not depend on it")
    freeze: tuple[str, ...] = Field((), description=f"parts kept fixed; any of {', '.join(FREEZABLE)}")
    augment: bool = Field(True, description="crop 0.95 + resize + colour jitter on training images")
    episodes: tuple[int, ...] | None = Field(None, description="train on these episode indices only")
    cache: bool = Field(True, description="decode every episode's video once, before training, and keep the frames "
                        "(resized to what the crop needs) in RAM; off: decode on every visit")
    cache_mb: float = Field(2048.0, gt=0, description="RAM budget of the frame cache (MiB); episodes beyond it are "
                            "decoded on every visit. A 64 x 64 policy stores ~13 KiB per frame and camera, so 2 GiB "
                            "holds ~150k frames (about 1.4 h at 30 fps)")
    optimizer: Literal["fused", "foreach", "for_loop"] = Field(
        "fused", description="AdamW implementation: fused (one kernel for all parameters), foreach (batched "
        "ops) or for_loop (one parameter at a time, torch's CPU default); same maths")

    @field_validator("freeze")
    @classmethod
    def _known_parts(cls, value: tuple[str, ...]) -> tuple[str, ...]:
        bad = [v for v in value if v not in FREEZABLE]
        if bad:
            raise ValueError(f"unknown part(s) {bad}; freezable parts: {', '.join(FREEZABLE)}")
        return value


class Gr00tFlowConfig(ComponentConfig):
    """Config of the ``gr00t_flow`` backend (GR00T N1.5 flow-matching head from lerobot)."""

    type: Literal["gr00t_flow"] = "gr00t_flow"
    preset: Literal["tiny", "n1_5"] = Field("tiny", description=f"head sizes: {', '.join(PRESETS)}")
    backbone: component("gr00t.backbone") = Field(  # type: ignore[valid-type]
        default_factory=lambda: {"type": "small"}, validate_default=True,
        description="vision-language backbone giving the tokens the head cross-attends to")
    cameras: tuple[str, ...] = Field(("ego_view",), min_length=1,
                                     description="camera suffixes: observation.images.<camera>")
    image_size: tuple[int, int] = Field((64, 64), description="(H, W) images are resized to for the backbone")
    action_horizon: int = Field(16, ge=1, le=64, description="actions per predicted chunk (frames; GR00T N1.5's 16)")
    num_inference_steps: int = Field(4, ge=1, description="forward-Euler denoising steps")
    embodiment_id: int = Field(NEW_EMBODIMENT_ID, ge=0, lt=MAX_EMBODIMENTS,
                               description="slot of the category-specific encoders (31 = new_embodiment)")
    ppt: StageConfig = Field(default_factory=StageConfig, description="post-pre-training on the exported triplets")
    post_train: StageConfig = Field(default_factory=lambda: StageConfig(steps=200, lr=5e-4),
                                    description="post-training on target-domain data, from the PPT checkpoint")
    state_dropout: float = Field(0.0, ge=0, le=1, description="share of training samples whose state is replaced by "
                                 "zeros (mid-range once normalised), so the policy must read the image and the "
                                 "instruction; 1: the state is never used, in training or at inference. 0 by default, "
                                 "as GR00T trains")
    clock_s: float | None = Field(None, gt=0, description="episode-clock input: seconds since the episode's first "
                                  "frame (frame_index / fps), scaled so that 0 s is -1 and clock_s seconds (or later) "
                                  "+1, written into the state's last padded slot and never dropped by state_dropout. "
                                  "Helps where demonstrations are time-aligned (scripted ones); at inference the "
                                  "observation must carry frame_index. None (default): no clock, as GR00T")
    clock_bands: int = Field(0, ge=0, le=16, description="Fourier bands of the clock: sin and cos of 2^k pi c "
                             "(c the clock in [-1, 1], k = 0 .. bands-1) in the 2 x bands state slots before it, "
                             "so the head can resolve phase changes much shorter than clock_s (a grasp closing in "
                             "0.3 s) that one scalar input is slow to learn. 0 (default): the scalar only")
    scene_key: str | None = Field(None, description="episode-level scene feature to read off the first frame, e.g. "
                                  "'observation.scene' (object and goal positions, constant over each episode): a "
                                  "read-out head on the backbone's tokens learns it from the training episodes' first "
                                  "frames, and its estimate, made once at frame_index 0 and kept for the episode, "
                                  "fills the state slots after the state (from slot 0 with state_dropout 1; the true "
                                  "value while training). None (default): no scene, as GR00T")
    scene_loss_weight: float = Field(1.0, gt=0, description="weight of the read-out's loss (mean squared error of "
                                     "the normalised scene) beside the flow-matching loss")
    scene_batch: int = Field(16, ge=1, description="first frames drawn per training step for the read-out (from "
                             "the training episodes, augmented like the other images)")
    seed: int = Field(0, description="seed of the initial weights, batch order and evaluation samples")
    threads: int = Field(0, ge=0, description="torch intra-op threads while training and evaluating (0: the cores this "
                         "process may use, from OMP_NUM_THREADS or the CPU affinity mask)")
    device: Literal["auto", "cpu", "cuda"] = Field("auto", description="auto: CUDA when available, else CPU")
    mixed_precision: Literal["no", "bf16", "fp16"] = Field("no", description="accelerate mixed precision")
    eval_stride: int = Field(1, ge=1, description="evaluate every N-th frame of held-out episodes")
    eval_samples: int = Field(
        4, ge=1, description="chunks sampled per evaluated frame (different noise); the error of their mean is "
        "reported beside the single sample's (flow matching samples; 1: the single sample only)")
