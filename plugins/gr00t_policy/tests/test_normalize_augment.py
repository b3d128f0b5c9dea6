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


def test_dataset_normalisation_spans_the_data_minimum_to_maximum():
    """On the kit's tiny LeRobot dataset (written by the core exporter), the action and state normalisers read
    from ``meta/stats.json`` map each column's smallest frame value to -1 and largest to +1, as computed here
    from the data parquet with pandas; the mean maps to its own place in between, and unnormalise inverts."""
    import pandas as pd

    from trajbooster.testing.datasets import kit_dataset
    from trajbooster_gr00t.data import read_spec

    root = kit_dataset()
    spec = read_spec(root, cameras=())
    frames = pd.concat([pd.read_parquet(p) for p in sorted((root / "data").rglob("*.parquet"))])
    for key, mm in (("action", spec.action), ("observation.state", spec.state)):
        values = np.stack(frames[key].to_numpy()).astype(np.float64)
        lo, hi, mean = values.min(0), values.max(0), values.mean(0)
        np.testing.assert_allclose(mm.min, lo, rtol=1e-6, atol=1e-6)
        np.testing.assert_allclose(mm.max, hi, rtol=1e-6, atol=1e-6)
        wide = hi - lo > 1e-6
        x = torch.tensor(np.stack([lo, hi, mean]))
        n = mm.normalize(x).numpy()
        np.testing.assert_allclose(n[0, wide], -1.0, atol=1e-5)
        np.testing.assert_allclose(n[1, wide], 1.0, atol=1e-5)
        np.testing.assert_allclose(n[2, wide], (2 * (mean - lo) / (hi - lo) - 1)[wide], atol=1e-5)
        np.testing.assert_allclose(mm.unnormalize(torch.tensor(n)).numpy()[:, wide], x.numpy()[:, wide], atol=1e-5)
