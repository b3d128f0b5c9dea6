"""Train / predict / save / load / resume / post-train of the gr00t_flow backend on a tiny dataset."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from conftest import make_policy

from trajbooster.core.errors import EpisodeError
from trajbooster_gr00t.checkpoint import read_meta


def observation(batch: int = 2, state_dim: int = 6, hw=(32, 48), seed: int = 0):
    rng = np.random.default_rng(seed)
    return {"observation.state": rng.uniform(-1, 1, (batch, state_dim)).astype(np.float32),
            "observation.images.ego_view": rng.integers(0, 255, (batch, *hw, 3), dtype=np.uint8),
            "task": ["pick up the cube"] * batch}


@pytest.fixture(scope="module")
def ppt_run(triplet_dataset, tmp_path_factory):
    out = tmp_path_factory.mktemp("ppt")
    pol = make_policy()
    report = pol.train(triplet_dataset, stage="ppt", output_dir=out)
    return pol, report, out


def test_predict_before_training_says_what_to_do():
    with pytest.raises(RuntimeError, match=r"train\(\) or load\(\)"):
        make_policy().predict(observation())


def test_train_writes_checkpoint_and_curves(ppt_run):
    pol, report, out = ppt_run
    assert report.steps == 4 and np.isfinite(report.final_loss)
    assert (out / "checkpoint" / "model.safetensors").is_file()
    assert (out / "loss.png").stat().st_size > 1000
    rows = (out / "loss.csv").read_text().strip().splitlines()
    assert rows[0] == "step,loss,lr" and [r.split(",")[0] for r in rows[1:]] == ["2", "4"]
    meta = read_meta(out / "checkpoint")
    assert meta["spec"]["action_names"][-4:] == ["vx", "vy", "vyaw", "height"]
    assert set(meta["spec"]["action_groups"]) == {"left_arm", "right_arm", "left_hand", "right_hand", "base"}
    assert report.metrics["samples_per_s"] > 0


def test_predict_shape_units_and_seed(ppt_run):
    pol, _, _ = ppt_run
    obs = observation(batch=3)
    a = pol.predict(obs, seed=7)
    assert a.shape == (3, 16, 10) and a.dtype == np.float32
    lo, hi = pol.spec.action.min, pol.spec.action.max
    assert (a >= lo - 1e-5).all() and (a <= hi + 1e-5).all()  # physical units inside the data range
    assert np.array_equal(a, pol.predict(obs, seed=7))
    assert not np.array_equal(a, pol.predict(obs, seed=8))
    # batched prediction equals row-by-row prediction for the same noise
    one = pol.predict({k: v[:1] for k, v in obs.items()}, seed=7)
    assert one.shape == (1, 16, 10)
    np.testing.assert_allclose(one[0], a[0], atol=1e-5)  # 2e-7 measured; the rows themselves differ by ~2
    assert np.abs(a[0] - a[1]).max() > 0.1


def test_save_load_identical_predictions(ppt_run, tmp_path):
    pol, _, _ = ppt_run
    pol.save(tmp_path / "ck")
    other = make_policy(seed=123)  # different init: every weight must come from the checkpoint
    other.load(tmp_path / "ck")
    obs = observation(seed=4)
    assert np.array_equal(pol.predict(obs, seed=1), other.predict(obs, seed=1))


def test_bad_observations_name_the_field(ppt_run):
    pol, _, _ = ppt_run
    with pytest.raises(ValueError, match=r"observation.state must be \(B, 6\)"):
        pol.predict(observation(state_dim=5))
    obs = observation()
    del obs["observation.images.ego_view"]
    with pytest.raises(KeyError, match="observation.images.ego_view"):
        pol.predict(obs)
    obs = observation()
    obs["task"] = "one string"
    with pytest.raises(ValueError, match="'task' must be a list of 2"):
        pol.predict(obs)


def test_resume_continues_from_last_state(triplet_dataset, ppt_run, tmp_path):
    _, _, out = ppt_run
    done = make_policy().train(triplet_dataset, stage="ppt", output_dir=out)
    assert done.steps == 0  # already finished: nothing redone
    more = make_policy(ppt={"steps": 6, "batch_size": 8, "log_every": 2})
    rep = more.train(triplet_dataset, stage="ppt", output_dir=out)
    assert rep.steps == 2 and rep.metrics["total_steps"] == 6
    rows = (out / "loss.csv").read_text().strip().splitlines()[1:]
    assert [r.split(",")[0] for r in rows] == ["2", "4", "6"]


def test_post_train_from_ppt_with_frozen_parts(triplet_dataset, ppt_run, tmp_path):
    _, report, _ = ppt_run
    pol = make_policy(post_train={"steps": 3, "batch_size": 8, "freeze": ["backbone", "dit"]})
    rep = pol.train(triplet_dataset, stage="post_train", output_dir=tmp_path / "post", init_from=report.checkpoint)
    assert rep.steps == 3
    from safetensors.torch import load_file

    before = load_file(f"{report.checkpoint}/model.safetensors")
    after = load_file(f"{rep.checkpoint}/model.safetensors")
    frozen = [k for k in before if k.startswith(("backbone.", "head.model."))]
    trained = [k for k in before if k.startswith("head.action_decoder.")]
    assert frozen and all(torch.equal(before[k], after[k]) for k in frozen)
    assert any(not torch.equal(before[k], after[k]) for k in trained)


def test_unknown_freeze_part_is_a_config_error():
    with pytest.raises(Exception, match="freezable parts"):
        make_policy(post_train={"freeze": ["decoder"]})


def test_missing_dataset_and_camera_errors(tmp_path, triplet_dataset):
    with pytest.raises(EpisodeError, match="does not exist"):
        make_policy().train(tmp_path / "nope", stage="ppt", output_dir=tmp_path / "o")
    with pytest.raises(EpisodeError, match="observation.images.wrist_left") as info:
        make_policy(cameras=["wrist_left"]).train(triplet_dataset, stage="ppt", output_dir=tmp_path / "o")
    assert info.value.file.endswith("info.json")
    with pytest.raises(ValueError, match="unknown stage"):
        make_policy().train(triplet_dataset, stage="finetune", output_dir=tmp_path / "o")


def test_state_wider_than_64_is_refused():
    from trajbooster_gr00t.data import DataSpec
    from trajbooster_gr00t.normalize import MinMax

    wide = MinMax(np.zeros(70), np.ones(70), np.zeros(70))
    act = MinMax(np.zeros(4), np.ones(4), np.zeros(4))
    spec = DataSpec(tuple(map(str, range(70))), tuple("abcd"), {"all": (0, 4)}, wide, act, 30.0)
    with pytest.raises(ValueError, match="70 dimensions; the head takes at most 64"):
        make_policy().setup(spec)


def test_layouts_wider_than_the_head_are_named_before_any_data_exists():
    """A state wider than 64 is refused from the layout alone; an action wider than 32 only with the data
    (``test_wide_action``), since constant columns take no slot."""
    from trajbooster.core.types import Layout
    from trajbooster_gr00t.backend import Gr00tFlowPolicy

    cfg = make_policy().config
    s50, s70, act35 = (Layout.flat(g, [f"{g}{i}" for i in range(n)]) for g, n in (("s", 50), ("t", 70), ("b", 35)))
    assert Gr00tFlowPolicy.check_layouts(cfg, s50, act35) == []
    (problem,) = Gr00tFlowPolicy.check_layouts(cfg, s70, act35)
    assert problem == "observation.state has 70 dimensions; the head takes at most 64"


def test_closed_loop_actor_keeps_its_noise_unless_asked(ppt_run):
    """PolicyActor: the same observation gives the same chunk on every query by default (no mode jumps between
    successive chunks), new noise per query with ``fresh_noise``; it forwards the policy's channel names."""
    from trajbooster.core.closed_loop import PolicyActor

    pol, _, _ = ppt_run
    obs = observation()
    same = PolicyActor(pol, seed=4)
    assert np.array_equal(same(obs), same(obs))
    fresh = PolicyActor(pol, seed=4, fresh_noise=True)
    first, second = fresh(obs), fresh(obs)
    assert not np.array_equal(first, second)
    assert np.array_equal(first, pol.predict(obs, seed=5))        # seed + query number
    assert same.state_names == pol.spec.state_names and same.action_names[-4:] == ("vx", "vy", "vyaw", "height")


