"""The ``lerobot`` source on the bundled sample and the ``identity`` mapper pass the contract kit."""

from __future__ import annotations

from trajbooster.testing import parametrize_with_checks
from trajbooster_lerobot.config import LeRobotSourceConfig
from trajbooster_lerobot.identity import IdentityMapper, IdentityMapperConfig
from trajbooster_lerobot.sample.preset import sample_source_config
from trajbooster_lerobot.source import LeRobotSource


def _fk_source() -> LeRobotSource:
    return LeRobotSource(LeRobotSourceConfig(**sample_source_config("fk")))


@parametrize_with_checks([_fk_source, lambda: IdentityMapper(IdentityMapperConfig())])
def test_contract(component, check):
    check(component)
