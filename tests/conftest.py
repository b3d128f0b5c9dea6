"""Shared test set-up: offline hub, offscreen rendering, the test-only toy plugin."""

from __future__ import annotations

import os
import sys
from pathlib import Path

import pytest

os.environ.setdefault("HF_HUB_OFFLINE", "1")
os.environ.setdefault("MUJOCO_GL", "egl")
TOY = Path(__file__).parent / "toy_plugin"


@pytest.fixture(scope="session")
def toy_registry():
    """A registry with the installed plugins plus the toy components (in-process)."""
    sys.path.insert(0, str(TOY))
    import trajbooster_toy
    from trajbooster.core.plugins import load_plugins

    return load_plugins(extra=[trajbooster_toy]).registry


@pytest.fixture(scope="session")
def toy_site(tmp_path_factory) -> Path:
    """A folder where the toy plugin is pip-installed (for subprocess runs via PYTHONPATH)."""
    import shutil
    import subprocess

    site = tmp_path_factory.mktemp("toy-site")
    src = shutil.copytree(TOY, tmp_path_factory.mktemp("toy-src") / "toy_plugin")
    subprocess.run([sys.executable, "-m", "uv", "pip", "install", "--no-deps", "--target", str(site), str(src)],
                   check=True, capture_output=True)
    return site
