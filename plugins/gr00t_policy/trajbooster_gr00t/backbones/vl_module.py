"""The torch module a ``gr00t.backbone`` component builds."""

from __future__ import annotations

import torch
from torch import nn


class VLModule(nn.Module):
    """The torch module a backbone builds.

    ``forward(images, texts)`` takes ``images`` ``(B, K, 3, H, W)`` float in ``[0, 1]`` (one slice per
    configured camera, already cropped and resized) and ``texts`` (B instructions), and returns
    ``(tokens, mask)``: ``(B, N, D)`` float tokens and ``(B, N)`` bool mask (True = real token).

    Attributes:
        vision: Sub-module(s) encoding images (frozen by ``freeze: [backbone.vision]``).
        text: Sub-module(s) encoding the instruction (frozen by ``freeze: [backbone.text]``).
    """

    vision: nn.Module
    text: nn.Module

    def forward(self, images: torch.Tensor, texts: list[str]) -> tuple[torch.Tensor, torch.Tensor]:
        raise NotImplementedError
