"""The command line as a user meets it: --version, -h, the plugins table in 80 columns, --set suggestions."""

from __future__ import annotations

import importlib.metadata
import re

import pytest
import yaml
from click.testing import CliRunner

from trajbooster.core import cli as cli_mod
from trajbooster.core.cli import plain_text


def test_version_and_short_help():
    res = CliRunner().invoke(cli_mod.cli, ["--version"])
    assert res.exit_code == 0
    assert res.output.strip() == f"trajbooster {importlib.metadata.version('trajbooster')}"
    short = CliRunner().invoke(cli_mod.cli, ["-h"])
    long = CliRunner().invoke(cli_mod.cli, ["--help"])
    assert short.exit_code == 0 and short.output == long.output and "Commands:" in short.output
    sub = CliRunner().invoke(cli_mod.cli, ["validate", "-h"])
    assert sub.exit_code == 0 and "Check a run config" in sub.output


@pytest.mark.parametrize(("rst", "plain"), [
    ("Agibot-World raw-format reader (``task_info/``, ``proprio_stats/``)",
     "Agibot-World raw-format reader (task_info/, proprio_stats/)"),
    ("MLP manager (see :mod:`trajbooster_g1.training`).", "MLP manager (see trajbooster_g1.training)."),
    ("Builds a :class:`~trajbooster.core.types.Layout` per *group*", "Builds a Layout per group"),
    ("see :meth:`Backbone.build <trajbooster_gr00t.backbones.base.Backbone.build>`", "see Backbone.build"),
    ("2 * 3 stays, a**b stays", "2 * 3 stays, a**b stays"),
])
def test_plain_text_drops_rest_markup(rst, plain):
    assert plain_text(rst) == plain


def test_plugins_table_fits_80_columns_and_keeps_names_whole():
    from trajbooster.core.plugins import get_plugins

    entries = get_plugins().registry.entries()
    res = CliRunner().invoke(cli_mod.cli, ["plugins"], env={"COLUMNS": "80"})
    assert res.exit_code == 0, res.output
    lines = res.output.splitlines()
    assert max(len(line) for line in lines) <= 80
    assert "…" not in res.output and "``" not in res.output and not re.search(r":[a-z]+:`", res.output)
    words = set(res.output.split())
    for e in entries:
        row = next((line for line in lines if line.split()[:2] == [e.kind, e.name]), None)
        assert row is not None, f"no row starts with the whole kind and name {e.kind} {e.name}"
        # every word of the description is there (wrapped onto the following lines)
        missing = [w for w in plain_text(e.summary).split() if w not in words]
        assert not missing, (e.name, missing)
    assert any(line.startswith("trajbooster-gr00t ") for line in lines)  # grouped by distribution


@pytest.fixture
def toy_cfg(tmp_path, toy_registry, monkeypatch):
    from trajbooster.core import plugins

    monkeypatch.setattr(plugins, "get_registry", lambda: toy_registry)
    path = tmp_path / "c.yaml"
    path.write_text(yaml.safe_dump({
        "output_dir": str(tmp_path / "run"),
        "source": {"type": "toy_source"}, "workspace_mapper": {"type": "toy_offset"},
        "ee_mapper": {"type": "toy_hands"}, "retarget": {"type": "toy_tracker"}, "policy": {"type": "gr00t_flow"}}))
    return path


@pytest.mark.parametrize(("key", "hint"), [
    ("export.shard_sise=4", "did you mean export.shard_size?"),            # a field of a model
    ("exprt.shard_size=4", "did you mean export.shard_size?"),             # a top-level section
    ("retarget.seconds_per_episod=0.1", "did you mean retarget.seconds_per_episode?"),  # the registered config
    ("execution.num_worker=2", "did you mean execution.num_workers?"),
    ("policy.presett=tiny", "did you mean policy.preset?"),                # an optional component field
])
def test_mistyped_set_key_gets_a_suggestion(toy_cfg, key, hint):
    res = CliRunner().invoke(cli_mod.cli, ["validate", str(toy_cfg), "--set", key])
    assert res.exit_code == 2
    assert f"unknown key (from --set {key.split('=')[0]}); {hint}" in res.output, res.output


def test_set_key_with_nothing_close_keeps_pydantics_message(toy_cfg):
    res = CliRunner().invoke(cli_mod.cli, ["validate", str(toy_cfg), "--set", "export.zzzzzz=4"])
    assert res.exit_code == 2
    assert "export.zzzzzz: Extra inputs are not permitted" in res.output and "did you mean" not in res.output
    ok = CliRunner().invoke(cli_mod.cli, ["validate", str(toy_cfg), "--set", "export.shard_size=4"])
    assert ok.exit_code == 0, ok.output
