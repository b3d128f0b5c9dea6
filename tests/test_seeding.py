"""Per-episode seeds: distinct per episode id and per run seed, in 31 bits, and the same in another process
(Python's salted ``hash`` would not be)."""

from __future__ import annotations

import os
import subprocess
import sys

from trajbooster.core.seeding import derive_seed


def test_seeds_differ_per_key_and_per_run_seed():
    ids = [f"ep_{i:03d}" for i in range(200)]
    seeds = {derive_seed(3, i) for i in ids}
    assert len(seeds) == len(ids)
    assert all(0 <= s < 2 ** 31 for s in seeds)
    assert derive_seed(3, "ep_000") != derive_seed(4, "ep_000")
    assert derive_seed(3, "a", "b") != derive_seed(3, "ab") != derive_seed(3, "b", "a")
    assert derive_seed(3, "ep_000") == derive_seed(3, "ep_000")


def test_seeds_are_the_same_in_another_process():
    code = "from trajbooster.core.seeding import derive_seed; print(derive_seed(3, 'ep_007', 2))"
    out = {subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True,
                          env={**os.environ, "PYTHONHASHSEED": h}).stdout.strip() for h in ("1", "2")}
    assert out == {str(derive_seed(3, "ep_007", 2))}
