"""Issue 22 part 6: the frame cache and batch order change the training speed, never what is trained on."""

from __future__ import annotations

import pytest
import torch
from conftest import make_policy

from trajbooster_gr00t.augment import ImageTransform, augment_batch, jitter_with, stored_size
from trajbooster_gr00t.data import open_lerobot
from trajbooster_gr00t.train_data import ShuffledBatches, TrainSamples, _to_stored


@pytest.fixture(scope="module")
def lr_ds(triplet_dataset):
    return open_lerobot(triplet_dataset, horizon=16, fps=30.0, episodes=[0, 2, 5])


def test_rows_match_lerobots_own_items(lr_ds):
    """Every row's state, 16-step action chunk, pad flags, instruction and stored frame equal what LeRobot's
    ``__getitem__`` (delta_timestamps, per-frame video decoding) gives for that frame."""
    s = TrainSamples(lr_ds, ["ego_view"], (32, 32), augment=False)
    assert len(s) == len(lr_ds) == 120 and s.cached_rows == 120
    for i in [0, 1, 17, 30, 39, 40, 63, 79, 80, 119]:
        item = lr_ds[i]
        assert torch.equal(s.state[i], item["observation.state"].float())
        assert torch.equal(s.action[i], item["action"].float())
        assert torch.equal(s.action_is_pad[i], item["action_is_pad"])
        assert s.tasks[int(s.task_index[i])] == item["task"]
        want = _to_stored(item["observation.images.ego_view"], s.frame_size)
        assert torch.equal(s.frames(torch.tensor([i]))[0, 0], want)
    assert s.action_is_pad[39].sum() == 15 and not s.action_is_pad[24].any()  # last frame of episode 0


def test_cache_budget_keeps_what_fits_and_decodes_the_rest(lr_ds):
    full = TrainSamples(lr_ds, ["ego_view"], (32, 32), augment=False)
    per_frame_mib = 3 * full.frame_size[0] * full.frame_size[1] / 2**20
    part = TrainSamples(lr_ds, ["ego_view"], (32, 32), augment=False, cache_mb=45 * per_frame_mib)
    off = TrainSamples(lr_ds, ["ego_view"], (32, 32), augment=False, cache=False)
    assert part.cached_rows == 40 and off.cached_rows == 0 and part.cache_bytes <= 45 * per_frame_mib * 2**20
    rows = torch.arange(120)
    assert torch.equal(full.frames(rows), part.frames(rows)) and torch.equal(full.frames(rows), off.frames(rows))


def test_cache_fill_shows_progress_per_episode(lr_ds):
    import io

    from trajbooster.core import progress

    out = io.StringIO()
    with progress.LineReporter(out, every=60.0) as rep, progress.use_reporter(rep):
        TrainSamples(lr_ds, ["ego_view"], (32, 32), augment=False)
    text = out.getvalue()
    assert "frame cache" in text and "finished 3/3" in text


def test_stored_size_is_the_smallest_whose_crop_is_the_image():
    assert stored_size((128, 128), (64, 64)) == (67, 67)  # round(0.95 * 67) = 64, round(0.95 * 66) = 63
    assert stored_size((32, 48), (32, 32)) == (32, 34)  # never upsampled beyond the source
    frames = torch.randint(0, 256, (2, 1, 3, 67, 67), dtype=torch.uint8)
    centre = augment_batch(frames, (64, 64), None, train=False)
    assert torch.equal(centre, frames[..., 1:65, 1:65].float() / 255)  # a crop, no resampling


def test_batched_centre_crop_equals_the_evaluation_transform():
    frames = torch.randint(0, 256, (3, 2, 3, 40, 60), dtype=torch.uint8)
    want = ImageTransform((32, 32), train=False)(frames.float() / 255)
    assert torch.allclose(augment_batch(frames, (32, 32), None, train=False), want, atol=1e-6)


def test_batched_jitter_draws_per_image():
    x = torch.full((2, 3, 4, 4), 0.5)
    u = torch.tensor([[1.0, 0.5, 0.5, 0.5], [0.0, 0.5, 0.5, 0.5]])  # brightness 1.3 / 0.7, others neutral
    out = jitter_with(x, u)
    assert torch.allclose(out[0], torch.full((3, 4, 4), 0.65), atol=1e-5)
    assert torch.allclose(out[1], torch.full((3, 4, 4), 0.35), atol=1e-5)
    frames = torch.randint(0, 256, (8, 1, 3, 34, 34), dtype=torch.uint8)
    a = augment_batch(frames, (32, 32), torch.Generator().manual_seed(1), train=True)
    b = augment_batch(frames, (32, 32), torch.Generator().manual_seed(1), train=True)
    c = augment_batch(frames, (32, 32), torch.Generator().manual_seed(2), train=True)
    assert torch.equal(a, b) and not torch.equal(a, c) and a.min() >= 0 and a.max() <= 1


def test_batch_order_depends_on_seed_and_epoch_only():
    s = ShuffledBatches(10, 4, seed=3, drop_last=True)
    first = list(s)
    assert len(first) == 2 == len(s) and sorted(sum((b for b, _ in first), [])) != list(range(8))  # shuffled
    assert list(s) == first
    s.skip = 1
    assert list(s) == first[1:]
    s.epoch, s.skip = 1, 0
    assert list(s) != first


def _weights(triplet_dataset, out, **ppt) -> dict[str, torch.Tensor]:
    from safetensors.torch import load_file

    pol = make_policy(ppt={"steps": 3, "batch_size": 4, "log_every": 3, **ppt})
    pol.train(triplet_dataset, stage="ppt", output_dir=out)
    return load_file(out / "checkpoint" / "model.safetensors")


def test_cache_workers_and_optimiser_do_not_change_the_weights(triplet_dataset, tmp_path):
    """Frame cache on / off and a DataLoader worker train bitwise-equal weights; the fused AdamW equals the
    for-loop one up to rounding; turning augmentation off does change them (the comparison can fail)."""
    base = _weights(triplet_dataset, tmp_path / "a")
    same = _weights(triplet_dataset, tmp_path / "b", cache=False, num_workers=1)
    assert all(torch.equal(base[k], same[k]) for k in base)
    def gap(w):
        return max(float((base[k] - w[k]).abs().max()) for k in base)

    # 3 steps at lr 1e-3: AdamW's step is ~1e-3 per weight; the fused kernel rounds differently (measured 1e-5
    # where the gradient is near eps), while different training data moves weights by whole steps
    assert gap(_weights(triplet_dataset, tmp_path / "c", optimizer="for_loop")) < 1e-4
    assert gap(_weights(triplet_dataset, tmp_path / "d", augment=False)) > 1e-3
