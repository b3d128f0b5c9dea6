"""Configs of the ``small`` and ``eagle`` backbones (no torch: the plugin registers them without building)."""

from __future__ import annotations

from pathlib import Path
from typing import Literal

from pydantic import Field

from trajbooster.core.config import ComponentConfig

EAGLE_ASSETS_REPO = "lerobot/eagle2hg-processor-groot-n1p5"


class SmallBackboneConfig(ComponentConfig):
    """Config of the ``small`` backbone."""

    type: Literal["small"] = "small"
    channels: tuple[int, int, int] = Field((16, 32, 64), description="CNN widths (three stride-2 layers)")
    grid: int = Field(4, ge=1, le=16, description="image tokens per camera = grid * grid")
    keypoints: int = Field(0, ge=0, le=16, description="extra tokens per camera from a spatial softmax: each CNN "
                           "channel's expected (x, y) image position, projected to this many tokens. Pooling to a "
                           "grid keeps where a feature is only to the cell (16 px of a 64 px image at grid 4); "
                           "the expected position keeps it below a pixel. 0: off, as before")
    text_dim: int = Field(64, ge=8, description="byte embedding width")
    text_tokens: int = Field(4, ge=1, description="tokens for the instruction")
    max_text_bytes: int = Field(128, ge=8, description="instructions are cut to this many UTF-8 bytes")


class EagleBackboneConfig(ComponentConfig):
    """Config of the ``eagle`` backbone."""

    type: Literal["eagle"] = "eagle"
    weights_dir: Path = Field(Path("models/GR00T-N1.5-3B"),
                              description="local folder with the GR00T N1.5 checkpoint (config.json, *.safetensors)")
    tune_llm: bool = Field(False, description="train the language model's weights (off: frozen, as GR00T "
                                               "post-trains)")
    tune_visual: bool = Field(False, description="train the vision encoder's weights (off: frozen)")
    select_layer: int = Field(12, description="LLM layer whose hidden states are the VL tokens")

    @property
    def resolved_processor_dir(self) -> Path:
        """Where lerobot's Eagle backbone reads the processor assets (set by ``HF_LEROBOT_HOME``)."""
        from lerobot.utils.constants import HF_LEROBOT_HOME

        return HF_LEROBOT_HOME / EAGLE_ASSETS_REPO
