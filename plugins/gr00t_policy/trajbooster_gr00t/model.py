"""The torch model: a backbone's VL tokens feeding lerobot's GR00T N1.5 ``FlowmatchingActionHead``.

The head is used as lerobot ships it: training calls its ``forward`` (flow-matching loss with
``t = (0.999 - u) / 0.999``, ``u ~ Beta(1.5, 1)``, ``x_t = (1 - t) eps + t a``, target ``a - eps``, MSE
masked to the real action dimensions) and inference its ``get_action`` (forward Euler from Gaussian
noise). Seeded inference forks the torch RNG so the caller's global state is untouched.
"""

from __future__ import annotations

import contextlib
import io
import logging
from collections.abc import Iterator

import torch
from torch import nn

from trajbooster_gr00t.backbones.vl_module import VLModule
from trajbooster_gr00t.presets import MAX_ACTION_DIM, MAX_STATE_DIM, HeadPreset, head_config_kwargs

log = logging.getLogger(__name__)


@contextlib.contextmanager
def _quiet() -> Iterator[None]:
    """lerobot's head prints parameter counts while it is built; send that to the log instead."""
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        yield
    for line in buf.getvalue().splitlines():
        if line.strip():
            log.debug("lerobot: %s", line.strip())


def build_head(preset: HeadPreset, action_horizon: int, num_inference_steps: int) -> nn.Module:
    """lerobot's ``FlowmatchingActionHead`` with the preset's sizes."""
    from lerobot.policies.groot.action_head.flow_matching_action_head import (
        FlowmatchingActionHead,
        FlowmatchingActionHeadConfig,
    )

    with _quiet():
        cfg = FlowmatchingActionHeadConfig(**head_config_kwargs(preset, action_horizon, num_inference_steps))
        head = FlowmatchingActionHead(cfg)
    rescale_category_linears(head)
    return head


def rescale_category_linears(head: nn.Module) -> None:
    """Initialise the per-embodiment linear layers with std ``1 / sqrt(fan_in)``.

    lerobot draws them with a fixed std of 0.02, which is about ``1 / sqrt(fan_in)`` at N1.5's widths
    (1024-1536) but shrinks the signal ~6x per layer at the tiny preset's widths (32-128), so the state,
    noisy action and decoder paths start near zero and training crawls. Biases stay zero.
    """
    from lerobot.policies.groot.action_head.flow_matching_action_head import CategorySpecificLinear

    for mod in head.modules():
        if isinstance(mod, CategorySpecificLinear):
            with torch.no_grad():
                mod.W.normal_(0.0, mod.W.shape[1] ** -0.5)


def _batch(data: dict[str, torch.Tensor]):
    from transformers.feature_extraction_utils import BatchFeature

    return BatchFeature(data=data)


