"""The ``gr00t.backbone`` kind: components that build the vision-language encoder of the policy.

Imports no torch (the plugin declares the kind with it); the torch module they build is
:class:`~trajbooster_gr00t.backbones.vl_module.VLModule`.
"""

from __future__ import annotations

from abc import abstractmethod
from typing import TYPE_CHECKING, ClassVar

from trajbooster.core.errors import TrajBoosterError
from trajbooster.core.interfaces import Component

if TYPE_CHECKING:
    from trajbooster_gr00t.backbones.vl_module import VLModule

KIND = "gr00t.backbone"


class BackboneUnavailableError(TrajBoosterError):
    """A backbone cannot be built here (missing weights folder or package); the message says what."""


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
