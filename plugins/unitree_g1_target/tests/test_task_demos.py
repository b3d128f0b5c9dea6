"""``g1-make-task-demos``: physics demonstrations exported as a LeRobot dataset, successes only."""

from __future__ import annotations

import json

import numpy as np
import pytest
from click.testing import CliRunner

from trajbooster_g1.tasksuite.dataset import LAYOUTS_FILE
from trajbooster_g1.tasksuite.layout import draw_layouts


def frames_by_episode(root):
    """A LeRobot v3 dataset's frame rows (parquet), one frame-ordered DataFrame per episode index."""
    import pandas as pd

    df = pd.concat([pd.read_parquet(f) for f in sorted((root / "data").rglob("*.parquet"))])
    return {int(e): g.sort_values("frame_index") for e, g in df.groupby("episode_index")}


@pytest.fixture(scope="module")
def demos(tmp_path_factory):
    from trajbooster.core.cli import build_cli

    out = tmp_path_factory.mktemp("task_demos") / "ds"
    res = CliRunner().invoke(build_cli(), ["g1-make-task-demos", str(out), "--episodes-per-task", "4",
                                           "--task", "pick_place", "--image-size", "32"])
    assert res.exit_code == 0, res.output
    return out, res.output


def test_exports_the_successful_demonstrations_with_the_waist(demos):
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    out, _ = demos
    side = json.loads((out / LAYOUTS_FILE).read_text())
    summary, layouts = side["summary"], side["layouts"]
    assert summary["episodes"] == 4 and summary["kept"] == len(layouts) >= 3
    assert summary["kept"] + len(summary["left_out"]) == 4
    assert all("cm from the goal" in why or "lifted" in why or "fell" in why for why in summary["left_out"].values())
    # the exported layouts are the first training layouts, in order, minus the failures
    train = {f"pick_place_{lay.seed}": lay.to_dict() for lay in draw_layouts("pick_place", 4, 0, "train")}
    assert set(layouts) <= set(train) and all(layouts[k] == {**train[k], "obj": list(train[k]["obj"]),
                                                             "goal": list(train[k]["goal"])} for k in layouts)
    ds = LeRobotDataset("local/task_demos", root=out, video_backend="pyav")
    assert ds.meta.total_episodes == summary["kept"]
    names = ds.meta.features["action"]["names"]
    assert names[28:] == ["waist_yaw_joint", "vx", "vy", "vyaw", "height"]
    state = ds.meta.features["observation.state"]["names"]
    assert {"waist_yaw_joint", "waist_roll_joint", "waist_pitch_joint"} <= set(state)
    frame = ds[0]
    assert tuple(frame["observation.images.ego_view"].shape) == (3, 32, 32)
    # the demonstrator turns the waist yaw: it moves in the recorded actions
    act = np.stack([ds[i]["action"].numpy() for i in range(0, ds.meta.episodes["length"][0], 10)])
    assert np.ptp(act[:, names.index("waist_yaw_joint")]) > 0.02


def test_every_frame_carries_its_episode_s_scene(demos):
    """``observation.scene``: the sidecar layout's object start and goal x, y, the same on every frame."""
    out, _ = demos
    info = json.loads((out / "meta" / "info.json").read_text())
    assert info["features"]["observation.scene"]["names"] == ["obj_x", "obj_y", "obj_z", "goal_x", "goal_y"]
    layouts = json.loads((out / LAYOUTS_FILE).read_text())["layouts"]
    ids = [r["episode_id"] for r in json.loads((out / "meta" / "trajbooster_episodes.json").read_text())]
    for ep, rows in frames_by_episode(out).items():
        lay = layouts[ids[ep]]
        scene = np.stack(rows["observation.scene"].to_numpy())
        np.testing.assert_allclose(scene, np.tile([*lay["obj"], lay["goal"][0], lay["goal"][1]], (len(rows), 1)),
                                   atol=1e-6)


def test_progress_lines_when_not_a_terminal(demos):
    _, output = demos
    assert "demonstrating in physics" in output and "rendering head camera" in output
    assert "kept" in output.splitlines()[-1] or any(line.startswith("wrote") for line in output.splitlines())


def test_replaying_an_exported_demonstration_succeeds_in_the_rollout(demos):
    """The exported actions reproduce the demonstration: played open loop through the suite's rollout (servos
    and worker, no IK) on the same layout, the carton is placed again. Checks that the export and the rollout
    agree on channels and the start pose (left and right swapped, it fails; played 1.5 s early it still
    succeeds, since the scene does not move). The rollout's observations are the recorded ones: the first
    exactly (a policy is first asked in the state every demonstration starts from; with a hold before the
    recorded frames the robot had squatted, 0.99 rad off), later ones within the servos' replay error."""

    from trajbooster_g1.tasksuite.config import G1TasksConfig
    from trajbooster_g1.tasksuite.layout import TaskLayout
    from trajbooster_g1.tasksuite.rollout import Rollout
    from trajbooster_g1.tasksuite.suite import G1Tasks

    out, _ = demos
    side = json.loads((out / LAYOUTS_FILE).read_text())["layouts"]
    first = next(iter(side.values()))
    lay = TaskLayout(first["task"], first["seed"], first["surface"], first["hand"], tuple(first["obj"]),
                     tuple(first["goal"]))
    rows = frames_by_episode(out)[0]
    actions = np.stack(rows["action"].to_numpy())
    states = np.stack(rows["observation.state"].to_numpy())
    info = json.loads((out / "meta" / "info.json").read_text())
    seen: dict[int, np.ndarray] = {}

    class Replay:
        action_names = info["features"]["action"]["names"]
        state_names = info["features"]["observation.state"]["names"]

        def __call__(self, obs):
            seen[int(obs["frame_index"][0])] = obs["observation.state"][0]
            idx = np.minimum(int(obs["frame_index"][0]) + np.arange(16), len(actions) - 1)
            return actions[idx][None].astype(np.float32)

    model = G1Tasks(G1TasksConfig()).model
    res = Rollout(model, image_size=32).run(Replay(), [lay], duration=len(actions) / 30 + 1.0)[0]
    assert res.success and not res.fell, res.info
    np.testing.assert_allclose(seen[0], states[0], atol=1e-3)
    later = [f for f in seen if 0 < f < len(states)]
    assert len(later) > 10
    assert max(np.abs(seen[f] - states[f]).max() for f in later) < 0.25


