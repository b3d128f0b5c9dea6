"""The contract kit on the G1 plugin's components."""

from __future__ import annotations

from trajbooster.testing import parametrize_with_checks
from trajbooster_g1.dex3 import Dex3Mapper, Dex3MapperConfig
from trajbooster_g1.kinematics import G1Kinematics, G1KinematicsConfig


@parametrize_with_checks([lambda: Dex3Mapper(Dex3MapperConfig()), lambda: G1Kinematics(G1KinematicsConfig())])
def test_contract(component, check):
    check(component)