class SceneReadout(nn.Module):
    """Scene estimate from VL tokens: ``queries`` learned queries attend over the tokens (one head), and a
    linear map of what they gather gives the ``dim`` outputs.

    Attention pooling rather than the mean token: a mean keeps what the tokens hold but loses which image cell
    held it, and where an object is, is what a scene is. Written here because torch has attention but no
    pooling-by-attention module.
    """

    def __init__(self, width: int, dim: int, queries: int = 4):
        super().__init__()
        self.queries = nn.Parameter(torch.randn(queries, width) * width ** -0.5)
        self.attend = nn.MultiheadAttention(width, num_heads=1, batch_first=True)
        self.out = nn.Linear(queries * width, dim)

    def forward(self, tokens: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
        q = self.queries[None].expand(tokens.shape[0], -1, -1)
        pooled, _ = self.attend(q, tokens, tokens, key_padding_mask=~mask, need_weights=False)
        return self.out(pooled.flatten(1))


class FlowPolicyModel(nn.Module):
    """Backbone + flow-matching action head.

    Args:
        backbone: The VL module (see :class:`~trajbooster_gr00t.backbones.base.VLModule`).
        preset: Head sizes.
        action_horizon: ``H`` steps per chunk.
        num_inference_steps: Euler steps in :meth:`sample`.
    """

    def __init__(self, backbone: VLModule, preset: HeadPreset, action_horizon: int, num_inference_steps: int):
        super().__init__()
        self.backbone = backbone
        self.head = build_head(preset, action_horizon, num_inference_steps)
        self.action_horizon = action_horizon
        self.scene_head: SceneReadout | None = None

    def set_scene_head(self, dim: int, seed: int) -> None:
        """Give the model a scene read-out of ``dim`` outputs (seeded with ``seed``), keep the one it has if it
        is that wide, or remove it (``dim`` 0)."""
        if dim == 0:
            self.scene_head = None
        elif self.scene_head is None or self.scene_head.out.out_features != dim:
            with torch.random.fork_rng(devices=[]):
                torch.manual_seed(seed)
                device = next(self.head.parameters()).device
                self.scene_head = SceneReadout(self.head.config.backbone_embedding_dim, dim).to(device)

    def read_scene(self, images: torch.Tensor, texts: list[str]) -> torch.Tensor:
        """``(B, D)`` normalised scene estimate from first frames (see :class:`SceneReadout`)."""
        if self.scene_head is None:
            raise RuntimeError("this model has no scene read-out (scene_key)")
        tokens, mask = self.backbone(images, texts)
        return self.scene_head(tokens, mask)

    def parts(self) -> dict[str, list[nn.Module]]:
        """Freezable parts by name (see :data:`trajbooster_gr00t.config.FREEZABLE`)."""
        h = self.head
        projector = [h.state_encoder, h.action_encoder, h.action_decoder]
        if getattr(h, "position_embedding", None) is not None:
            projector.append(h.position_embedding)
        return {
            "backbone": [self.backbone],
            "backbone.vision": [self.backbone.vision],
            "backbone.text": [self.backbone.text],
            "vl_self_attention": [h.vlln, h.vl_self_attention],
            "dit": [h.model],
            "projector": projector,
            "future_tokens": [h.future_tokens],
            "scene_head": [self.scene_head] if self.scene_head is not None else [],
        }

    def freeze(self, names: tuple[str, ...]) -> list[nn.Module]:
        """Stop gradients to the named parts; returns their modules (to keep them in eval mode)."""
        for p in self.parameters():
            p.requires_grad_(True)
        frozen = [m for n in names for m in self.parts()[n]]
        for m in frozen:
            m.requires_grad_(False)
        return frozen

    def _encode(self, images: torch.Tensor, texts: list[str]):
        tokens, mask = self.backbone(images, texts)
        return _batch({"backbone_features": tokens, "backbone_attention_mask": mask})

    def forward(self, images: torch.Tensor, texts: list[str], state: torch.Tensor, action: torch.Tensor,
                action_mask: torch.Tensor, embodiment_id: torch.Tensor,
                scene: tuple[torch.Tensor, list[str], torch.Tensor] | None = None) -> tuple[torch.Tensor, torch.Tensor]:
        """Flow-matching loss and the scene read-out's loss (scalars; the second 0 without ``scene``).

        Args:
            images: ``(B, K, 3, H, W)`` float in ``[0, 1]``.
            texts: B instructions.
            state: ``(B, 64)`` normalised, zero-padded state.
            action: ``(B, horizon, 32)`` normalised, zero-padded action chunk.
            action_mask: ``(B, horizon, 32)`` 1 for real dimensions of real (non-padded) steps.
            embodiment_id: ``(B,)`` long.
            scene: First frames ``(F, K, 3, H, W)``, their instructions and normalised scene ``(F, D)``: the
                read-out's mean squared error on them is the second loss (inside ``forward``, so that
                distributed training synchronises its gradients too).
        """
        vl = self._encode(images, texts)
        inputs = _batch({"state": state[:, None, :MAX_STATE_DIM], "action": action[..., :MAX_ACTION_DIM],
                         "action_mask": action_mask, "embodiment_id": embodiment_id})
        flow = self.head(vl, inputs)["loss"]
        if scene is None:
            return flow, flow.new_zeros(())
        first, first_texts, target = scene
        return flow, ((self.read_scene(first, first_texts) - target) ** 2).mean()

    @torch.inference_mode()
    def sample(self, images: torch.Tensor, texts: list[str], state: torch.Tensor, embodiment_id: torch.Tensor,
               seed: int | None = None) -> torch.Tensor:
        """``(B, horizon, 32)`` normalised action chunks by forward-Euler integration from noise.

        Args:
            seed: Seeds the initial noise (the global torch RNG is left as it was); None draws from it.
        """
        vl = self._encode(images, texts)
        inputs = _batch({"state": state[:, None, :], "embodiment_id": embodiment_id})
        if seed is None:
            return self.head.get_action(vl, inputs)["action_pred"]
        devices = [state.device] if state.device.type == "cuda" else []
        with torch.random.fork_rng(devices=devices):
            torch.manual_seed(seed)
            return self.head.get_action(vl, inputs)["action_pred"]
