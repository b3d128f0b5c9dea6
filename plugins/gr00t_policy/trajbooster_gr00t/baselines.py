"""Simple bars a policy must clear offline, computed from the training episodes only.

Every bar predicts a ``(n, H, A)`` chunk in the policy's normalised action space for held-out frames:

* ``mean``: the training episodes' mean action, at every step;
* ``copy_state``: every action channel that the state also has (by name: the joint positions) holds the
  current state value; the others (base velocities, height) take the training mean;
* ``repeat_previous``: the action recorded at the previous frame of the same episode, held (at an episode's
  first frame, ``copy_state``);
* ``nearest_neighbour``: the training chunk that follows the training frame whose normalised state is
  nearest (Euclidean) to the current one.

Training frames are read from the dataset's parquet columns only (no video is decoded).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from trajbooster_gr00t.data import ACTION_KEY, STATE_KEY, DataSpec, open_lerobot

BARS = ("mean", "copy_state", "repeat_previous", "nearest_neighbour")


@dataclass(frozen=True)
class Frames:
    """Per-frame columns of some episodes: ``state (N, S)``, ``action (N, A)`` (physical units),
    ``episode (N,)`` and ``frame (N,)`` indices, sorted by episode then frame."""

    state: np.ndarray
    action: np.ndarray
    episode: np.ndarray
    frame: np.ndarray


def read_frames(root: Path, episodes: Sequence[int], fps: float) -> Frames:
    """The state and action columns of ``episodes`` of the dataset at ``root``."""
    ds = open_lerobot(root, 1, fps, list(episodes))
    cols = ds.hf_dataset.with_format("numpy").select_columns([STATE_KEY, ACTION_KEY, "episode_index",
                                                               "frame_index"])[:]
    order = np.lexsort((cols["frame_index"], cols["episode_index"]))
    return Frames(np.asarray(cols[STATE_KEY], np.float64)[order], np.asarray(cols[ACTION_KEY], np.float64)[order],
                  np.asarray(cols["episode_index"])[order], np.asarray(cols["frame_index"])[order])


def chunks(frames: Frames, horizon: int) -> np.ndarray:
    """``(N, horizon, A)``: the ``horizon`` actions from each frame on, within its episode (the last repeated)."""
    n = frames.action.shape[0]
    idx = np.arange(n)[:, None] + np.arange(horizon)[None, :]
    last = np.empty(n, np.int64)  # index of the last frame of each frame's episode
    ends = np.flatnonzero(np.r_[frames.episode[1:] != frames.episode[:-1], True])
    starts = np.r_[0, ends[:-1] + 1]
    for s, e in zip(starts, ends, strict=True):
        last[s:e + 1] = e
    return frames.action[np.minimum(idx, last[:, None])]


class Bars:
    """The bars of :data:`BARS` for one policy's data spec and training frames.

    Args:
        spec: The policy's data spec (names and normalisation).
        train: The training episodes' frames.
        horizon: Chunk length ``H``.
    """

    def __init__(self, spec: DataSpec, train: Frames, horizon: int):
        if train.state.shape[0] == 0:
            raise ValueError("no training frames to compute the bars from")
        self.spec, self.horizon = spec, horizon
        self.mean_phys = train.action.mean(axis=0)
        state_col = {name: i for i, name in enumerate(spec.state_names)}
        self.copy = [(j, state_col[name]) for j, name in enumerate(spec.action_names) if name in state_col]
        self._train_state = self._norm_state(train.state)
        self._train_chunks = chunks(train, horizon)
        self.constant = (train.action.max(axis=0) - train.action.min(axis=0)) < 1e-8
        """``(A,)`` action channels that never change in the training episodes (excluded from the scores)."""

    def _norm_state(self, state: np.ndarray) -> np.ndarray:
        return self.spec.state.normalize(torch.as_tensor(state, dtype=torch.float64)).numpy()

    def _norm_action(self, action: np.ndarray) -> np.ndarray:
        return self.spec.action.normalize(torch.as_tensor(action, dtype=torch.float64)).numpy()

    def _hold(self, phys: np.ndarray) -> np.ndarray:
        return np.repeat(self._norm_action(phys)[:, None, :], self.horizon, axis=1)

    def mean(self, n: int) -> np.ndarray:
        """``(n, H, A)`` the training mean action."""
        return self._hold(np.tile(self.mean_phys, (n, 1)))

    def copy_state(self, state: np.ndarray) -> np.ndarray:
        """``(n, H, A)`` the current joint state held, the training mean elsewhere."""
        phys = np.tile(self.mean_phys, (state.shape[0], 1))
        for j, i in self.copy:
            phys[:, j] = state[:, i]
        return self._hold(phys)

    def repeat_previous(self, state: np.ndarray, previous: np.ndarray | None) -> np.ndarray:
        """``(n, H, A)`` the previous frame's recorded action held; rows of ``previous`` that are NaN (an
        episode's first frame) fall back to :meth:`copy_state`."""
        out = self.copy_state(state)
        if previous is not None:
            ok = ~np.isnan(previous).any(axis=1)
            out[ok] = self._hold(previous[ok])
        return out

    def nearest_neighbour(self, state: np.ndarray) -> np.ndarray:
        """``(n, H, A)`` the chunk after the training frame with the nearest normalised state."""
        q, t = self._norm_state(state), self._train_state
        d = (q * q).sum(1)[:, None] + (t * t).sum(1)[None, :] - 2.0 * q @ t.T  # squared distances, (n, N)
        return self._norm_action(self._train_chunks[np.argmin(d, axis=1)])
