"""``small``: a compact image + instruction encoder trained from scratch (runs on a CPU).

Images: a shared strided CNN per camera, average-pooled to a ``grid x grid`` map, plus learned position
and camera embeddings, one token per cell; optionally ``keypoints`` tokens more from a spatial softmax over
the CNN's last map (each channel's expected image position, as in the visuomotor policies of Levine et al.
2016 and robomimic), which say where the object is more precisely than the pooled cells.

Instruction: UTF-8 bytes (no vocabulary, nothing downloaded) embedded, passed through a 1-D convolution, mean-pooled over the real bytes and projected to
``text_tokens`` tokens. The head's DiT does not use an attention mask, so the module emits a fixed number
of tokens with no padding.
"""

from __future__ import annotations

import torch
from torch import nn

from trajbooster_gr00t.backbones.base import Backbone
from trajbooster_gr00t.backbones.configs import SmallBackboneConfig
from trajbooster_gr00t.backbones.vl_module import VLModule

PAD_BYTE = 256


def encode_bytes(texts: list[str], max_len: int) -> tuple[torch.Tensor, torch.Tensor]:
    """UTF-8 byte ids ``(B, L)`` (padding id 256) and mask ``(B, L)`` for a list of strings."""
    rows = [list(t.encode("utf-8"))[:max_len] or [PAD_BYTE] for t in texts]
    length = max(len(r) for r in rows)
    ids = torch.full((len(rows), length), PAD_BYTE, dtype=torch.long)
    for i, r in enumerate(rows):
        ids[i, : len(r)] = torch.tensor(r, dtype=torch.long)
    return ids, ids != PAD_BYTE


def spatial_softmax(feat: torch.Tensor, temperature: torch.Tensor) -> torch.Tensor:
    """``(B, 2C)`` expected ``(x, y)`` per channel of ``(B, C, H, W)`` features, in ``[-1, 1]`` image coordinates.

    A softmax over each channel's H*W cells (sharpened by ``1 / temperature``) weights the cell centres.
    Written here because torch has no such layer (robomimic's and diffusion policy's are inside their own
    encoders).
    """
    b, c, h, w = feat.shape
    prob = torch.softmax(feat.flatten(2) / temperature, dim=-1).view(b, c, h, w)
    ys = torch.linspace(-1 + 1 / h, 1 - 1 / h, h, device=feat.device, dtype=feat.dtype)
    xs = torch.linspace(-1 + 1 / w, 1 - 1 / w, w, device=feat.device, dtype=feat.dtype)
    ex = (prob.sum(2) * xs).sum(-1)
    ey = (prob.sum(3) * ys).sum(-1)
    return torch.cat([ex, ey], dim=-1)


class _ImageEncoder(nn.Module):
    def __init__(self, channels: tuple[int, int, int], out_dim: int, grid: int, num_cameras: int,
                 keypoints: int = 0):
        super().__init__()
        c1, c2, c3 = channels
        self.cnn = nn.Sequential(
            nn.Conv2d(3, c1, 5, stride=2, padding=2), nn.GELU(),
            nn.Conv2d(c1, c2, 3, stride=2, padding=1), nn.GELU(),
            nn.Conv2d(c2, c3, 3, stride=2, padding=1), nn.GELU(),
        )
        self.pool = nn.AdaptiveAvgPool2d(grid)
        self.proj = nn.Linear(c3, out_dim)
        self.pos = nn.Parameter(0.02 * torch.randn(grid * grid, out_dim))
        self.keypoints = keypoints
        if keypoints:
            self.kp_temperature = nn.Parameter(torch.ones(()))
            self.kp_proj = nn.Sequential(nn.Linear(2 * c3, out_dim), nn.GELU(), nn.Linear(out_dim, keypoints * out_dim))
        self.cam = nn.Parameter(0.02 * torch.randn(num_cameras, out_dim))
        self.register_buffer("mean", torch.tensor([0.485, 0.456, 0.406]).view(1, 3, 1, 1), persistent=False)
        self.register_buffer("std", torch.tensor([0.229, 0.224, 0.225]).view(1, 3, 1, 1), persistent=False)

    def forward(self, images: torch.Tensor) -> torch.Tensor:
        b, k = images.shape[:2]
        x = (images.flatten(0, 1) - self.mean) / self.std
        fmap = self.cnn(x)
        feat = self.pool(fmap).flatten(2).transpose(1, 2)  # (B*K, G*G, C)
        tok = self.proj(feat) + self.pos[None]
        if self.keypoints:
            kp = self.kp_proj(spatial_softmax(fmap, self.kp_temperature.abs() + 1e-3))
            tok = torch.cat([tok, kp.view(tok.shape[0], self.keypoints, -1)], dim=1)
        tok = tok.view(b, k, -1, tok.shape[-1]) + self.cam[None, :, None]
        return tok.flatten(1, 2)


