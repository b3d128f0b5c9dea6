"""The offline bars: hand-made frames with literal expectations, and the evaluation's bar scores against an
independent computation from the dataset's parquet files."""

from __future__ import annotations

import json

import numpy as np
import pytest
from conftest import make_policy, parquet_columns

from trajbooster_gr00t.baselines import Bars, Frames, chunks
from trajbooster_gr00t.data import DataSpec
from trajbooster_gr00t.normalize import MinMax

TRAIN = Frames(state=np.array([[0.0, 1.0], [0.0, 2.0], [0.0, 3.0], [5.0, 10.0]]),
               action=np.array([[2.0, 0.1], [3.0, 0.1], [4.0, 0.1], [11.0, 0.1]]),
               episode=np.array([0, 0, 0, 1]), frame=np.array([0, 1, 2, 0]))
# action "b" also is a state channel (a joint); "vx" is not (a base command) and never changes in TRAIN.
SPEC = DataSpec(state_names=("a", "b"), action_names=("b", "vx"), action_groups={"all": (0, 2)},
                state=MinMax(np.array([0.0, 0.0]), np.array([10.0, 20.0]), np.zeros(2)),
                action=MinMax(np.array([0.0, -1.0]), np.array([20.0, 1.0]), np.zeros(2)), fps=30.0)


def _n(b, vx):  # physical action -> normalised, written out: 2 (x - lo) / span - 1
    return [2 * b / 20 - 1, 2 * (vx + 1) / 2 - 1]


def test_chunks_stay_inside_their_episode():
    c = chunks(TRAIN, 2)
    np.testing.assert_array_equal(c[:, :, 0], [[2, 3], [3, 4], [4, 4], [11, 11]])


def test_bars_on_hand_made_frames():
    bars = Bars(SPEC, TRAIN, horizon=2)
    assert bars.constant.tolist() == [False, True]
    mean = bars.mean(1)
    np.testing.assert_allclose(mean, [[_n(5.0, 0.1)] * 2])
    state = np.array([[0.0, 7.0], [5.0, 9.0]])
    np.testing.assert_allclose(bars.copy_state(state), [[_n(7.0, 0.1)] * 2, [_n(9.0, 0.1)] * 2])
    prev = np.array([[np.nan, np.nan], [12.0, 0.5]])
    np.testing.assert_allclose(bars.repeat_previous(state, prev), [[_n(7.0, 0.1)] * 2, [_n(12.0, 0.5)] * 2])
    # normalised states (2 x / span - 1): train (-1, -.9) (-1, -.8) (-1, -.7) (0, 0); the query (0, 2.2) ->
    # (-1, -.78) is nearest to the second training frame (its chunk: 3, 4), (4.6, 9) -> (-.08, -.1) to the fourth
    nn = bars.nearest_neighbour(np.array([[0.0, 2.2], [4.6, 9.0]]))
    np.testing.assert_allclose(nn, [[_n(3.0, 0.1), _n(4.0, 0.1)], [_n(11.0, 0.1), _n(11.0, 0.1)]])
    with pytest.raises(ValueError, match="no training frames"):
        Bars(SPEC, Frames(np.zeros((0, 2)), np.zeros((0, 2)), np.zeros(0, int), np.zeros(0, int)), 2)


@pytest.fixture(scope="module")
def evaluated(triplet_dataset, tmp_path_factory):
    pol = make_policy(ppt={"steps": 2, "batch_size": 8, "episodes": [0, 1, 2, 3, 4, 5]}, eval_stride=1,
                      eval_samples=3)
    pol.train(triplet_dataset, stage="ppt", output_dir=tmp_path_factory.mktemp("bars"))
    return pol, pol.evaluate(triplet_dataset, [6, 7], train_episodes=[0, 1, 2, 3, 4, 5])


def test_bar_scores_match_an_independent_computation(evaluated, triplet_dataset):
    pol, m = evaluated
    d = parquet_columns(triplet_dataset)
    stats = json.loads((triplet_dataset / "meta" / "stats.json").read_text())["action"]
    lo, hi = np.asarray(stats["min"]), np.asarray(stats["max"])
    span = np.where(hi - lo > 1e-8, hi - lo, 1.0)

    def norm(a):
        return np.where(hi - lo > 1e-8, np.clip(2 * (a - lo) / span - 1, -1, 1), 0.0)

    ep, fr, act = d["episode_index"], d["frame_index"], d["action"]
    train = np.isin(ep, [0, 1, 2, 3, 4, 5])
    mean_n = norm(act[train].mean(axis=0))
    varying = act[train].max(axis=0) - act[train].min(axis=0) > 1e-8
    horizon = pol.config.action_horizon
    sq_mean, sq_prev, n = 0.0, 0.0, 0
    for e in (6, 7):
        rows = np.flatnonzero(ep == e)
        rows = rows[np.argsort(fr[rows])]
        for k in range(len(rows)):
            future = rows[k:k + horizon]  # the recorded chunk, real steps only (no padding)
            gt = norm(act[future])[:, varying]
            sq_mean += ((mean_n[varying] - gt) ** 2).sum()
            if k > 0:
                sq_prev += ((norm(act[rows[k - 1]])[varying] - gt) ** 2).sum()
            n += len(future)
    assert m["scored_action_dims"] == varying.sum() and m["constant_action_dims"] == (~varying).sum()
    assert m["num_steps"] == n
    assert m["mean_baseline_mse"] == pytest.approx(sq_mean / (n * varying.sum()), rel=1e-6)
    # repeat_previous: frame 0 of an episode uses copy_state, so compare the rest only through a bound
    assert m["repeat_previous_mse"] >= sq_prev / (n * varying.sum()) - 1e-9
    for key in ("copy_state_mse", "nearest_neighbour_mse", "mse_mean_of_k", "mae_physical/left_arm"):
        assert np.isfinite(m[key]), key
    assert m["eval_samples"] == 3 and m["bar_episodes"] == 6


def test_bars_do_not_see_held_out_episodes(evaluated, triplet_dataset):
    pol, m = evaluated
    # the same evaluation with the held-out episodes among the bars' data gives a different mean bar
    leaked = pol.evaluate(triplet_dataset, [6, 7], train_episodes=[0, 1, 2, 3, 4, 5, 6, 7])
    assert leaked["mean_baseline_mse"] != pytest.approx(m["mean_baseline_mse"], rel=1e-9)
    assert pol.evaluate(triplet_dataset, [6, 7])["mean_baseline_mse"] == pytest.approx(m["mean_baseline_mse"])
