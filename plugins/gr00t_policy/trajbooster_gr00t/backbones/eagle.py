"""``eagle``: the Eagle 2.5 vision-language backbone of GR00T N1.5, through lerobot's port.

Needs (and never downloads):

* a local folder ``weights_dir`` holding a GR00T N1.5 checkpoint (``config.json`` and
  ``*.safetensors``, e.g. a copy of ``nvidia/GR00T-N1.5-3B``);
* the Eagle processor assets (``config.json``, tokenizer ``vocab.json``, ``merges.txt``, ...) where
  lerobot's Eagle backbone reads them, ``$HF_LEROBOT_HOME/lerobot/eagle2hg-processor-groot-n1p5``;
* the packages ``flash-attn`` and ``dm-tree`` (``pip install 'trajbooster-gr00t[eagle]'``).

When any of these is missing, :meth:`EagleBackbone.build` (and ``trajbooster validate``) fail with a
message naming the folder or the package.
"""

from __future__ import annotations

import contextlib
import io

import torch

from trajbooster_gr00t.backbones.base import BackboneUnavailableError
from trajbooster_gr00t.backbones.configs import EagleBackboneConfig
from trajbooster_gr00t.backbones.eagle_checks import EagleChecks, missing_requirements
from trajbooster_gr00t.backbones.vl_module import VLModule

EAGLE_DIM = 2048
"""Width of the Eagle 2.5 LLM hidden states used as VL tokens."""


class EagleVLModule(VLModule):
    """Eagle 2.5 (SigLIP + Qwen LLM, cut at ``select_layer``) as loaded from the GR00T N1.5 checkpoint."""

    def __init__(self, cfg: EagleBackboneConfig, out_dim: int):
        super().__init__()
        from lerobot.policies.groot.groot_n1 import GR00TN15
        from transformers import AutoProcessor

        with contextlib.redirect_stdout(io.StringIO()):
            # an absolute path is never mistaken for a hub repo id, so nothing is fetched
            full = GR00TN15.from_pretrained(str(cfg.weights_dir.resolve()), tune_llm=cfg.tune_llm,
                                            tune_visual=cfg.tune_visual, local_files_only=True)
        self.eagle = full.backbone
        self.vision = torch.nn.ModuleList([self.eagle.eagle_model.vision_model, self.eagle.eagle_model.mlp1])
        self.text = self.eagle.eagle_model.language_model
        self.proj = torch.nn.Identity() if out_dim == EAGLE_DIM else torch.nn.Linear(EAGLE_DIM, out_dim)
        self.processor = AutoProcessor.from_pretrained(str(cfg.resolved_processor_dir), trust_remote_code=True,
                                                       use_fast=True, local_files_only=True)
        self.processor.tokenizer.padding_side = "left"

    def _inputs(self, images: torch.Tensor, texts: list[str]) -> dict[str, torch.Tensor]:
        from PIL import Image

        frames = (images.clamp(0, 1) * 255).to(torch.uint8).permute(0, 1, 3, 4, 2).cpu().numpy()
        prompts, pil = [], []
        for b, text in enumerate(texts):
            content = [{"type": "image", "image": Image.fromarray(f)} for f in frames[b]]
            content.append({"type": "text", "text": str([text])})
            conv = [{"role": "user", "content": content}]
            prompts.append(self.processor.apply_chat_template(conv, tokenize=False, add_generation_prompt=True))
            pil += self.processor.process_vision_info(conv)[0]
        enc = self.processor(text=prompts, images=pil, return_tensors="pt", padding=True,
                             images_kwargs={"min_dynamic_tiles": 1, "max_dynamic_tiles": 1, "use_thumbnail": False})
        return {f"eagle_{k}": v.to(images.device) for k, v in enc.items()}

    def forward(self, images: torch.Tensor, texts: list[str]) -> tuple[torch.Tensor, torch.Tensor]:
        out = self.eagle(self._inputs(images, texts))
        return self.proj(out["backbone_features"]), out["backbone_attention_mask"].bool()


class EagleBackbone(EagleChecks):
    """GR00T N1.5's Eagle 2.5 backbone from a local checkpoint (needs flash-attn and the weights)."""

    def __init__(self, config: EagleBackboneConfig):
        super().__init__(config)
        self.config: EagleBackboneConfig = config

    def build(self, out_dim: int, cameras: tuple[str, ...], image_size: tuple[int, int]) -> VLModule:
        """See :meth:`Backbone.build`.

        Raises:
            BackboneUnavailableError: listing each missing folder, file and package.
        """
        problems = missing_requirements(self.config)
        if problems:
            lines = "\n".join(f"  {field}: {msg}" for field, msg in problems)
            raise BackboneUnavailableError(f"the 'eagle' backbone cannot be built:\n{lines}")
        return EagleVLModule(self.config, out_dim)
