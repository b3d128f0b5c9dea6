"""The opt-in pytest plugin and parametrize_with_checks, seen from a third party's test suite (pytester)."""

from __future__ import annotations

from pathlib import Path

import pytest

from tests.broken import hands, policies
from trajbooster.testing import iter_checks
from trajbooster.testing.runner import check_params

pytest_plugins = ["pytester"]
REPO = Path(__file__).resolve().parents[1]

THIRD_PARTY_TESTS = '''
import numpy as np
from tests.broken.hands import LinearHand, LinearHandConfig, InverseOff
from trajbooster.testing import parametrize_with_checks


@parametrize_with_checks([lambda: LinearHand(LinearHandConfig()), InverseOff(LinearHandConfig())])
def test_contract(component, check):
    check(component)


def test_fixtures(synthetic_episode, synthetic_target_episode, trajbooster_registry, run_config_factory):
    assert synthetic_episode.ee_pos.shape == (60, 2, 3) and synthetic_episode.frame == "agibot_base"
    assert synthetic_target_episode.state.dtype == np.float32
    assert "source" in [k.name for k in trajbooster_registry.kinds()]
    try:
        run_config_factory(source={"type": "no_such_source"})
    except Exception as exc:
        assert "no_such_source" in str(exc) and "toy_source" in str(exc)
        assert "ee_mapper" in str(exc) and "toy_hands" in str(exc)
    else:
        raise AssertionError("an incomplete run config was accepted")
    cfg = run_config_factory(source={"type": "toy_source", "num_episodes": 2}, workspace_mapper={"type": "toy_offset"},
                             ee_mapper={"type": "toy_hands"}, retarget={"type": "toy_tracker"})
    assert cfg.source.num_episodes == 2 and cfg.export.image_size == (32, 32) and cfg.output_dir.name == "run"


def test_tiny_dataset(tiny_lerobot_dataset):
    from trajbooster.testing.datasets import action_dim, observation_batch

    assert (tiny_lerobot_dataset / "meta" / "info.json").is_file()
    obs = observation_batch(tiny_lerobot_dataset, 2)
    assert obs["observation.state"].shape == (2, 6) and obs["observation.images.ego_view"].shape == (2, 32, 32, 3)
    assert action_dim(tiny_lerobot_dataset) == 10 and len(obs["task"]) == 2
'''


THIRD_PARTY_CONFTEST = f"""
import sys

import pytest


@pytest.fixture
def trajbooster_registry():
    # a third party overrides the kit's registry fixture to add its in-process plugin
    sys.path.insert(0, {str(REPO / "tests" / "toy_plugin")!r})
    import trajbooster_toy
    from trajbooster.core.plugins import load_plugins

    return load_plugins(extra=[trajbooster_toy]).registry
"""


@pytest.fixture
def third_party(pytester):
    pytester.syspathinsert(str(REPO))
    pytester.makeconftest(THIRD_PARTY_CONFTEST)
    pytester.makepyfile(test_third_party=THIRD_PARTY_TESTS)
    return pytester


def test_ids_name_component_and_check(third_party):
    result = third_party.runpytest("-p", "trajbooster.testing.pytest_plugin", "--collect-only", "-q")
    text = result.stdout.str()
    assert "test_contract[LinearHand(linear_hand)-check_ee_inverse_round_trip]" in text
    assert "test_contract[InverseOff(linear_hand)-check_kind]" in text
    n = len(list(iter_checks(hands.REFERENCE())))
    assert text.count("test_contract[") == 2 * n


def test_broken_component_fails_its_check_in_a_third_party_suite(third_party):
    result = third_party.runpytest("-p", "trajbooster.testing.pytest_plugin", "-q")
    n = len(list(iter_checks(hands.REFERENCE())))
    result.assert_outcomes(passed=2 * n + 1, failed=1)
    result.stdout.fnmatch_lines(["*InverseOff(linear_hand)-check_ee_inverse_round_trip*"])
    result.stdout.fnmatch_lines(["*CheckFailure: check_ee_inverse_round_trip failed for InverseOff(linear_hand)*"])


def test_plugin_is_opt_in(third_party):
    result = third_party.runpytest("-q", "-k", "fixtures")
    result.stdout.fnmatch_lines(["*fixture 'synthetic_episode' not found*"])


def test_factories_give_a_fresh_instance_per_check():
    made = []

    def factory():
        made.append(policies.REFERENCE())
        return made[-1]

    params = check_params([factory])
    assert len(made) == len(params) == len({id(c) for c, _, _ in params})
    instance = policies.REFERENCE()
    assert {id(c) for c, _, _ in check_params([instance])} == {id(instance)}
