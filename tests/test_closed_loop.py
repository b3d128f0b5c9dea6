"""Closed-loop evaluation in the core: intervals, tables, the blind baseline and the evaluation loop."""

from __future__ import annotations

import json

import numpy as np
import pytest
from scipy.stats import binomtest

from tests.broken.suites import ToySuite, ToySuiteConfig
from trajbooster.core.closed_loop import (
    OUTCOME_COLOURS,
    MeanTrajectoryActor,
    evaluate,
    format_table,
    summarize,
    video_grid,
    wilson,
)
from trajbooster.core.types import TaskOutcome

G1_DEMOS = "plugins/unitree_g1_target/trajbooster_g1/demos/data/g1_sim_demos"


@pytest.mark.parametrize("k,n", [(0, 40), (1, 40), (20, 40), (39, 40), (40, 40), (3, 7)])
def test_wilson_matches_scipy(k, n):
    ci = binomtest(k, n).proportion_ci(confidence_level=0.95, method="wilson")
    assert wilson(k, n) == pytest.approx((ci.low, ci.high), abs=2e-4)


def test_summarize_counts_per_bucket():
    def o(b, ok, fell=False):
        return TaskOutcome("t", "x", b, ok, fell, 1.0 if ok else None, 2.0)
    s = summarize([o("a", True), o("a", False, True), o("b", True), o("b", True)], ["a", "b"])["t"]
    assert (s["a"]["n"], s["a"]["successes"], s["a"]["falls"]) == (2, 1, 1)
    assert s["b"]["success_rate"] == 1.0 and s["all"]["successes"] == 3 and s["all"]["falls"] == 1


def test_video_grid_places_clips_and_holds_the_last_frame():
    clips = [np.full((3 + i, 4, 6, 3), 10 * (i + 1), np.uint8) for i in range(5)]
    g = video_grid(clips, columns=3)
    assert g.shape == (7, 8, 18, 3)
    assert (g[:, 4:8, 6:12] == 50).all()          # clip 4: row 1, column 1
    assert (g[6, 0:4, 0:6] == 10).all()           # clip 0 ended at frame 2 and holds
    assert (g[:, 4:8, 12:18] == 0).all()          # no sixth clip


def test_video_grid_labels_each_tile_with_its_outcome():
    clips = [np.full((2, 48, 64, 3), 100, np.uint8) for _ in range(3)]
    colours = [OUTCOME_COLOURS[w] for w in ("success", "fell", "fail")]
    g = video_grid(clips, columns=3, labels=["pick_place\n0.35-0.55 success", "handover\n0.95-1.10 fell", "x"],
                   colours=colours)
    for i, colour in enumerate(colours):
        tile = g[:, :, 64 * i:64 * (i + 1)]
        assert (tile[:, -1, 32] == colour).all() and (tile[:, 24, 0] == colour).all()   # the border
        assert (tile[:, 30, 32] == 100).all()                                          # the picture below the strip
    # text: bright pixels on the darkened strip, more for the long labels than for "x"
    bright = [[int((g[0, r:r + 10, 64 * i + 2:64 * (i + 1) - 2] > 150).sum()) for r in (0, 11)] for i in range(3)]
    assert all(n > 20 for n in bright[0] + bright[1])          # two lines of text each
    assert 0 < bright[2][0] < bright[0][0] / 3 and bright[2][1] == 0
    with pytest.raises(ValueError, match="2 labels for 3 clips"):
        video_grid(clips, labels=["a", "b"])


