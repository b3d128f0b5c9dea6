"""``g1-make-task-demos``: physics demonstrations exported as a LeRobot dataset, successes only."""

from __future__ import annotations

import json

import numpy as np
import pytest
from click.testing import CliRunner

from trajbooster_g1.tasksuite.dataset import LAYOUTS_FILE
from trajbooster_g1.tasksuite.layout import draw_layouts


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
    import pandas as pd

    from trajbooster_g1.tasksuite.config import G1TasksConfig
    from trajbooster_g1.tasksuite.layout import TaskLayout
    from trajbooster_g1.tasksuite.rollout import Rollout
    from trajbooster_g1.tasksuite.suite import G1Tasks

    out, _ = demos
    side = json.loads((out / LAYOUTS_FILE).read_text())["layouts"]
    first = next(iter(side.values()))
    lay = TaskLayout(first["task"], first["seed"], first["surface"], first["hand"], tuple(first["obj"]),
                     tuple(first["goal"]))
    df = pd.concat([pd.read_parquet(f) for f in sorted((out / "data").rglob("*.parquet"))])
    rows = df[df.episode_index == 0].sort_values("frame_index")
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