def test_closed_loop_actor_executes_the_mean_of_its_samples(ppt_run):
    """PolicyActor(samples=K): the chunk is the mean of K chunks sampled with seeds seed .. seed+K-1 (with
    fresh noise the next query moves on by K seeds)."""
    from trajbooster.core.closed_loop import PolicyActor

    pol, _, _ = ppt_run
    obs = observation()
    mean3 = PolicyActor(pol, seed=4, samples=3)
    expected = sum(pol.predict(obs, seed=s).astype(np.float64) for s in (4, 5, 6)) / 3.0
    np.testing.assert_allclose(mean3(obs), expected, rtol=1e-6, atol=1e-6)
    fresh = PolicyActor(pol, seed=4, samples=2, fresh_noise=True)
    fresh(obs)
    expected = (pol.predict(obs, seed=8).astype(np.float64) + pol.predict(obs, seed=9)) / 2.0
    np.testing.assert_allclose(fresh(obs), expected, rtol=1e-6, atol=1e-6)
    with pytest.raises(ValueError, match="samples"):
        PolicyActor(pol, samples=0)


def test_state_dropout_zeroes_whole_rows_at_its_rate():
    from trajbooster_gr00t.training import drop_state

    x = torch.rand(2000, 5) + 0.5          # no zero entries of its own
    assert torch.equal(drop_state(x, 0.0), x)
    assert not drop_state(x, 1.0).any()
    torch.manual_seed(0)
    y = drop_state(x, 0.3)
    zero = (y == 0).all(1)
    assert torch.equal(y[~zero], x[~zero])              # a kept row is untouched, a dropped one entirely zero
    assert 0.26 < zero.float().mean().item() < 0.34