def test_blind_baseline_is_the_mean_demonstration():
    import os

    os.environ.setdefault("HF_HUB_OFFLINE", "1")
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    actor = MeanTrajectoryActor.from_dataset(G1_DEMOS, horizon=4)
    ds = LeRobotDataset("local/g1", root=G1_DEMOS, video_backend="pyav")
    by_task: dict[str, dict[int, list[np.ndarray]]] = {}
    for i in range(len(ds.hf_dataset)):
        row = ds.hf_dataset[i]
        task = ds.meta.tasks.index[int(row["task_index"])]
        by_task.setdefault(task, {}).setdefault(int(row["frame_index"]), []).append(np.asarray(row["action"]))
    task = sorted(by_task)[0]
    frames = by_task[task]
    expect = np.stack([np.mean(frames[f], 0) for f in (10, 11, 12, 13)])
    got = actor({"task": [task], "frame_index": np.array([10])})
    assert got.shape == (1, 4, expect.shape[1])
    np.testing.assert_allclose(got[0], expect, atol=1e-5)
    last = max(frames)
    tail = actor({"task": [task], "frame_index": np.array([last + 5])})[0]
    np.testing.assert_allclose(tail, np.repeat(np.mean(frames[last], 0)[None], 4, 0), atol=1e-5)
    with pytest.raises(KeyError, match="no demonstrations"):
        actor({"task": ["Juggle"], "frame_index": np.array([0])})


def test_evaluate_runs_every_actor_on_the_same_layouts(tmp_path):
    suite = ToySuite(ToySuiteConfig())
    seen = []

    def centre(obs):
        seen.append(1)
        return np.full((1, 2, 1), 0.5, np.float32)

    from trajbooster.core.closed_loop import PolicyActor

    class Centre:   # a policy backend that always predicts the centre
        def predict(self, observation, seed=None):
            return centre(observation)

    res = evaluate(suite, {"oracle": "oracle", "centre": PolicyActor(Centre(), seed=2, samples=1)}, episodes_per_cell=5,
                   seed=3, out_dir=tmp_path, notes={"centre": {"checkpoint": "ck/centre"}})
    assert res["settings"]["actors"] == {"oracle": {"kind": "reference"},
                                         "centre": {"kind": "policy", "seed": 2, "samples": 1, "fresh_noise": False,
                                                    "checkpoint": "ck/centre"}}
    assert res["actors"]["oracle"]["reach"]["all"]["success_rate"] == 1.0
    # the centre actor reaches only goals within 5 cm of 0.5: count them from the layouts themselves
    lays = suite.layouts("reach", 10, 3)
    assert res["actors"]["centre"]["reach"]["all"]["successes"] == sum(abs(x.goal - 0.5) < 0.05 for x in lays)
    assert len(seen) == 10
    on_disk = json.loads((tmp_path / "closed_loop.json").read_text())
    assert on_disk["actors"] == res["actors"]
    assert [e["layout"] for e in on_disk["episodes"]["oracle"]] == [e["layout"] for e in on_disk["episodes"]["centre"]]
    table = format_table(res)
    assert "oracle" in table and "100%" in table and "near" in table


def test_cli_refuses_a_blind_baseline_without_the_suites_tasks():
    """The old replay demos hold other tasks than the physics suite's: refused before any rollout, naming them."""
    from click.testing import CliRunner

    from trajbooster.core.cli import build_cli

    res = CliRunner().invoke(build_cli(), ["closed-loop", "configs/default.yaml", "--blind", G1_DEMOS])
    assert res.exit_code == 2, res.output
    assert "no demonstrations of" in res.output and "Put the carton on the blue disc" in res.output
    res = CliRunner().invoke(build_cli(), ["closed-loop", "configs/default.yaml"])
    assert res.exit_code == 2 and "nothing to score" in res.output


def test_evaluate_rolls_out_in_slices_with_the_video_budget_of_the_first_episodes():
    """Progress advances per slice of ``chunk`` layouts; the slices cover the task's layouts in order and ask
    for frames of exactly the first ``video_per_task`` of them."""
    calls = []

    class Recording(ToySuite):
        def rollout(self, actor, task, layouts, video=0):
            calls.append(([lay.seed for lay in layouts], video))
            return super().rollout(actor, task, layouts, video)

    suite = Recording(ToySuiteConfig())
    evaluate(suite, {"oracle": "oracle"}, episodes_per_cell=5, seed=3, video_per_task=4, chunk=3)
    assert [len(c[0]) for c in calls] == [3, 3, 3, 1]
    assert [s for c in calls for s in c[0]] == [lay.seed for lay in suite.layouts("reach", 10, 3)]
    assert sum(min(len(seeds), v) for seeds, v in calls) == 4
