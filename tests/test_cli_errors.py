"""Issue 23, points 4 and 5: `validate` sees nested components and cross-component problems, and the
command line turns expected failures into short messages with exit code 2 (tracebacks with --debug)."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest
from click.testing import CliRunner

from trajbooster.core import cli as cli_mod

REPO = Path(__file__).resolve().parents[1]
CONFIG = str(REPO / "configs" / "default.yaml")


def _main(monkeypatch, capsys, *args: str) -> tuple[int, str]:
    """Run the real entry point (plugin commands included) in-process: exit code and stderr."""
    monkeypatch.setattr(sys, "argv", ["trajbooster", *args])
    with pytest.raises(SystemExit) as done:
        cli_mod.main()
    return done.value.code, capsys.readouterr().err


@pytest.fixture
def in_repo(monkeypatch):
    monkeypatch.chdir(REPO)   # the default config names the G1 demonstrations relative to the repository
    debug = getattr(cli_mod, "_DEBUG", {})
    debug["on"] = False
    yield
    debug["on"] = False


def _validate(*sets: str):
    args = ["validate", CONFIG]
    for s in sets:
        args += ["--set", s]
    return CliRunner().invoke(cli_mod.cli, args)


def test_validate_checks_nested_components(in_repo, tmp_path):
    assert _validate().exit_code == 0
    res = _validate(f"retarget.manager={{type: learned, checkpoint: {tmp_path}/none.safetensors}}",
                    f"retarget.worker={{type: policy_file, path: {tmp_path}/none.pt}}")
    assert res.exit_code == 2, res.output
    assert "retarget.manager.checkpoint: file not found" in res.output
    assert "retarget.worker.path: file not found" in res.output
    res = _validate("retarget.worker={type: policy_file, path: workers/none.pt}")
    assert f"none.pt (relative to the working directory {Path.cwd()})" in res.output, res.output


def test_validate_finds_a_corrupt_manager_checkpoint(in_repo, tmp_path):
    bad = tmp_path / "manager.safetensors"
    bad.write_bytes(b"\x07" * 64)
    res = _validate(f"retarget.manager={{type: learned, checkpoint: {bad}}}")
    assert res.exit_code == 2 and "retarget.manager.checkpoint" in res.output and "not a readable" in res.output


def test_validate_checks_cameras_and_output_dir(in_repo, tmp_path):
    res = _validate("export.cameras={hand_left: wrist_view}")
    assert res.exit_code == 2
    assert "export.cameras: camera 'hand_left' is not attached by source 'agibot'" in res.output
    afile = tmp_path / "a_file"
    afile.write_text("")
    res = _validate(f"output_dir={afile}")
    assert res.exit_code == 2 and f"output_dir: {afile} exists and is not a folder" in res.output
    res = _validate(f"output_dir={afile}/run")
    assert res.exit_code == 2 and "is not a folder, so" in res.output
    assert _validate("source.cameras=[head, hand_left]", "export.cameras={head: ego, hand_left: wrist}").exit_code == 0


def test_malformed_set_value_is_a_message_not_a_traceback(in_repo, monkeypatch, capsys):
    code, err = _main(monkeypatch, capsys, "validate", CONFIG, "--set", "export.cameras={a: [")
    assert code == 2 and "Traceback" not in err
    assert "export.cameras: --set value '{a: [' is not a YAML value" in err
    monkeypatch.setattr(sys, "argv", ["trajbooster", "--debug", "validate", CONFIG, "--set", "x={a: ["])
    from trajbooster.core.errors import ConfigError

    with pytest.raises(ConfigError):      # --debug: the exception itself, with its traceback
        cli_mod.main()


def test_corrupt_checkpoint_for_gr00t_evaluate_is_one_line_exit_2(in_repo, monkeypatch, capsys, tmp_path):
    ck = tmp_path / "ck"
    ck.mkdir()
    (ck / "policy.json").write_text(json.dumps({"format": "trajbooster-gr00t/1",
                                                "config": {"type": "gr00t_flow", "preset": "tiny"}, "spec": {}}))
    (ck / "model.safetensors").write_bytes(b"\x00\x01" * 100)
    ds = REPO / "plugins" / "unitree_g1_target" / "trajbooster_g1" / "demos" / "data" / "g1_sim_demos"
    code, err = _main(monkeypatch, capsys, "gr00t-evaluate", str(ck), str(ds), "--device", "cpu")
    assert code == 2 and "Traceback" not in err
    assert "model.safetensors" in err and "not a readable safetensors file" in err
    assert len(err.strip().splitlines()) == 1


def test_corrupt_training_state_is_a_checkpoint_error(tmp_path):
    from trajbooster.core.errors import TrajBoosterError
    from trajbooster_gr00t.checkpoint import read_train_state

    (tmp_path / "train_state.pt").write_bytes(b"PK\x03\x04 truncated")
    with pytest.raises(TrajBoosterError, match="train_state.pt: training state not readable"):
        read_train_state(tmp_path)