def test_a_policy_trained_without_the_state_ignores_it_after_loading(ppt_run, tmp_path):
    """``state_dropout: 1`` survives save and load; predictions then do not depend on the state (with 0 they do)."""
    pol, _, _ = ppt_run
    a, b = observation(seed=1), observation(seed=1)
    b["observation.state"] = -a["observation.state"]
    assert not np.allclose(pol.predict(a, seed=2), pol.predict(b, seed=2))
    blind = make_policy(state_dropout=1.0)
    blind.model, blind.spec = pol.model, pol.spec
    blind.save(tmp_path / "ck")
    back = make_policy()
    back.load(tmp_path / "ck")
    assert back.config.state_dropout == 1.0
    np.testing.assert_array_equal(back.predict(a, seed=2), back.predict(b, seed=2))


def test_episode_clock_fills_the_last_state_slot_and_survives_loading(ppt_run, tmp_path):
    """``clock_s``: the last padded state slot holds the episode time, -1 at frame 0 to +1 at ``clock_s`` seconds
    and after; it survives save and load, predictions depend on ``frame_index``, and without one the error says
    what is missing."""
    pol, _, _ = ppt_run
    timed = make_policy(clock_s=2.0)
    timed.model, timed.spec = pol.model, pol.spec
    fps = pol.spec.fps
    frames = np.array([0, int(fps * 0.5), int(fps), int(fps * 2), int(fps * 7)])
    state_n = timed.norm_state(torch.zeros(len(frames), pol.spec.state.dim))
    got = timed.add_clock(state_n, torch.as_tensor(frames))[:, -1].numpy()
    expected = [-1.0 + 2.0 * min(f / fps, 2.0) / 2.0 for f in frames]   # seconds / clock_s, clipped, to [-1, 1]
    np.testing.assert_allclose(got, expected, atol=1e-6)
    assert torch.equal(timed.add_clock(state_n, torch.as_tensor(frames))[:, :-1], state_n[:, :-1])
    assert torch.equal(pol.add_clock(state_n, None), state_n)            # no clock: untouched
    timed.save(tmp_path / "ck")
    back = make_policy()
    back.load(tmp_path / "ck")
    assert back.config.clock_s == 2.0
    obs = observation(seed=3)
    early, late = dict(obs, frame_index=np.array([0, 0])), dict(obs, frame_index=np.array([int(fps * 2)] * 2))
    assert not np.allclose(back.predict(early, seed=1), back.predict(late, seed=1))
    with pytest.raises(ValueError, match="frame_index"):
        back.predict(obs, seed=1)


def test_clock_bands_hold_sine_and_cosine_pairs_before_the_clock(ppt_run, tmp_path):
    """``clock_bands``: the 2 x bands slots before the clock hold (sin, cos) of 2^k pi c per band k, c the clock;
    the other slots are untouched, and the setting survives save and load."""
    import math

    pol, _, _ = ppt_run
    banded = make_policy(clock_s=2.0, clock_bands=3)
    banded.model, banded.spec = pol.model, pol.spec
    fps = pol.spec.fps
    frames = np.array([0, int(fps * 0.3), int(fps * 1.1), int(fps * 5)])
    state_n = banded.norm_state(torch.zeros(len(frames), pol.spec.state.dim))
    out = banded.add_clock(state_n, torch.as_tensor(frames)).numpy()
    for row, f in zip(out, frames, strict=True):
        c = -1.0 + min(f / fps, 2.0)                       # seconds / clock_s, clipped, to [-1, 1]
        expected = [v for k in (1, 2, 4) for v in (math.sin(k * math.pi * c), math.cos(k * math.pi * c))]
        np.testing.assert_allclose(row[-7:-1], expected, atol=1e-5)
        assert row[-1] == pytest.approx(c, abs=1e-6)
    np.testing.assert_array_equal(out[:, :-7], state_n[:, :-7].numpy())
    banded.save(tmp_path / "ck")
    back = make_policy()
    back.load(tmp_path / "ck")
    assert back.config.clock_bands == 3
