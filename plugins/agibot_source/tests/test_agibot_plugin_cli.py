"""Entry-point registration, config through the registry, and the two CLI commands."""

from __future__ import annotations

import json

import click
import numpy as np
from click.testing import CliRunner

from trajbooster.core import plugins
from trajbooster_agibot.cli import inspect_command, make_sample_command
from trajbooster_agibot.config import AgibotSourceConfig
from trajbooster_agibot.mapper import AgibotToTarget
from trajbooster_agibot.plugin import trajbooster_cli
from trajbooster_agibot.source import AgibotSource, sample_root


def test_registered_through_entry_point():
    registry = plugins.load_plugins().registry
    src = registry.get("source", "agibot")
    mapper = registry.get("workspace_mapper", "agibot_to_target")
    assert src.cls is AgibotSource and mapper.cls is AgibotToTarget
    assert src.distribution == "trajbooster-agibot"
    built = registry.create("source", {"type": "agibot", "task_ids": ["101"]})
    assert isinstance(built, AgibotSource) and built.root == sample_root()
    assert built.episode_ids() == ["101-1010000", "101-1010001", "101-1010002"]
    assert AgibotSource.check_config(AgibotSourceConfig()) == []
    assert AgibotSource.check_config(AgibotSourceConfig(root="/nonexistent"))[0][0] == "root"


def test_cli_hook_adds_commands():
    group = click.Group("trajbooster")
    trajbooster_cli(group)
    assert {"agibot-make-sample", "agibot-inspect"} <= set(group.commands)


def test_inspect_writes_both_heat_maps(tmp_path):
    target = {h: {a: {"mean": m, "std": 0.05} for a, m in zip("xyz", (0.3, 0.15 if h == "left" else -0.15, 0.9),
                                                                strict=True)} for h in ("left", "right")}
    stats = tmp_path / "target.json"
    stats.write_text(json.dumps({"target": target}))
    out = tmp_path / "inspect"
    res = CliRunner().invoke(inspect_command, ["--stats", str(stats), "--out", str(out)], terminal_width=200)
    assert res.exit_code == 0, res.output
    for tid in ("101", "102", "103", "104"):
        assert tid in res.output
    assert "13 episodes read, 0 skipped" in res.output
    for name in ("workspace_before.png", "workspace_after.png"):
        data = (out / name).read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 10_000
    saved = json.loads((out / "workspace_stats.json").read_text())
    assert saved["target"]["left"]["x"]["mean"] == 0.3 and saved["source"]["episodes"] == 13
    # A full statistics file is used as is (no refit): the same statistics come out again.
    out2 = tmp_path / "again"
    res = CliRunner().invoke(inspect_command, ["--stats", str(out / "workspace_stats.json"), "--out", str(out2)])
    assert res.exit_code == 0, res.output
    assert json.loads((out2 / "workspace_stats.json").read_text()) == saved


def test_inspect_lists_skipped_episodes(sample_copy, tmp_path):
    (sample_copy / "proprio_stats" / "103" / "1030002" / "proprio_stats.h5").write_bytes(b"broken")
    res = CliRunner().invoke(inspect_command, [str(sample_copy), "--out", str(tmp_path / "o")], terminal_width=250)
    assert res.exit_code == 0, res.output
    assert "12 episodes read, 1 skipped" in res.output and "103-1030002" in res.output
    assert "not a readable HDF5 file" in res.output
    assert (tmp_path / "o" / "workspace_after.png").is_file()


def test_make_sample_without_video(tmp_path, make_source):
    out = tmp_path / "s"
    res = CliRunner().invoke(make_sample_command, [str(out), "--seed", "0", "--task", "103", "--no-video"])
    assert res.exit_code == 0, res.output
    assert sorted(p.name for p in (out / "proprio_stats").iterdir()) == ["103"]
    a = make_source(out, cameras=[]).load("103-1030001")
    b = make_source(task_ids=["103"]).load("103-1030001")
    np.testing.assert_allclose(a.ee_pos, b.ee_pos, rtol=1e-12, atol=1e-12)  # last-bit rounding varies with numpy
    out1 = tmp_path / "seed1"
    assert CliRunner().invoke(make_sample_command, [str(out1), "--seed", "1", "--task", "103", "--no-video"]).exit_code == 0
    c = make_source(out1, cameras=[]).load("103-1030001")
    assert c.num_frames != a.num_frames or not np.allclose(c.ee_pos, a.ee_pos)


def test_inspect_reports_how_a_real_shaped_root_was_read(tmp_path):
    from trajbooster_agibot.sample.beta_shaped import write_beta_episode

    root = tmp_path / "beta"
    w = write_beta_episode(root, episode="648642")
    write_beta_episode(root, episode="648700", dexterous=True, seed=1)
    write_beta_episode(root, task="352", episode="700001", seed=2)  # a task with an action longer than the state
    import h5py

    with h5py.File(root / "proprio_stats/352/700001/proprio_stats.h5", "r+") as f:
        del f["action/joint/position"]
        f["action/joint/position"] = np.zeros((w.n + 4, 14))
    (root / "proprio_stats/327/648999").mkdir(parents=True)  # an episode folder without its file
    res = CliRunner().invoke(inspect_command, [str(root), "--camera", "head", "--camera", "hand_left",
                                               "--out", str(tmp_path / "o")], env={"COLUMNS": "300"})
    assert res.exit_code == 0, res.output
    assert "3 episodes read, 1 skipped" in res.output
    assert "327-648999" in res.output and "episode absent from task_info" in res.output
    assert "action: 1" in res.output and "dexterous_state_joints: 1" in res.output  # closure source per task
    assert "hand_left=hand_left_fisheye_color: 1" in res.output and "hand_left=hand_left_color: 1" in res.output
    assert "/action/joint/position: action array has 94 rows" in res.output
