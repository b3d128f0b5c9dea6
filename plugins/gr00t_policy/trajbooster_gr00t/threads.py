"""Torch's intra-op threads for training and evaluation, set from the ``threads`` setting."""

from __future__ import annotations

import contextlib
from collections.abc import Iterator

import torch

from trajbooster.threads import resolve_threads


@contextlib.contextmanager
def torch_threads(requested: int) -> Iterator[int]:
    """Run torch on ``requested`` intra-op threads (0: the cores this process may use) inside the block.

    The setting is process-wide, so the previous value comes back afterwards. Yields the number in use.
    """
    n = resolve_threads(requested)
    prev = torch.get_num_threads()
    if n != prev:
        torch.set_num_threads(n)
    try:
        yield n
    finally:
        if torch.get_num_threads() != prev:
            torch.set_num_threads(prev)
