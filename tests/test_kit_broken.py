"""The kit catches every deliberately broken component, with exactly the check for its defect, and passes
the correct reference components."""

from __future__ import annotations

import pytest

from tests.broken import common, hands, mappers, policies, retarget, sources, suites
from trajbooster.testing import CATALOGUE, CheckFailure, check_component, iter_checks

REFERENCES = {
    "source": sources.REFERENCE,
    "workspace_mapper": mappers.REFERENCE,
    "ee_mapper": hands.REFERENCE,
    "kinematics": hands.KIN_REFERENCE,
    "retarget": retarget.REFERENCE,
    "policy": policies.REFERENCE,
    "task_suite": suites.REFERENCE,
}
CORRECT = list(REFERENCES.values()) + mappers.ALSO_CORRECT
BROKEN = (sources.BROKEN + mappers.BROKEN + hands.BROKEN + hands.KIN_BROKEN + retarget.BROKEN + policies.BROKEN
          + suites.BROKEN + common.BROKEN)


def failing_checks(make) -> dict[str, str]:
    """Run every applicable check on a fresh instance each; return {check name: failure text}."""
    out = {}
    for chk in iter_checks(make()):
        try:
            chk(make())
        except CheckFailure as exc:
            out[chk.__name__] = str(exc)
    return out


@pytest.mark.parametrize("make", CORRECT, ids=lambda m: type(m()).__name__)
def test_correct_component_passes_every_check(make):
    assert failing_checks(make) == {}
    check_component(make)


@pytest.mark.parametrize("broken", BROKEN, ids=lambda b: f"{b.check}[{b.defect}]")
def test_broken_component_fails_exactly_its_check(broken):
    names = [c.__name__ for c in iter_checks(broken.make())]
    assert broken.check in names, f"{broken.check} does not apply to {type(broken.make()).__name__}"
    failures = failing_checks(broken.make)
    assert set(failures) == {broken.check}, failures
    text = failures[broken.check]
    assert broken.check in text and type(broken.make()).__name__ in text


def test_every_check_has_a_broken_component():
    caught = {b.check for b in BROKEN}
    missing = [s.name for s in CATALOGUE if s.name not in caught]
    assert not missing, f"checks without a broken component: {missing}"


def test_check_component_names_check_and_component():
    broken = next(b for b in BROKEN if b.check == "check_ee_inverse_round_trip")
    with pytest.raises(CheckFailure) as info:
        check_component(broken.make)
    exc = info.value
    assert isinstance(exc, AssertionError)
    assert exc.check == "check_ee_inverse_round_trip" and exc.component == "InverseOff(linear_hand)"
    assert [name for name, _ in exc.failures] == ["check_ee_inverse_round_trip"]
    assert "check_ee_inverse_round_trip failed for InverseOff(linear_hand)" in str(exc)
