"""Deterministic seeds that do not depend on batching or ordering."""

from __future__ import annotations

import hashlib


def derive_seed(seed: int, *keys: str | int) -> int:
    """A 31-bit seed from a base seed and keys (e.g. an episode id), stable across processes.

    Python's ``hash`` is salted per process, so a digest is used instead.
    """
    h = hashlib.blake2b(digest_size=8)
    h.update(str(int(seed)).encode())
    for k in keys:
        h.update(b"\x00" + str(k).encode())
    return int.from_bytes(h.digest(), "little") & 0x7FFFFFFF
