"""Issue 26, thread discipline: thread counts come from the cores this process may use, and OpenMP waits
passively unless the user says otherwise, set before torch loads."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

from trajbooster.threads import available_cores, resolve_threads

# Records whether OMP_WAIT_POLICY was in the environment at the moment torch's module started loading.
_PROBE = """
import importlib.abc, os, sys
class Probe(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path=None, target=None):
        if name == "torch" and "seen" not in globals():
            globals()["seen"] = os.environ.get("OMP_WAIT_POLICY")
        return None
sys.meta_path.insert(0, Probe())
import {module}
print(globals().get("seen"))
"""


def test_cores_from_omp_num_threads_else_affinity(monkeypatch):
    monkeypatch.setenv("OMP_NUM_THREADS", "3")
    assert available_cores() == 3 and resolve_threads(0) == 3 and resolve_threads(5) == 5
    monkeypatch.delenv("OMP_NUM_THREADS")
    assert available_cores() == len(os.sched_getaffinity(0))
    with pytest.raises(ValueError, match="threads must be >= 0"):
        resolve_threads(-1)


def test_affinity_limits_the_count():
    """Under ``taskset`` (one core allowed) the count is 1, whatever the machine has."""
    code = "import os; os.environ.pop('OMP_NUM_THREADS', None); from trajbooster.threads import available_cores; " \
           "print(available_cores())"
    cpu = min(os.sched_getaffinity(0))
    out = subprocess.run([sys.executable, "-c", f"import os; os.sched_setaffinity(0, {{{cpu}}}); {code}"],
                         capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "1"


@pytest.mark.parametrize("module", ["trajbooster_gr00t.data", "trajbooster, torch"])
def test_wait_policy_is_passive_before_torch_loads(module):
    """``trajbooster_gr00t.data`` imports torch on its first line; the package imports the core first."""
    env = {k: v for k, v in os.environ.items() if k != "OMP_WAIT_POLICY"}
    for given, want in ((None, "PASSIVE"), ("ACTIVE", "ACTIVE")):
        if given:
            env["OMP_WAIT_POLICY"] = given
        out = subprocess.run([sys.executable, "-c", _PROBE.format(module=module)], env=env, capture_output=True,
                             text=True, check=True)
        assert out.stdout.strip().splitlines()[-1] == want
