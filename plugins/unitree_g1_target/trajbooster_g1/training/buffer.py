"""The bounded aggregation dataset D of DAgger: a ring buffer of (features, labels), saved as npz."""

from __future__ import annotations

from pathlib import Path

import numpy as np


class RingBuffer:
    """At most ``capacity`` rows of ``(D,)`` features and ``(4,)`` labels; the oldest rows go first.

    Args:
        capacity: Maximum number of rows.
        dim: Feature dimension ``D``.
    """

    def __init__(self, capacity: int, dim: int):
        self.capacity, self.dim = int(capacity), int(dim)
        self.x = np.zeros((self.capacity, self.dim), np.float32)
        self.y = np.zeros((self.capacity, 4), np.float32)
        self.size = 0
        self.head = 0

    def add(self, x: np.ndarray, y: np.ndarray) -> None:
        """Append ``(B, D)`` features and ``(B, 4)`` labels."""
        for row in range(0, len(x), self.capacity):
            xb, yb = x[row:row + self.capacity], y[row:row + self.capacity]
            idx = (self.head + np.arange(len(xb))) % self.capacity
            self.x[idx], self.y[idx] = xb, yb
            self.head = int((self.head + len(xb)) % self.capacity)
            self.size = min(self.capacity, self.size + len(xb))

    def arrays(self) -> tuple[np.ndarray, np.ndarray]:
        """The stored rows (order not meaningful)."""
        return self.x[:self.size], self.y[:self.size]

    def save(self, path: Path) -> None:
        """Write to an npz file (no pickles)."""
        np.savez(path, x=self.x[:self.size], y=self.y[:self.size], head=self.head, capacity=self.capacity)

    @classmethod
    def load(cls, path: Path, dim: int) -> RingBuffer:
        """Read what :meth:`save` wrote."""
        with np.load(path, allow_pickle=False) as f:
            buf = cls(int(f["capacity"]), dim)
            n = f["x"].shape[0]
            buf.x[:n], buf.y[:n] = f["x"], f["y"]
            buf.size, buf.head = n, int(f["head"])
        return buf
