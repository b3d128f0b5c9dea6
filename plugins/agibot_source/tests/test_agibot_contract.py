"""The contract kit on both components: the reader on the bundled sample, the mapper with test statistics."""

from __future__ import annotations

from pathlib import Path

import pytest

from trajbooster.testing import parametrize_with_checks
from trajbooster_agibot.config import AgibotMapperConfig, AgibotSourceConfig
from trajbooster_agibot.mapper import AgibotToTarget
from trajbooster_agibot.source import AgibotSource

STATS = Path(__file__).parent / "data" / "target_stats_example.json"


def _source() -> AgibotSource:
    return AgibotSource(AgibotSourceConfig())


def _dexterous_source() -> AgibotSource:
    """The dexterous-hand episode, without cameras (so without the "video" capability)."""
    return AgibotSource(AgibotSourceConfig(episode_ids=["102-1020003"], cameras=[]))


def _mapper() -> AgibotToTarget:
    return AgibotToTarget(AgibotMapperConfig(target_stats=STATS))


KNOWN_DEFECTS: dict[str, str] = {}
"""Test id -> reason, for a defect found by the kit and not yet fixed (strict xfail: the fix makes it fail)."""


@parametrize_with_checks([_source, _dexterous_source, _mapper])
def test_contract(component, check, request):
    test_id = request.node.callspec.id
    if test_id in KNOWN_DEFECTS:
        request.applymarker(pytest.mark.xfail(reason=KNOWN_DEFECTS[test_id], strict=True))
    check(component)
