"""What training and evaluation use of the ``gr00t_flow`` policy, as a structural type.

:mod:`.training` and :mod:`.evaluation` annotate with this protocol instead of importing
:class:`~trajbooster_gr00t.backend.Gr00tFlowPolicy`: the backend imports them to train and evaluate, so
importing it back would be an import circle. The backend is the only module that imports them.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Protocol

if TYPE_CHECKING:
    import torch

    from trajbooster_gr00t.config import Gr00tFlowConfig
    from trajbooster_gr00t.data import DataSpec
    from trajbooster_gr00t.model import FlowPolicyModel


class TrainablePolicy(Protocol):
    """The members of ``Gr00tFlowPolicy`` that training and evaluation read or call."""

    config: Gr00tFlowConfig
    spec: DataSpec | None
    model: FlowPolicyModel | None
    device: torch.device

    def setup(self, spec: DataSpec) -> None: ...

    def load(self, path: Path) -> None: ...

    def _require(self) -> tuple[FlowPolicyModel, DataSpec]: ...

    def embodiment(self, batch: int) -> torch.Tensor: ...

    def norm_state(self, state: torch.Tensor) -> torch.Tensor: ...

    def norm_action(self, action: torch.Tensor, is_pad: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]: ...

    def norm_scene(self, scene: torch.Tensor) -> torch.Tensor: ...

    def add_scene(self, state_n: torch.Tensor, scene_n: torch.Tensor | None) -> torch.Tensor: ...

    def add_clock(self, state_n: torch.Tensor, frame_index: torch.Tensor | None) -> torch.Tensor: ...

    def predict_normalized(self, images: torch.Tensor, texts: list[str], state_raw: torch.Tensor,
                           seed: int | None = None, frame_index: torch.Tensor | None = None,
                           scene_n: torch.Tensor | None = None) -> torch.Tensor: ...
