"""The kit on components written by others: the test-only toy plugin and the documented npz example plugin,
run exactly as a third party would (``parametrize_with_checks`` over zero-argument factories)."""

from __future__ import annotations

import atexit
import shutil
import sys
import tempfile
from functools import lru_cache
from pathlib import Path

import numpy as np
import pytest

from trajbooster.core.video import write_mp4
from trajbooster.testing import parametrize_with_checks
from trajbooster.testing.fixtures import synthetic_episode

REPO = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(REPO / "tests" / "toy_plugin"), str(REPO / "docs" / "examples" / "npz_source")]

import trajbooster_toy  # noqa: E402
from trajbooster_npz_source.source import NpzSource, NpzSourceConfig  # noqa: E402

KNOWN_DEFECTS: dict[str, str] = {}
"""Test id -> reason, for a component defect that is known and not yet fixed (strict xfail)."""


@lru_cache(maxsize=1)
def npz_sample() -> Path:
    """Three episodes in the npz plugin's file format, each with a head-camera mp4."""
    root = Path(tempfile.mkdtemp(prefix="trajbooster-npz-"))
    atexit.register(shutil.rmtree, root, True)
    for seed in range(3):
        ep = synthetic_episode(seed, num_frames=30, image_hw=(16, 16))
        np.savez(root / f"ep_{seed}.npz", timestamps=ep.timestamps, ee_pos=ep.ee_pos, ee_quat=ep.ee_quat,
                 closure=ep.closure, instruction=np.array(ep.instruction), task_id=np.array(ep.task_id))
        write_mp4(root / f"ep_{seed}.mp4", ep.cameras["head"].read(), fps=ep.fps)
    return root


def _toy(cls, cfg):
    return lambda: cls(cfg())


FACTORIES = [
    _toy(trajbooster_toy.ToySource, trajbooster_toy.ToySourceConfig),
    _toy(trajbooster_toy.ToyMapper, trajbooster_toy.ToyMapperConfig),
    _toy(trajbooster_toy.ToyHands, trajbooster_toy.ToyHandsConfig),
    _toy(trajbooster_toy.ToyTracker, trajbooster_toy.ToyTrackerConfig),
    lambda: NpzSource(NpzSourceConfig(root=npz_sample())),
]


@parametrize_with_checks(FACTORIES)
def test_contract(component, check, request):
    test_id = request.node.callspec.id
    if test_id in KNOWN_DEFECTS:
        request.applymarker(pytest.mark.xfail(reason=KNOWN_DEFECTS[test_id], strict=True))
    check(component)
