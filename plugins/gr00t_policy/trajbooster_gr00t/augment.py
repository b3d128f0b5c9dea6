"""GR00T-style image preprocessing: crop to 95 %, resize, and (training only) colour jitter.

Training crops a random window of 95 % of the height and width; evaluation and inference crop the
centre window of the same size. Colour jitter uses GR00T's ranges (brightness 0.3, contrast 0.4,
saturation 0.5, hue 0.08) applied in that order. The hue shift is a rotation of the chroma plane in YIQ
space (a linear map; torchvision's HSV round trip costs ~2-9 ms per small image on a CPU, this ~0.05 ms).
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


def _u(spread: float) -> float:
    return 1.0 + (2.0 * float(torch.rand(())) - 1.0) * spread


def color_jitter(x: torch.Tensor) -> torch.Tensor:
    """Random brightness, contrast, saturation and hue of ``(..., 3, H, W)`` images in ``[0, 1]``.

    One draw of each factor per call (the same for every image in ``x``).
    """
    x = (x * _u(JITTER["brightness"])).clamp(0, 1)
    gray = torch.einsum("c,...chw->...hw", _GRAY.to(x), x)
    m = gray.mean(dim=(-2, -1), keepdim=True).unsqueeze(-3)
    x = ((x - m) * _u(JITTER["contrast"]) + m).clamp(0, 1)
    g = torch.einsum("c,...chw->...hw", _GRAY.to(x), x).unsqueeze(-3)
    x = ((x - g) * _u(JITTER["saturation"]) + g).clamp(0, 1)
    theta = 2 * math.pi * (2.0 * float(torch.rand(())) - 1.0) * JITTER["hue"]
    c, s = math.cos(theta), math.sin(theta)
    rot = torch.tensor([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])
    mat = (_YIQ2RGB @ rot @ _RGB2YIQ).to(x)
    return torch.einsum("dc,...chw->...dhw", mat, x).clamp(0, 1)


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
        ch, cw = max(1, int(round(CROP_SCALE * h))), max(1, int(round(CROP_SCALE * w)))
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
