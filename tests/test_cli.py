"""The command line: plugin commands via trajbooster_cli, validate messages, plugins listing."""

from __future__ import annotations

import click
from click.testing import CliRunner

from trajbooster.core import hookimpl
from trajbooster.core.plugins import load_plugins


class CliPlugin:
    @hookimpl
    def trajbooster_cli(self, cli):
        @cli.command("toy-hello")
        def hello():
            click.echo("hello from a plugin")


def test_plugin_adds_a_command():
    from trajbooster.core import cli as cli_mod

    loaded = load_plugins(extra=[CliPlugin()])
    group = click.Group("t", commands=dict(cli_mod.cli.commands))
    loaded.manager.hook.trajbooster_cli(cli=group)
    res = CliRunner().invoke(group, ["toy-hello"])
    assert res.exit_code == 0 and "hello from a plugin" in res.output


def test_validate_names_the_bad_field(tmp_path, toy_registry, monkeypatch):
    from trajbooster.core import cli as cli_mod
    from trajbooster.core import plugins

    monkeypatch.setattr(plugins, "get_registry", lambda: toy_registry)
    cfg = tmp_path / "c.yaml"
    cfg.write_text("source: {type: toy_source, num_episodez: 3}\nworkspace_mapper: {type: toy_offset}\n"
                   "ee_mapper: {type: toy_hands}\nretarget: {type: toy_trackr}\n")
    res = CliRunner().invoke(cli_mod.cli, ["validate", str(cfg)])
    assert res.exit_code == 2
    assert "source.num_episodez" in res.output and "known: " in res.output and "toy_tracker" in res.output
    cfg.write_text("source: {type: toy_source}\nworkspace_mapper: {type: toy_offset}\n"
                   "ee_mapper: {type: toy_hands}\nretarget: {type: toy_tracker}\n"
                   "training: {post_train_dataset: /nonexistent/ds}\n")
    res = CliRunner().invoke(cli_mod.cli, ["validate", str(cfg)])
    assert res.exit_code == 2 and "training.post_train_dataset" in res.output