class _TextEncoder(nn.Module):
    def __init__(self, text_dim: int, out_dim: int, num_tokens: int, max_bytes: int):
        super().__init__()
        self.max_bytes, self.num_tokens, self.out_dim = max_bytes, num_tokens, out_dim
        self.embed = nn.Embedding(PAD_BYTE + 1, text_dim, padding_idx=PAD_BYTE)
        self.conv = nn.Conv1d(text_dim, text_dim, 5, padding=2)
        self.proj = nn.Sequential(nn.Linear(2 * text_dim, out_dim), nn.GELU(), nn.Linear(out_dim, num_tokens * out_dim))

    def forward(self, texts: list[str], device: torch.device) -> torch.Tensor:
        ids, mask = encode_bytes(texts, self.max_bytes)
        ids, mask = ids.to(device), mask.to(device)
        e = self.embed(ids)
        h = nn.functional.gelu(self.conv(e.transpose(1, 2))).transpose(1, 2)
        m = mask.unsqueeze(-1).to(h.dtype)
        mean = (h * m).sum(1) / m.sum(1).clamp_min(1.0)
        peak = h.masked_fill(~mask.unsqueeze(-1), float("-inf")).amax(1)
        out = self.proj(torch.cat([mean, peak], dim=-1))
        return out.view(len(texts), self.num_tokens, self.out_dim)


class SmallVLModule(VLModule):
    """Image tokens ``K * (grid^2 + keypoints)`` followed by ``text_tokens`` instruction tokens, width ``out_dim``."""

    def __init__(self, cfg: SmallBackboneConfig, out_dim: int, num_cameras: int):
        super().__init__()
        self.vision = _ImageEncoder(cfg.channels, out_dim, cfg.grid, num_cameras, cfg.keypoints)
        self.text = _TextEncoder(cfg.text_dim, out_dim, cfg.text_tokens, cfg.max_text_bytes)

    def forward(self, images: torch.Tensor, texts: list[str]) -> tuple[torch.Tensor, torch.Tensor]:
        if images.shape[0] != len(texts):
            raise ValueError(f"{images.shape[0]} image rows but {len(texts)} instructions")
        tokens = torch.cat([self.vision(images), self.text(texts, images.device)], dim=1)
        mask = torch.ones(tokens.shape[:2], dtype=torch.bool, device=tokens.device)
        return tokens, mask


class SmallBackbone(Backbone):
    """Compact CNN image encoder + byte-level instruction encoder, trained from scratch."""

    def __init__(self, config: SmallBackboneConfig):
        super().__init__(config)
        self.config: SmallBackboneConfig = config

    def build(self, out_dim: int, cameras: tuple[str, ...], image_size: tuple[int, int]) -> VLModule:
        """See :meth:`Backbone.build`; works for any image size of at least 8 x 8 pixels."""
        if min(image_size) < 8:
            raise ValueError(f"image_size {image_size} is too small for the small backbone (>= 8 x 8)")
        return SmallVLModule(self.config, out_dim, len(cameras))
