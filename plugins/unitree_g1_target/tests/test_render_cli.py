"""g1-render CLI: demo and npz replay produce mp4 files; bad npz input names file and field."""


import numpy as np
from click.testing import CliRunner

from trajbooster.core.video import Mp4Video
from trajbooster_g1.cli import g1_render


def test_demo_then_replay(tmp_path):
    runner = CliRunner()
    out, npz = tmp_path / "demo.mp4", tmp_path / "demo.npz"
    res = runner.invoke(g1_render, ["--demo", "--seconds", "0.16", "--width", "64", "--height", "48",
                                    "--out", str(out), "--save-npz", str(npz)])
    assert res.exit_code == 0, res.output
    assert Mp4Video(out).read().shape == (4, 48, 64, 3)  # 0.16 s at 25 fps
    traj = np.load(npz)
    assert traj["positions"].shape == (4, 43)
    res = runner.invoke(g1_render, ["--npz", str(npz), "--width", "64", "--height", "48",
                                    "--out", str(tmp_path / "replay.mp4")])
    assert res.exit_code == 0, res.output


def test_bad_npz_and_usage(tmp_path):
    bad = tmp_path / "bad.npz"
    np.savez(bad, joint_names=np.array(["left_knee_joint"]), positions=np.zeros((3, 2)), fps=np.array(30.0))
    res = CliRunner().invoke(g1_render, ["--npz", str(bad), "--out", str(tmp_path / "x.mp4")])
    assert res.exit_code != 0 and "field positions" in res.output and "bad.npz" in res.output
    res = CliRunner().invoke(g1_render, ["--out", str(tmp_path / "x.mp4")])
    assert res.exit_code != 0 and "exactly one" in res.output


def test_render_a_retargeted_episode(tmp_path):
    """A run's retargeted/<episode>.npz renders directly; its joints come from the state by name."""
    from test_retarget_support import FIXED, registry

    from trajbooster.core.episode_io import save_target_episode
    from trajbooster.core.types import JointTrajectory
    from trajbooster_g1.render import episode_trajectory
    from trajbooster_g1.robot import names

    model = registry().create("retarget", {"type": "g1_hierarchical", "num_envs": 1, "sim": FIXED,
                                           "worker": {"type": "test_stand_still"}, "hold_s": 0.0, "blend_s": 0.1})
    src = model.contract_episode()
    ep = model.retarget([src], [JointTrajectory(names.HAND_JOINTS, np.zeros((src.num_frames, 14)))], [0])[0]
    path = save_target_episode(tmp_path / "ep.npz", ep)
    traj = episode_trajectory(ep)
    for joint in ("left_elbow_joint", "right_shoulder_pitch_joint", "left_knee_joint"):
        col = list(traj["joint_names"]).index(joint)
        np.testing.assert_array_equal(traj["positions"][:, col], ep.state[:, ep.state_layout.index(joint)])
    out = tmp_path / "ep.mp4"
    res = CliRunner().invoke(g1_render, ["--episode", str(path), "--width", "64", "--height", "48", "--out", str(out)])
    assert res.exit_code == 0, res.output
    assert Mp4Video(out).read().shape == (ep.num_frames, 48, 64, 3)
