"""Shared fixtures: a writable copy of the bundled sample and a reader factory."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from trajbooster_agibot.config import AgibotSourceConfig
from trajbooster_agibot.source import AgibotSource, sample_root


@pytest.fixture
def sample_copy(tmp_path: Path) -> Path:
    """A temporary copy of the bundled sample to corrupt."""
    dst = tmp_path / "agibot"
    shutil.copytree(sample_root(), dst)
    return dst


@pytest.fixture
def make_source():
    """Factory of ``agibot`` sources: ``make_source(root=None, **config)`` (None: the bundled sample)."""

    def make(root: Path | None = None, **kw) -> AgibotSource:
        return AgibotSource(AgibotSourceConfig(root=root, **kw))

    return make
