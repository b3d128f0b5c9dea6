import numpy as np
import pytest
import torch

from trajbooster_gr00t.augment import ImageTransform, color_jitter
from trajbooster_gr00t.normalize import MinMax, pad_last


def test_minmax_round_trip_and_range():
    mm = MinMax(np.array([-1.0, 0.0, 2.0]), np.array([1.0, 10.0, 2.0]), np.array([0.0, 5.0, 2.0]))
    x = torch.tensor([[0.5, 2.5, 2.0], [-1.0, 10.0, 2.0]])
    n = mm.normalize(x)
    assert torch.allclose(n, torch.tensor([[0.5, -0.5, 0.0], [-1.0, 1.0, 0.0]]))
    assert torch.allclose(mm.unnormalize(n), x)
    assert mm.normalize(torch.tensor([[5.0, -3.0, 7.0]])).abs().max() <= 1.0  # clipped, constant dim -> 0


def test_minmax_from_stats_errors_name_the_feature():
    with pytest.raises(ValueError, match="'action' lack 'max'"):
        MinMax.from_stats({"min": [0.0], "mean": [0.0]}, "action")
    with pytest.raises(ValueError, match="non-finite"):
        MinMax.from_stats({"min": [0.0], "max": [np.nan], "mean": [0.0]}, "action")


def test_pad_never_truncates():
    assert pad_last(torch.ones(2, 5), 8, "s").shape == (2, 8)
    with pytest.raises(ValueError, match="70 dimensions, more than the head's maximum of 64"):
        pad_last(torch.ones(2, 70), 64, "observation.state")


def test_image_transform_shapes_and_determinism():
    img = torch.rand(2, 3, 40, 60)
    ev = ImageTransform((32, 32), train=False)
    assert ev(img).shape == (2, 3, 32, 32)
    assert torch.equal(ev(img), ev(img))
    tr = ImageTransform((32, 32), train=True)
    torch.manual_seed(0)
    a = tr(img)
    b = tr(img)
    assert a.shape == (2, 3, 32, 32) and not torch.equal(a, b)
    assert a.min() >= 0 and a.max() <= 1


def test_color_jitter_keeps_gray_gray_under_hue_shift():
    gray = torch.full((3, 8, 8), 0.4)
    out = color_jitter(gray)
    assert torch.allclose(out[0], out[1], atol=1e-5) and torch.allclose(out[1], out[2], atol=1e-5)
