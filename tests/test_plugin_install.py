"""The core installs alone with no component; a plugin from another folder appears without core changes."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
EXAMPLE = REPO / "docs" / "examples" / "npz_source"


def uv(*args: str, **kw) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "uv", *args], check=True, capture_output=True, text=True, **kw)


@pytest.fixture(scope="module")
def core_only_venv(tmp_path_factory) -> Path:
    venv = tmp_path_factory.mktemp("core-only") / "venv"
    uv("venv", "--python", sys.executable, str(venv))
    uv("pip", "install", "--python", str(venv / "bin" / "python"), "-e", str(REPO))
    return venv


@pytest.mark.slow
def test_core_alone_lists_nothing_then_plugin_appears(core_only_venv, tmp_path):
    exe = core_only_venv / "bin" / "trajbooster"
    env = {**os.environ, "HF_HUB_OFFLINE": "1"}
    out = subprocess.run([str(exe), "plugins", "--json"], capture_output=True, text=True, env=env, check=True)
    assert json.loads(out.stdout) == []
    import shutil

    src = shutil.copytree(EXAMPLE, tmp_path / "npz_source")  # building in place would litter the repo
    uv("pip", "install", "--python", str(core_only_venv / "bin" / "python"), "--no-deps", str(src))
    out = subprocess.run([str(exe), "plugins", "--json"], capture_output=True, text=True, env=env, check=True)
    rows = json.loads(out.stdout)
    assert [(r["kind"], r["name"], r["distribution"]) for r in rows] == [
        ("source", "npz_episodes", "trajbooster-npz-source")]
    blocked = subprocess.run([str(exe), "plugins", "--json"], capture_output=True, text=True, check=True,
                             env={**env, "TRAJBOOSTER_BLOCK_PLUGINS": "npz_source"})
    assert json.loads(blocked.stdout) == []
