"""GR00T-style image preprocessing: crop to 95 %, resize, and (training only) colour jitter.

Training crops a random window of 95 % of the height and width; evaluation and inference crop the
centre window of the same size. Colour jitter uses GR00T's ranges (brightness 0.3, contrast 0.4,
saturation 0.5, hue 0.08) applied in that order. The hue shift is a rotation of the chroma plane in YIQ
space (a linear map; torchvision's HSV round trip costs ~2-9 ms per small image on a CPU, this ~0.05 ms).

Training applies :func:`augment_batch` to a whole batch at once (one crop position and one draw of each
jitter factor per image, from the caller's generator), on frames the cache stored at :func:`stored_size`;
evaluation and inference use :class:`ImageTransform` on full frames.
"""

from __future__ import annotations

import math

import torch
from torchvision.transforms.v2 import functional as F  # noqa: N812

CROP_SCALE = 0.95
JITTER = {"brightness": 0.3, "contrast": 0.4, "saturation": 0.5, "hue": 0.08}
_RGB2YIQ = torch.tensor([[0.299, 0.587, 0.114], [0.596, -0.274, -0.322], [0.211, -0.523, 0.312]])
_YIQ2RGB = torch.linalg.inv(_RGB2YIQ)
_GRAY = torch.tensor([0.299, 0.587, 0.114])


def color_jitter(x: torch.Tensor) -> torch.Tensor:
    """Random brightness, contrast, saturation and hue of ``(..., 3, H, W)`` images in ``[0, 1]``.

    One draw of each factor per call (the same for every image in ``x``).
    """
    u = torch.rand(4)
    return jitter_with(x, u.view(*([1] * (x.dim() - 3)), 4))


def jitter_with(x: torch.Tensor, u: torch.Tensor) -> torch.Tensor:
    """Colour jitter of ``(..., 3, H, W)`` images with uniform draws ``u`` ``(..., 4)`` in ``[0, 1)``.

    ``u[..., 0:3]`` pick brightness, contrast and saturation factors in ``1 +- spread`` and ``u[..., 3]`` the
    hue angle in ``+- 2 pi 0.08``; each image takes its own row of ``u`` (rows broadcast over ``x``'s
    leading dimensions).
    """
    spread = torch.tensor([JITTER["brightness"], JITTER["contrast"], JITTER["saturation"]], dtype=x.dtype)
    f = (1.0 + (2.0 * u[..., :3].to(x) - 1.0) * spread.to(x.device))[..., None, None, None]  # (..., 3, 1, 1, 1)
    gray_w = _GRAY.to(x)
    x = (x * f[..., 0, :, :, :]).clamp(0, 1)
    m = torch.einsum("c,...chw->...hw", gray_w, x).mean(dim=(-2, -1), keepdim=True).unsqueeze(-3)
    x = ((x - m) * f[..., 1, :, :, :] + m).clamp(0, 1)
    g = torch.einsum("c,...chw->...hw", gray_w, x).unsqueeze(-3)
    x = ((x - g) * f[..., 2, :, :, :] + g).clamp(0, 1)
    theta = 2 * math.pi * (2.0 * u[..., 3].to(x) - 1.0) * JITTER["hue"]
    c, s = torch.cos(theta), torch.sin(theta)
    one, zero = torch.ones_like(c), torch.zeros_like(c)
    rot = torch.stack([torch.stack([one, zero, zero], -1), torch.stack([zero, c, -s], -1),
                       torch.stack([zero, s, c], -1)], -2)  # (..., 3, 3)
    mat = _YIQ2RGB.to(x) @ rot @ _RGB2YIQ.to(x)
    return torch.einsum("...dc,...chw->...dhw", mat, x).clamp(0, 1)


def crop_size(h: int, w: int) -> tuple[int, int]:
    """The 95 % crop window of an ``h x w`` image."""
    return max(1, int(round(CROP_SCALE * h))), max(1, int(round(CROP_SCALE * w)))


def stored_size(source: tuple[int, int], size: tuple[int, int]) -> tuple[int, int]:
    """Size at which the frame cache keeps ``source``-sized frames for a policy taking ``size`` images.

    The smallest size whose 95 % crop is ``size`` itself (e.g. 67 for 64), so the crop needs no resize; never
    larger than the source (no upsampling).
    """
    out = []
    for src, want in zip(source, size, strict=True):
        s = max(1, int(want / CROP_SCALE) - 2)
        while round(CROP_SCALE * s) < want:
            s += 1
        out.append(min(int(src), s))
    return out[0], out[1]


def augment_batch(frames: torch.Tensor, size: tuple[int, int], generator: torch.Generator | None,
                  train: bool) -> torch.Tensor:
    """``(..., 3, h, w)`` uint8 frames -> ``(..., 3, H, W)`` float images in ``[0, 1]`` for training.

    Args:
        frames: Cached frames (any leading dimensions: batch, camera).
        size: Output ``(H, W)``.
        generator: Source of the random crop positions and jitter factors (one per image).
        train: Random crop and colour jitter when True; the centre crop when False.
    """
    lead, (h, w) = frames.shape[:-3], frames.shape[-2:]
    x = frames.reshape(-1, 3, h, w)
    n = x.shape[0]
    ch, cw = crop_size(h, w)
    if train:
        top = torch.randint(0, h - ch + 1, (n,), generator=generator)
        left = torch.randint(0, w - cw + 1, (n,), generator=generator)
        u = torch.rand(n, 4, generator=generator)
    else:
        top, left = torch.full((n,), (h - ch) // 2), torch.full((n,), (w - cw) // 2)
    rows = (top[:, None] + torch.arange(ch))[:, None, :, None]  # (n, 1, ch, 1)
    cols = (left[:, None] + torch.arange(cw))[:, None, None, :]  # (n, 1, 1, cw)
    out = x[torch.arange(n)[:, None, None, None], torch.arange(3)[None, :, None, None], rows, cols]
    out = out.float() / 255.0
    if (ch, cw) != tuple(size):
        out = F.resize(out, list(size), antialias=True)
    if train:
        out = jitter_with(out, u)
    return out.clamp(0.0, 1.0).reshape(*lead, 3, *size)


class ImageTransform:
    """Callable on ``(..., 3, H, W)`` float images in ``[0, 1]``; returns ``(..., 3, h, w)``.

    Args:
        size: Output ``(h, w)``.
        train: Random crop position and colour jitter when True; centre crop only when False.
    """

    def __init__(self, size: tuple[int, int], train: bool):
        self.size, self.train = tuple(size), train

    def __call__(self, images: torch.Tensor) -> torch.Tensor:
        h, w = images.shape[-2:]
        ch, cw = crop_size(h, w)
        if self.train:
            top = int(torch.randint(0, h - ch + 1, ()).item())
            left = int(torch.randint(0, w - cw + 1, ()).item())
        else:
            top, left = (h - ch) // 2, (w - cw) // 2
        out = F.crop(images, top, left, ch, cw)
        out = F.resize(out, list(self.size), antialias=True)
        if self.train:
            out = color_jitter(out)
        return out.clamp(0.0, 1.0)
