"""The contract-test kit every TrajBooster plugin runs (first-party and third-party).

Modelled on scikit-learn's ``check_estimator``: one plain ``check_*`` function per rule, chosen by the
component's ``kind`` and declared ``capabilities``. In a plugin's test suite::

    from trajbooster.testing import parametrize_with_checks

    @parametrize_with_checks([lambda: MyMapper(MyMapperConfig())])
    def test_contract(component, check):
        check(component)

or ``check_component(MyMapper(MyMapperConfig()))`` for one call that runs everything. Fixtures
(synthetic episodes, a tiny LeRobot dataset, a fresh registry) come from the opt-in pytest plugin
``-p trajbooster.testing.pytest_plugin``.
"""

from trajbooster.testing.base import CATALOGUE, CheckFailure, component_label
from trajbooster.testing.checks_corrupt_input import (
    CorruptInputFormat,
    corrupt_input_checks,
    run_corrupt_input_checks,
    unprivileged,
)
from trajbooster.testing.runner import check_component, iter_checks, parametrize_with_checks
from trajbooster.testing.validation import validate_source_episode, validate_target_episode

__all__ = [
    "CATALOGUE", "CheckFailure", "CorruptInputFormat", "check_component", "component_label", "corrupt_input_checks",
    "iter_checks", "run_corrupt_input_checks", "unprivileged",
    "parametrize_with_checks", "validate_source_episode", "validate_target_episode",
]
