"""G1 demos end to end: a short scripted episode -> g1_hierarchical retarget -> head video -> LeRobot v3 -> load;
chase-camera replay of a retargeted episode; the scripted object attachment."""

import json

import numpy as np
import pytest
from click.testing import CliRunner

from trajbooster_g1.demos.cli import g1_make_demos
from trajbooster_g1.demos.generate import default_components, draw_scripts, load_scenes, retarget_scripts
from trajbooster_g1.demos.render import ObjectTracker, render_episode, render_target_episode
from trajbooster_g1.demos.replay import Replayer
from trajbooster_g1.demos.scene import Box, DemoScene, SceneObject, build_scene_model
from trajbooster_g1.demos.tasks import VARIANTS
from trajbooster_g1.retarget.output import ACTION_LAYOUT, STATE_LAYOUT

TABLE_76 = next(v for v in VARIANTS if v.key == "table_76")


@pytest.fixture(scope="module")
def short_episode():
    """One 1.4 s retargeted table_76 episode and its scene."""
    items = draw_scripts(1, seed=3, variants=[TABLE_76], time_scale=0.2)
    model, hands = default_components(num_envs=1)
    (ep,) = retarget_scripts(items, model, hands)
    return ep, items[0][2].scene


def test_cli_short_episode_exports_and_loads(tmp_path, monkeypatch):
    monkeypatch.setenv("HF_HUB_OFFLINE", "1")
    out = tmp_path / "demos"
    res = CliRunner().invoke(g1_make_demos, [str(out), "--episodes-per-task", "1", "--task", "table_76",
                                             "--time-scale", "0.2", "--image-size", "32",
                                             "--min-valid-fraction", "0"])
    assert res.exit_code == 0, res.output
    assert "1 x Place the box in the middle of the table" in res.output and "ms/frame at 32x32" in res.output
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    ds = LeRobotDataset("trajbooster/g1_sim_demos", root=out, video_backend="pyav")
    assert ds.num_episodes == 1 and ds.fps == 30
    assert ds.features["observation.state"]["names"] == list(STATE_LAYOUT.names)
    assert ds.features["action"]["names"] == list(ACTION_LAYOUT.names)
    assert ds.features["observation.images.ego_view"]["shape"] == (32, 32, 3)
    item = ds[len(ds) // 2]
    assert item["task"] == TABLE_76.instruction
    img = item["observation.images.ego_view"]
    assert tuple(img.shape) == (3, 32, 32) and float(img.std()) > 0.02
    assert item["observation.state"].shape == (47,) and item["action"].shape == (32,)
    assert json.loads((out / "meta/modality.json").read_text())["video"] == {
        "ego_view": {"original_key": "observation.images.ego_view"},
        "rs_view": {"original_key": "observation.images.ego_view"}}
    assert list(load_scenes(out)) == ["table_76_000"]


def test_cli_rejects_unknown_task(tmp_path):
    res = CliRunner().invoke(g1_make_demos, [str(tmp_path / "x"), "--task", "handover"])
    assert res.exit_code != 0 and "unknown --task" in res.output and "low_shelf" in res.output


def test_replay_reproduces_the_achieved_wrists(short_episode):
    ep, _ = short_episode
    import mujoco

    model = build_scene_model(None)
    rp = Replayer(model)
    q = rp.qpos(ep)
    data = mujoco.MjData(model)
    err = []
    for t in range(ep.num_frames):
        data.qpos[:] = q[t]
        mujoco.mj_kinematics(model, data)
        err.append(np.linalg.norm(data.site_xpos[rp.sites] - ep.ee_pos[t], axis=-1))
    assert np.max(err) < 0.01  # the fitted waist closes the gap the missing waist state would leave


def test_render_target_episode_shape_and_content(short_episode):
    ep, scene = short_episode
    frames = render_target_episode(ep, 48, 64)
    assert frames.shape == (ep.num_frames, 48, 64, 3) and frames.dtype == np.uint8
    assert frames.std() > 10 and np.abs(frames[0].astype(int) - frames[-1].astype(int)).mean() > 0.5
    with_scene = render_target_episode(ep, 48, 64, scene)
    assert not np.array_equal(with_scene[0], frames[0])  # the table and box are drawn
    head = render_episode(ep, 32, 32, scene, camera="head")
    assert head.shape == (ep.num_frames, 32, 32, 3) and head.std() > 10
    with pytest.raises(ValueError, match="cameras are"):
        render_episode(ep, 32, 32, camera="wrist")


def test_object_follows_a_closed_hand_and_lands_on_the_support():
    scene = DemoScene((Box((0.5, 0.0, 0.3), (0.2, 0.4, 0.3)),), SceneObject("box", (0.03, 0.03, 0.05), (0.5, 0.0, 0.65)))
    tr = ObjectTracker(scene)
    eye = np.repeat(np.eye(3)[None], 2, 0)
    # right wrist placed so its grasp point is on the object; left hand far away
    wrists = np.array([[0.2, 0.3, 0.9], [0.44, -0.045, 0.65]])
    tr.update(wrists, eye, np.array([0.0, 0.2]))
    assert tr.held is None and np.allclose(tr.pos, (0.5, 0.0, 0.65))
    tr.update(wrists, eye, np.array([0.0, 0.9]))
    assert tr.held == 1
    moved = wrists + [[0, 0, 0], [0.0, 0.1, 0.2]]
    tr.update(moved, eye, np.array([0.0, 1.0]))
    assert np.allclose(tr.pos, (0.5, 0.1, 0.85))
    tr.update(moved, eye, np.array([0.0, 0.1]))  # open: set down on the support top (0.6 m)
    assert tr.held is None and np.allclose(tr.pos, (0.5, 0.1, 0.65)) and tr.grasps == 1
    far = wrists + [[0, 0, 0], [0.0, 0.0, 0.3]]
    tr.update(far, eye, np.array([0.0, 1.0]))  # closing far from the object grasps nothing
    assert tr.held is None


def test_object_released_under_a_shelf_lands_on_the_table_below():
    table = Box((0.5, 0.0, 0.3), (0.2, 0.4, 0.3))  # top 0.6 m
    shelf = Box((0.5, 0.0, 1.0), (0.2, 0.4, 0.015))  # board with its top at 1.015 m, over the same footprint
    scene = DemoScene((table, shelf), SceneObject("box", (0.03, 0.03, 0.05), (0.5, 0.0, 1.065)))
    tr = ObjectTracker(scene)
    eye = np.repeat(np.eye(3)[None], 2, 0)
    on_shelf = np.array([[0.2, 0.3, 0.9], [0.44, -0.045, 1.065]])
    tr.update(on_shelf, eye, np.array([0.0, 0.9]))
    assert tr.held == 1
    lowered = on_shelf + [[0, 0, 0], [0.0, 0.0, -0.40]]  # object bottom at 0.615 m, under the shelf
    tr.update(lowered, eye, np.array([0.0, 1.0]))
    tr.update(lowered, eye, np.array([0.0, 0.1]))
    assert tr.held is None and tr.pos[2] == pytest.approx(0.65)  # on the table (0.6 m), not on the shelf


@pytest.fixture(scope="module")
def real_speed_episode():
    """One table_76 episode at its scripted speed (6.6 s), tracked within millimetres, and its scene."""
    items = draw_scripts(1, seed=3, variants=[TABLE_76])
    model, hands = default_components(num_envs=1)
    (ep,) = retarget_scripts(items, model, hands)
    return ep, items[0][2].scene


def test_inferred_scene_finds_the_scripted_object_and_table(real_speed_episode):
    import dataclasses

    from trajbooster_g1.demos.inferred import inferred_scene

    ep, scene = real_speed_episode  # the scene the script was written for, unknown to the guess
    guess = inferred_scene(ep)
    assert guess is not None
    assert np.linalg.norm(np.subtract(guess.obj.start, scene.obj.start)) < 0.03
    assert abs(guess.supports[0].top - scene.surface_below(np.asarray(scene.obj.start))) < 0.03
    t = ep.num_frames
    short = dataclasses.replace(ep, **{f.name: getattr(ep, f.name)[:2] for f in dataclasses.fields(ep)
                                       if isinstance(getattr(ep, f.name), np.ndarray) and len(getattr(ep, f.name)) == t})
    assert not np.array_equal(render_target_episode(short, 48, 64, guess)[0],
                              render_target_episode(short, 48, 64)[0])  # the guessed board is drawn
    from trajbooster_g1.dex3 import Dex3Mapper, Dex3MapperConfig
    from trajbooster_g1.robot import names

    state = ep.state.copy()  # the same motion with both hands open throughout: nothing is grasped
    state[:, ep.state_layout.indices(names.HAND_JOINTS)] = Dex3Mapper(Dex3MapperConfig()).map(
        np.zeros((ep.num_frames, 2))).positions
    assert inferred_scene(dataclasses.replace(ep, state=state)) is None