def test_dagger_labels_the_policy_states_with_the_demonstration_actions(demos, tmp_path):
    """A DAgger round with two actors on the demonstrations' layouts: one that stands still (states far from
    the demonstrations') and, in a second round, one that replays each layout's own demonstration. Every
    corrective frame carries the demonstration's action of the same frame (read back from both datasets'
    parquet files), the still actor's states stay at the start pose while the labels move, the replaying
    actor's states are the demonstration's, and the joined dataset loads in LeRobot with the demonstrations
    first. Labels shifted by one frame, or the corrective states taken from the demonstration, fail it."""
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    from trajbooster_g1.tasksuite.dagger import DAGGER_FILE, make_dagger_dataset, read_demos

    out, _ = demos
    demo_eps = read_demos(out)
    info = json.loads((out / "meta" / "info.json").read_text())
    names = info["features"]["action"]["names"]

    class Still:
        action_names = names

        def __call__(self, obs):
            n = len(obs["task"])
            return np.tile(demo_eps[0]["action"][0], (n, 16, 1)).astype(np.float32)

    class Replay:
        action_names = names

        def __call__(self, obs):
            f = int(obs["frame_index"][0])
            return np.stack([d["action"][np.minimum(f + np.arange(16), len(d["action"]) - 1)]
                             for d in demo_eps[:len(obs["task"])]]).astype(np.float32)

    demo_rows = frames_by_episode(out)
    n_demo = len(demo_rows)
    for actor, name in ((Still(), "still"), (Replay(), "replay")):
        joined = tmp_path / name
        side = make_dagger_dataset(out, actor, joined, episodes=[0, 1])
        assert side["demo_episodes"] == n_demo and side["rolled_out"] == [0, 1]
        assert json.loads((joined / DAGGER_FILE).read_text())["demo_episodes"] == n_demo
        rows = frames_by_episode(joined)
        assert len(rows) == n_demo + 2
        for k in range(2):
            demo, corr = demo_rows[k], rows[n_demo + k]
            a_demo, a_corr = np.stack(demo["action"].to_numpy()), np.stack(corr["action"].to_numpy())
            s_demo, s_corr = np.stack(demo["observation.state"].to_numpy()), np.stack(corr["observation.state"].to_numpy())
            t = len(a_corr)
            assert t > 100
            # the corrective episode keeps its layout's scene, so the joined dataset has one feature set
            np.testing.assert_allclose(np.stack(corr["observation.scene"].to_numpy()),
                                       np.stack(demo["observation.scene"].to_numpy())[:1].repeat(t, 0), atol=1e-6)
            np.testing.assert_array_equal(a_corr, a_demo[:t])
            # the demonstrations themselves are copied unchanged
            np.testing.assert_array_equal(np.stack(rows[k]["action"].to_numpy()), a_demo)
            arms = slice(0, 14)
            if name == "still":
                assert np.abs(s_corr[:, arms] - s_corr[0, arms]).max() < 0.15   # it did not move
                assert np.abs(s_corr[t // 2, arms] - s_demo[t // 2, arms]).max() > 0.3   # the demonstration did
            else:
                assert np.abs(s_corr[:, arms] - s_demo[:t, arms]).max() < 0.25
        ds = LeRobotDataset("local/dagger", root=joined, video_backend="pyav")
        assert ds.meta.total_episodes == n_demo + 2
        assert tuple(ds[int(ds.meta.episodes["dataset_from_index"][n_demo])]["observation.images.ego_view"].shape) \
            == (3, 32, 32)


def test_corrective_episode_stops_at_the_fall():
    from trajbooster_g1.tasksuite.dagger import corrective_episode
    from trajbooster_g1.tasksuite.layout import draw_layout
    from trajbooster_g1.tasksuite.rollout import ACTION_LAYOUT, STATE_LAYOUT

    demo = {"episode_id": "pick_place_1", "layout": draw_layout("pick_place", 1), "fps": 30.0,
            "action": np.arange(20 * ACTION_LAYOUT.dim, dtype=np.float32).reshape(20, -1)}
    frames = np.zeros((25, 8, 8, 3), np.uint8)
    states = np.ones((25, STATE_LAYOUT.dim), np.float32)
    ep = corrective_episode(demo, frames, states, stop=7)
    assert ep.num_frames == 7 and np.array_equal(ep.action, demo["action"][:7])
    assert corrective_episode(demo, frames, states, stop=99).num_frames == 20   # the demonstration's end
    from trajbooster.core.errors import EpisodeError

    with pytest.raises(EpisodeError, match="pick_place_1"):
        corrective_episode(demo, frames, states, stop=1)
