"""Opt-in pytest plugin with the kit's fixtures (modelled on ``tox.pytest``).

Activate it in a plugin's test suite with ``pytest -p trajbooster.testing.pytest_plugin`` or, in the
root ``conftest.py``::

    pytest_plugins = ["trajbooster.testing.pytest_plugin"]

Fixtures:

* ``synthetic_episode``: a 2 s source episode (seed 0, 30 fps, ``"agibot_base"`` frame, head camera).
* ``synthetic_target_episode``: a target episode in the toy layouts (seed 0).
* ``tiny_lerobot_dataset``: folder of a LeRobot v3 dataset of 4 synthetic target episodes (32 x 32 video),
  written once per session with the core exporter; treat it as read-only.
* ``trajbooster_registry``: a fresh registry loaded with the installed plugins.
* ``run_config_factory``: ``make(data=None, **sections) -> RunConfig`` validated against that registry,
  with ``output_dir`` in the test's tmp folder and small export images.

Other seeds and sizes: call :mod:`trajbooster.testing.fixtures` directly.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest

from trajbooster.testing import fixtures as _fx

REQUIRED = ("source", "workspace_mapper", "ee_mapper", "retarget")


@pytest.fixture
def synthetic_episode():
    """A synthetic :class:`~trajbooster.core.types.SourceEpisode` (seed 0, 60 frames at 30 fps)."""
    return _fx.synthetic_episode(0)


@pytest.fixture
def synthetic_target_episode():
    """A synthetic :class:`~trajbooster.core.types.TargetEpisode` (seed 0, 40 frames at 30 fps)."""
    return _fx.synthetic_target_episode(0)


@pytest.fixture(scope="session")
def tiny_lerobot_dataset(tmp_path_factory) -> Path:
    """Root folder of a tiny LeRobot v3 dataset written by the core exporter (read-only, per session)."""
    from trajbooster.testing.datasets import write_tiny_lerobot_dataset

    return write_tiny_lerobot_dataset(tmp_path_factory.mktemp("trajbooster-lerobot") / "tiny")


@pytest.fixture
def trajbooster_registry():
    """A registry freshly loaded from the installed plugins (not the process-wide cached one)."""
    from trajbooster.core.plugins import load_plugins

    return load_plugins().registry


def _merge(base: dict[str, Any], extra: dict[str, Any]) -> dict[str, Any]:
    out = dict(base)
    for key, value in extra.items():
        out[key] = _merge(out[key], value) if isinstance(value, dict) and isinstance(out.get(key), dict) else value
    return out


@pytest.fixture
def run_config_factory(tmp_path, trajbooster_registry):
    """Build validated run configs: ``make(data=None, **sections)``.

    ``data`` and ``sections`` (``source={"type": ...}``, ``export={...}``) are merged over the defaults
    ``{"name": "test", "output_dir": <tmp>/run, "seed": 0, "export": {"image_size": [32, 32]}}``.
    A missing component section raises :class:`~trajbooster.core.errors.ConfigError` listing the
    installed types of that kind.
    """
    from trajbooster.core.config import parse_run_config
    from trajbooster.core.errors import ConfigError

    def make(data: dict[str, Any] | None = None, **sections: Any):
        base = {"name": "test", "output_dir": str(tmp_path / "run"), "seed": 0, "export": {"image_size": [32, 32]}}
        cfg = _merge(_merge(base, data or {}), sections)
        try:
            return parse_run_config(cfg, trajbooster_registry, "run_config_factory")
        except ConfigError as exc:
            problems = [(path, f"{msg}; installed types: {', '.join(trajbooster_registry.names(path)) or '(none)'}"
                         if path in REQUIRED and path not in cfg else msg) for path, msg in exc.problems]
            raise ConfigError(problems, "run_config_factory") from None

    return make
