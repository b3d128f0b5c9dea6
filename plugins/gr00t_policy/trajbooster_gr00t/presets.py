"""Sizes of the GR00T N1.5 flow-matching action head: ``tiny`` (trains on a CPU) and ``n1_5`` (real sizes).

The numbers of ``n1_5`` are those of the released GR00T N1.5 action head (REFERENCE.md section 5):
a 16-block DiT of width 1536 (32 heads x 48) alternating cross-attention to 2048-d vision-language tokens
with self-attention, a 4-layer self-attention stack over the VL tokens, 32 future tokens, state padded to
64 and action to 32, 32 embodiment slots, horizon 16 and 4 Euler steps at inference.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

MAX_STATE_DIM = 64
"""States are zero-padded to this many dimensions."""
MAX_ACTION_DIM = 32
"""Actions are zero-padded to this many dimensions (loss masked to the real ones)."""
MAX_EMBODIMENTS = 32
"""Embodiment slots of the category-specific encoders and decoder."""
NEW_EMBODIMENT_ID = 31
"""GR00T's ``new_embodiment`` slot."""


@dataclass(frozen=True)
class HeadPreset:
    """Sizes of one action-head preset.

    Attributes:
        dit_layers: DiT blocks (cross- and self-attention interleaved).
        dit_heads: Attention heads per DiT block.
        dit_head_dim: Width of one head; the DiT width is ``dit_heads * dit_head_dim``.
        hidden_size: Width of the state MLP's hidden layer, the DiT output and the decoder.
        vl_layers: Self-attention blocks over the VL tokens before the DiT.
        vl_heads: Heads of those blocks.
        vl_head_dim: Head width; ``vl_heads * vl_head_dim`` is the VL token width.
        future_tokens: Learned tokens between the state token and the action tokens.
        dropout: Dropout inside the transformers.
    """

    dit_layers: int
    dit_heads: int
    dit_head_dim: int
    hidden_size: int
    vl_layers: int
    vl_heads: int
    vl_head_dim: int
    future_tokens: int
    dropout: float

    @property
    def width(self) -> int:
        """DiT width (``input_embedding_dim`` of the head)."""
        return self.dit_heads * self.dit_head_dim

    @property
    def vl_dim(self) -> int:
        """Width of the vision-language tokens the head cross-attends to."""
        return self.vl_heads * self.vl_head_dim


PRESETS: dict[str, HeadPreset] = {
    "tiny": HeadPreset(dit_layers=4, dit_heads=4, dit_head_dim=16, hidden_size=64, vl_layers=1, vl_heads=2,
                       vl_head_dim=32, future_tokens=8, dropout=0.0),
    "n1_5": HeadPreset(dit_layers=16, dit_heads=32, dit_head_dim=48, hidden_size=1024, vl_layers=4, vl_heads=32,
                       vl_head_dim=64, future_tokens=32, dropout=0.2),
}


def head_config_kwargs(preset: HeadPreset, action_horizon: int, num_inference_steps: int) -> dict[str, Any]:
    """Keyword arguments of lerobot's ``FlowmatchingActionHeadConfig`` for a preset.

    Args:
        preset: The sizes.
        action_horizon: Steps per chunk.
        num_inference_steps: Forward-Euler steps at inference.
    """
    return {
        "action_dim": MAX_ACTION_DIM,
        "action_horizon": action_horizon,
        "add_pos_embed": True,
        "backbone_embedding_dim": preset.vl_dim,
        "hidden_size": preset.hidden_size,
        "input_embedding_dim": preset.width,
        "max_num_embodiments": MAX_EMBODIMENTS,
        "max_state_dim": MAX_STATE_DIM,
        "max_seq_len": 1024,
        "model_dtype": "float32",
        "noise_beta_alpha": 1.5,
        "noise_beta_beta": 1.0,
        "noise_s": 0.999,
        "num_inference_timesteps": num_inference_steps,
        "num_target_vision_tokens": preset.future_tokens,
        "num_timestep_buckets": 1000,
        "tune_diffusion_model": True,
        "tune_projector": True,
        "use_vlln": True,
        "diffusion_model_cfg": {
            "attention_head_dim": preset.dit_head_dim,
            "cross_attention_dim": preset.vl_dim,
            "dropout": preset.dropout,
            "final_dropout": True,
            "interleave_self_attention": True,
            "norm_type": "ada_norm",
            "num_attention_heads": preset.dit_heads,
            "num_layers": preset.dit_layers,
            "output_dim": preset.hidden_size,
            "positional_embeddings": None,
        },
        "vl_self_attention_cfg": {
            "attention_head_dim": preset.vl_head_dim,
            "dropout": preset.dropout,
            "final_dropout": True,
            "num_attention_heads": preset.vl_heads,
            "num_layers": preset.vl_layers,
            "positional_embeddings": None,
        },
    }
