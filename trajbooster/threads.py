"""How many CPU threads this process may use, and OpenMP's waiting policy (standard library only).

Imported by ``trajbooster/__init__.py`` before anything loads torch: OpenMP (libgomp, torch's intra-op
backend and MKL's) reads ``OMP_WAIT_POLICY`` once, when the library is loaded, so it must be in the
environment before the first ``import torch``.
"""

from __future__ import annotations

import os

WAIT_POLICY = "PASSIVE"
"""Default OpenMP wait policy. Idle OpenMP threads sleep instead of spinning for ~300k iterations: beside
another CPU-bound process, spinning threads take the cores the working thread needs: training the tiny
policy on 2 shared cores ran at 0.20x of its idle rate beside a busy loop, 1.12x passive, with 7x less CPU
per sample (``benchmarks/policy_train.py``, docs/experiments/policy_speed.md). Set
``OMP_WAIT_POLICY=ACTIVE`` in the environment to keep spinning."""


def default_wait_policy() -> None:
    """Set ``OMP_WAIT_POLICY`` to :data:`WAIT_POLICY` unless the user set it (no effect once torch is loaded)."""
    os.environ.setdefault("OMP_WAIT_POLICY", WAIT_POLICY)


def available_cores() -> int:
    """CPU cores this process may run on: ``OMP_NUM_THREADS`` when set (Ray sets it to a worker's CPUs), else
    the affinity mask (``os.sched_getaffinity``; a container's or ``taskset``'s limit), else ``os.cpu_count()``."""
    env = os.environ.get("OMP_NUM_THREADS", "").strip()
    if env.isdigit() and int(env) > 0:
        return int(env)
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):  # not on Linux
        return max(1, os.cpu_count() or 1)


def resolve_threads(requested: int) -> int:
    """Threads to use for a ``threads`` setting: ``requested`` when > 0, else :func:`available_cores`."""
    if requested < 0:
        raise ValueError(f"threads must be >= 0 (0: the available cores), got {requested}")
    return requested if requested > 0 else available_cores()
