"""The ``gr00t.backbone`` kind: components that build the vision-language encoder of the policy."""

from __future__ import annotations

from abc import abstractmethod
from typing import ClassVar

import torch
from torch import nn

from trajbooster.core.errors import TrajBoosterError
from trajbooster.core.interfaces import Component

KIND = "gr00t.backbone"


class BackboneUnavailableError(TrajBoosterError):
    """A backbone cannot be built here (missing weights folder or package); the message says what."""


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


class Backbone(Component):
    """A vision-language backbone for the ``gr00t_flow`` policy (registered under ``gr00t.backbone``)."""

    kind: ClassVar[str] = KIND

    @abstractmethod
    def build(self, out_dim: int, cameras: tuple[str, ...], image_size: tuple[int, int]) -> VLModule:
        """Create the torch module.

        Args:
            out_dim: Width ``D`` of the tokens the action head expects.
            cameras: Camera suffixes, in the order of the ``K`` axis of the images.
            image_size: ``(H, W)`` of the images the module receives.

        Raises:
            BackboneUnavailableError: something the backbone needs is missing; the message names it.
        """
