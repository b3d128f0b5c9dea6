"""Training batches from memory: the chunk table, the frame cache and the shuffled batch order.

:class:`TrainSamples` reads the non-video columns of the selected episodes once and builds every frame's
action chunk as LeRobot's ``delta_timestamps`` would (steps past the episode's end repeat its last action
and are flagged in ``action_is_pad``). With ``cache`` on it also decodes every episode's video once,
sequentially with LeRobot's decoder (random access decodes from the previous key frame on every visit),
resizes the frames to :func:`~trajbooster_gr00t.augment.stored_size` and keeps them as uint8 within
``cache_mb``; episodes beyond the budget are decoded on each visit, to the same stored size, so the cache
changes the speed and never the result. Rows whose state or action chunk is not finite, and episodes whose
video does not decode, are left out with a warning naming the file, episode and field.

:class:`ShuffledBatches` draws each epoch's order and one augmentation seed per batch from ``(seed,
epoch)``; a batch's images depend on its seed only, so the result is the same with or without DataLoader
workers, and a resumed run continues mid-epoch where it stopped.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Iterator, Sequence
from typing import Any

import numpy as np
import torch
from torchvision.transforms.v2 import functional as F  # noqa: N812

from trajbooster.core import progress
from trajbooster.core.errors import EpisodeError
from trajbooster_gr00t.augment import augment_batch, stored_size
from trajbooster_gr00t.data import ACTION_KEY, STATE_KEY, image_key

log = logging.getLogger(__name__)
DECODE_WINDOW = 64
"""Frames decoded per call when filling the cache (bounds the decoder's memory on long episodes)."""


def _to_stored(frames: torch.Tensor, size: tuple[int, int]) -> torch.Tensor:
    """LeRobot's float frames ``(..., 3, H, W)`` in [0, 1] -> uint8 at the stored size."""
    u8 = (frames * 255).round().to(torch.uint8)
    return u8 if tuple(u8.shape[-2:]) == tuple(size) else F.resize(u8, list(size), antialias=True)


class TrainSamples(torch.utils.data.Dataset):
    """The training rows of a LeRobot dataset; ``__getitems__((rows, seed))`` gives a whole batch.

    Args:
        lerobot_ds: From :func:`~trajbooster_gr00t.data.open_lerobot` (its ``delta_timestamps`` give the horizon).
        cameras: Camera suffixes, in order.
        image_size: ``(H, W)`` the backbone takes.
        augment: Random crop and colour jitter (else the centre crop).
        cache: Keep decoded frames in memory (see the module docstring).
        cache_mb: Memory budget of the frame cache (MiB).
        scene_key: Episode-level feature to give as ``scene`` (raw), for a policy with ``scene_key``.

    Attributes:
        frame_size: ``(h, w)`` frames are kept at.
        cached_rows: How many rows' frames are in the cache.
        cache_bytes: Memory the cache holds.
    """

    def __init__(self, lerobot_ds, cameras: Sequence[str], image_size: tuple[int, int], augment: bool = True,
                 cache: bool = True, cache_mb: float = 2048.0, scene_key: str | None = None):
        self.ds, self.cameras, self.image_size, self.augment = lerobot_ds, tuple(cameras), tuple(image_size), augment
        self.root = str(lerobot_ds.root)
        hf = lerobot_ds.hf_dataset.with_format("numpy")  # whole columns at once (row-wise access: ~1000x slower)
        cols = {k: torch.from_numpy(np.asarray(hf[k][:])) for k in (STATE_KEY, ACTION_KEY, *([scene_key] if scene_key
                                                                                             else []))}
        ints = {k: torch.from_numpy(np.asarray(hf[k][:])).long() for k in ("index", "episode_index", "frame_index",
                                                                           "task_index")}
        self.timestamp = torch.from_numpy(np.asarray(hf["timestamp"][:])).double()
        horizon = len(lerobot_ds.delta_indices[ACTION_KEY])
        rel = torch.full((int(ints["index"].max()) + 1,), -1, dtype=torch.long)
        rel[ints["index"]] = torch.arange(len(ints["index"]))
        ends = torch.as_tensor([[lerobot_ds.meta.episodes[int(e)]["dataset_from_index"],
                                 lerobot_ds.meta.episodes[int(e)]["dataset_to_index"]] for e in ints["episode_index"]])
        steps = ints["index"][:, None] + torch.arange(horizon)[None]
        self.action_is_pad = steps >= ends[:, 1:2]
        chunk_rows = rel[steps.clamp(max=ends[:, 1:2] - 1)]
        self.state = cols[STATE_KEY].float()
        self.action = cols[ACTION_KEY].float()[chunk_rows]
        self.episode_index, self.frame_index = ints["episode_index"], ints["frame_index"]
        self.task_index = ints["task_index"]
        self.tasks = {int(t): lerobot_ds.meta.tasks.iloc[int(t)].name for t in self.task_index.unique()}
        good = torch.isfinite(self.state).all(1) & torch.isfinite(self.action).flatten(1).all(1)
        self._warn_rows(~good, "non-finite values", f"{STATE_KEY} / {ACTION_KEY}")
        self.scene = cols[scene_key].float().reshape(len(self.state), -1) if scene_key else None
        if self.scene is not None:
            bad = good & ~torch.isfinite(self.scene).all(1)
            self._warn_rows(bad, "non-finite values", scene_key)
            good &= ~bad

        src = self._source_size()
        self.frame_size = stored_size(src, self.image_size)
        per_row = len(self.cameras) * 3 * self.frame_size[0] * self.frame_size[1]
        self._frames: torch.Tensor | None = None
        self._slot = torch.full((len(self.state),), -1, dtype=torch.long)  # row -> cache slot
        if cache and self.cameras:
            good &= self._fill_cache(int(cache_mb * 2**20) // max(1, per_row), good)
        self.rows = torch.nonzero(good).flatten()
        if len(self.rows) == 0:
            raise EpisodeError("no usable training frames (every row was left out; see the warnings)", file=self.root)
        # positions (into self.rows) of the episodes' first frames, which the scene read-out learns from
        self.first_rows = torch.nonzero(self.frame_index[self.rows] == 0).flatten()
        self.cached_rows = int((self._slot[self.rows] >= 0).sum())
        self.cache_bytes = 0 if self._frames is None else self._frames.numel()
        log.info("training rows: %d (%d with cached frames, %.1f MiB at %dx%d)", len(self.rows), self.cached_rows,
                 self.cache_bytes / 2**20, *self.frame_size)

    # set-up ------------------------------------------------------------------------------------------
    def _warn_rows(self, bad: torch.Tensor, what: str, field: str) -> None:
        for ep in self.episode_index[bad].unique().tolist():
            first = int(self.frame_index[bad & (self.episode_index == ep)].min())
            log.warning("%s: episode %d: %s in %s from frame %d; its frames are left out of training",
                        self.root, ep, what, field, first)

    def _source_size(self) -> tuple[int, int]:
        if not self.cameras:
            return self.image_size
        shape = [int(v) for v in self.ds.meta.features[image_key(self.cameras[0])]["shape"]]
        return (shape[1], shape[2]) if shape[0] == 3 and shape[-1] != 3 else (shape[0], shape[1])  # CHW or HWC

    def _episode_frames(self, ep: int, rows: torch.Tensor) -> torch.Tensor:
        """``(n, K, 3, h, w)`` uint8 frames of ``rows`` (all of episode ``ep``), decoded in order."""
        from lerobot.datasets.video_utils import decode_video_frames

        meta = self.ds.meta
        out = []
        for cam in self.cameras:
            key = image_key(cam)
            path = self.ds.root / meta.get_video_file_path(ep, key)
            start = float(meta.episodes[ep][f"videos/{key}/from_timestamp"])
            ts = (self.timestamp[rows] + start).tolist()
            parts = []
            for i in range(0, len(ts), DECODE_WINDOW):
                try:
                    f = decode_video_frames(path, ts[i:i + DECODE_WINDOW], self.ds.tolerance_s, self.ds.video_backend)
                except Exception as exc:  # PyAV and LeRobot raise many types for a broken or short video
                    raise EpisodeError(f"video does not decode: {exc}", file=str(path), episode=str(ep),
                                       field=key) from exc
                parts.append(_to_stored(f, self.frame_size))
            out.append(torch.cat(parts))
        return torch.stack(out, dim=1)

    def _fill_cache(self, capacity: int, good: torch.Tensor) -> torch.Tensor:
        """Decode episodes into the cache while they fit; returns the rows still usable."""
        episodes = self.episode_index[good].unique().tolist()
        need = [int((good & (self.episode_index == ep)).sum()) for ep in episodes]
        taken, slots = [], 0
        for ep, n in zip(episodes, need, strict=True):
            if slots + n > capacity:
                break
            taken.append(ep)
            slots += n
        if len(taken) < len(episodes):
            log.warning("frame cache: %d of %d episodes fit in cache_mb; the others are decoded on every visit",
                        len(taken), len(episodes))
        self._frames = torch.empty((slots, len(self.cameras), 3, *self.frame_size), dtype=torch.uint8)
        slot = 0
        # decoding is most of a large run's set-up (20 min for 400 episodes on a busy 2-core machine)
        with progress.task("decoding episode videos into the frame cache", total=len(taken)) as bar:
            for ep in taken:
                rows = torch.nonzero(good & (self.episode_index == ep)).flatten()
                bar.advance(1)
                try:
                    frames = self._episode_frames(ep, rows)
                except EpisodeError as exc:
                    log.warning("%s; episode %d is left out of training", exc, ep)
                    good = good & (self.episode_index != ep)
                    continue
                self._frames[slot:slot + len(rows)] = frames
                self._slot[rows] = torch.arange(slot, slot + len(rows))
                slot += len(rows)
        self._frames = self._frames[:slot]
        return good

    # access ------------------------------------------------------------------------------------------
    def __len__(self) -> int:
        return len(self.rows)

    def frames(self, rows: torch.Tensor) -> torch.Tensor:
        """``(B, K, 3, h, w)`` uint8 stored frames of dataset rows (from the cache, else decoded)."""
        out = torch.empty((len(rows), len(self.cameras), 3, *self.frame_size), dtype=torch.uint8)
        slots = self._slot[rows]
        hit = slots >= 0
        if self._frames is not None and hit.any():
            out[hit] = self._frames[slots[hit]]
        for i in torch.nonzero(~hit).flatten().tolist():
            item = self.ds[int(rows[i])]
            out[i] = torch.stack([_to_stored(item[image_key(c)], self.frame_size) for c in self.cameras])
        return out

    def __getitems__(self, request: tuple[list[int], int]) -> dict[str, Any]:
        """The batch of positions ``request[0]`` (into :attr:`rows`), augmented with seed ``request[1]``."""
        picks, seed = request
        rows = self.rows[torch.as_tensor(picks, dtype=torch.long)]
        gen = torch.Generator().manual_seed(int(seed))
        images = augment_batch(self.frames(rows), self.image_size, gen, self.augment) if self.cameras else \
            torch.zeros((len(rows), 0, 3, *self.image_size))
        out = {"images": images, "task": [self.tasks[int(t)] for t in self.task_index[rows]],
               "state": self.state[rows], "action": self.action[rows], "action_is_pad": self.action_is_pad[rows],
               "episode_index": self.episode_index[rows], "frame_index": self.frame_index[rows]}
        if self.scene is not None:
            out["scene"] = self.scene[rows]
        return out


def first(batch: Any) -> Any:
    """DataLoader ``collate_fn``: batches come whole from :meth:`TrainSamples.__getitems__`."""
    return batch


class ShuffledBatches(torch.utils.data.Sampler):
    """Batch sampler yielding ``(positions, augmentation seed)``; set :attr:`epoch` / :attr:`skip` before iterating.

    Args:
        n: Rows to draw from.
        batch_size: Rows per batch.
        seed: Base seed; an epoch's order comes from ``(seed, epoch)`` alone.
        drop_last: Leave out the last partial batch.
    """

    def __init__(self, n: int, batch_size: int, seed: int, drop_last: bool):
        self.n, self.batch_size, self.seed, self.drop_last = n, batch_size, seed, drop_last
        self.epoch, self.skip = 0, 0

    def __len__(self) -> int:
        return self.n // self.batch_size if self.drop_last else math.ceil(self.n / self.batch_size)

    def __iter__(self) -> Iterator[tuple[list[int], int]]:
        gen = torch.Generator().manual_seed(hash((self.seed, self.epoch)) & 0x7FFFFFFF)
        order = torch.randperm(self.n, generator=gen)
        seeds = torch.randint(0, 2**31 - 1, (len(self),), generator=gen)
        for b in range(self.skip, len(self)):
            yield order[b * self.batch_size:(b + 1) * self.batch_size].tolist(), int(seeds[b])
