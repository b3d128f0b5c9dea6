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
