"""An in-memory synthetic source dataset and broken variants of it."""

from __future__ import annotations

from pathlib import Path
from typing import Literal

import numpy as np

from trajbooster.core.config import ComponentConfig
from trajbooster.core.errors import EpisodeError
from trajbooster.core.interfaces import SourceDataset
from trajbooster.core.types import SourceEpisode
from trajbooster.core.video import VideoStream
from trajbooster.testing.fixtures import synthetic_episode

from . import Broken


class SyntheticSourceConfig(ComponentConfig):
    type: Literal["synthetic"] = "synthetic"
    num_episodes: int = 3
    num_frames: int = 30
    seed: int = 0
    root: str | None = None
    """A folder of ``<id>.npz`` episodes (written by ``from_episodes``) to read instead of generating."""


FIELDS = ("timestamps", "ee_pos", "ee_quat", "closure")


class SyntheticSource(SourceDataset):
    """Episodes generated from seeds, with a head camera, or read from npz files (wxyz) that
    :meth:`from_episodes` writes."""

    capabilities = frozenset({"video", "writable"})

    @classmethod
    def from_episodes(cls, episodes, root: Path):
        for ep in episodes:
            np.savez(Path(root) / f"{ep.episode_id}.npz", **{f: np.asarray(getattr(ep, f)) for f in FIELDS})
        return cls(SyntheticSourceConfig(root=str(root)))

    def episode_ids(self) -> list[str]:
        if self.config.root is not None:
            return sorted(p.stem for p in Path(self.config.root).glob("*.npz"))
        return [f"ep_{i:03d}" for i in range(self.config.num_episodes)]

    def load(self, episode_id: str) -> SourceEpisode:
        if episode_id not in self.episode_ids():
            raise EpisodeError("no such episode in the synthetic dataset", episode=episode_id, field="episode_id")
        if self.config.root is None:
            i = int(episode_id.split("_")[1])
            return synthetic_episode(self.config.seed + i, num_frames=self.config.num_frames, episode_id=episode_id,
                                     image_hw=(16, 16))
        path = Path(self.config.root) / f"{episode_id}.npz"
        with np.load(path) as data:
            arrays = {f: self.convert(f, np.asarray(data[f], dtype=np.float64)) for f in FIELDS}
        for f, a in arrays.items():
            if not np.all(np.isfinite(a)):
                raise EpisodeError("non-finite values", episode=episode_id, file=str(path), field=f)
        return synthetic_episode(0, num_frames=len(arrays["timestamps"]), with_video=False,
                                 episode_id=episode_id).replace(**arrays)

    def convert(self, field: str, a: np.ndarray) -> np.ndarray:
        """How a file's array becomes the episode's (identity: the files hold wxyz)."""
        return a


class DuplicateIds(SyntheticSource):
    def episode_ids(self) -> list[str]:
        ids = super().episode_ids()
        return ids + ids[:1]


class UnsafeIds(SyntheticSource):
    capabilities = frozenset({"video"})

    def episode_ids(self) -> list[str]:
        return [f"task/{i}" for i in super().episode_ids()]

    def load(self, episode_id: str) -> SourceEpisode:
        if episode_id not in self.episode_ids():
            raise EpisodeError("no such episode", episode=episode_id, field="episode_id")
        ep = SyntheticSource(self.config).load(episode_id.split("/", 1)[1])
        return ep.replace(episode_id=episode_id)


class ShuffledIds(SyntheticSource):
    """Order flips on every call, across instances (a plain unseeded shuffle of a few ids repeats an
    order often enough to make the kit's own test flaky)."""

    _calls = 0

    def episode_ids(self) -> list[str]:
        ids = super().episode_ids()
        ShuffledIds._calls += 1
        return ids[::-1] if ShuffledIds._calls % 2 else ids


class _Edit(SyntheticSource):
    """Loads the reference episode and applies :meth:`edit`."""

    def load(self, episode_id: str) -> SourceEpisode:
        return self.edit(super().load(episode_id))

    def edit(self, ep: SourceEpisode) -> SourceEpisode:
        raise NotImplementedError


class NonMonotonicTime(_Edit):
    def edit(self, ep):
        t = ep.timestamps.copy()
        t[[5, 6]] = t[[6, 5]]
        return ep.replace(timestamps=t)


class UnnormalisedQuat(_Edit):
    def edit(self, ep):
        return ep.replace(ee_quat=ep.ee_quat * 1.05)


class WrongQuatShape(_Edit):
    def edit(self, ep):
        return ep.replace(ee_quat=ep.ee_quat[..., 1:])  # (T, 2, 3): w dropped


class ClosureInMillimetres(_Edit):
    def edit(self, ep):
        return ep.replace(closure=ep.closure * 80.0)


class FpsMismatch(_Edit):
    def edit(self, ep):
        return ep.replace(fps=10.0)


class TimestampsInNanoseconds(_Edit):
    def edit(self, ep):
        return ep.replace(timestamps=(ep.timestamps * 1e9 + 1.7e18))


class NoisyLoad(_Edit):
    def edit(self, ep):
        return ep.replace(ee_pos=ep.ee_pos + np.random.default_rng().normal(0, 1e-4, ep.ee_pos.shape))


class KeyErrorOnUnknown(SyntheticSource):
    def load(self, episode_id):
        table = {i: i for i in self.episode_ids()}
        return super().load(table[episode_id])


class AnonymousEpisodeError(SyntheticSource):
    def load(self, episode_id):
        if episode_id not in self.episode_ids():
            raise EpisodeError("episode not found")
        return super().load(episode_id)


class FloatVideo(VideoStream):
    """Frames as float32 in [0, 1] instead of uint8."""

    def __init__(self, inner: VideoStream):
        self.inner = inner

    @property
    def uri(self) -> str:
        return self.inner.uri

    def iter_frames(self):
        for f in self.inner.iter_frames():
            yield f.astype(np.float32) / 255.0


class FloatFrames(_Edit):
    def edit(self, ep):
        return ep.replace(cameras={k: FloatVideo(v) for k, v in ep.cameras.items()})


class VideoWithoutCameras(_Edit):
    def edit(self, ep):
        return ep.replace(cameras={})


class SwappedHands(_Edit):
    """Hand axis read as [right, left]."""

    capabilities = frozenset({"video"})

    def edit(self, ep):
        return ep.replace(ee_pos=ep.ee_pos[:, ::-1].copy(), ee_quat=ep.ee_quat[:, ::-1].copy(),
                          closure=ep.closure[:, ::-1].copy())


class SwappedClosureColumns(SyntheticSource):
    """The files' closure columns read as [right, left] (poses right): only a written one-hand motion shows it."""

    def convert(self, field, a):
        return a[:, ::-1].copy() if field == "closure" else a


class ReadsXyzw(SyntheticSource):
    """Reads the files' wxyz quaternions as if they were xyzw."""

    def convert(self, field, a):
        return np.concatenate([a[..., 3:], a[..., :3]], axis=-1) if field == "ee_quat" else a


class NanBecomesZero(SyntheticSource):
    def convert(self, field, a):
        return np.nan_to_num(a, nan=0.0) if field != "timestamps" else a


def _cfg() -> SyntheticSourceConfig:
    return SyntheticSourceConfig()


def REFERENCE() -> SyntheticSource:
    return SyntheticSource(_cfg())


BROKEN = [
    Broken("check_source_episode_ids", "duplicate ids", lambda: DuplicateIds(_cfg())),
    Broken("check_source_episode_ids", "ids with a slash", lambda: UnsafeIds(_cfg())),
    Broken("check_source_episode_ids_deterministic", "unseeded id order", lambda: ShuffledIds(_cfg())),
    Broken("check_source_load_valid", "non-monotonic timestamps", lambda: NonMonotonicTime(_cfg())),
    Broken("check_source_load_valid", "non-unit quaternions", lambda: UnnormalisedQuat(_cfg())),
    Broken("check_source_load_valid", "quaternion shape (T, 2, 3)", lambda: WrongQuatShape(_cfg())),
    Broken("check_source_load_valid", "closure in mm", lambda: ClosureInMillimetres(_cfg())),
    Broken("check_source_load_valid", "fps inconsistent with timestamps", lambda: FpsMismatch(_cfg())),
    Broken("check_source_load_valid", "raw ns timestamps", lambda: TimestampsInNanoseconds(_cfg())),
    Broken("check_source_load_deterministic", "noise on every load", lambda: NoisyLoad(_cfg())),
    Broken("check_source_unknown_id", "KeyError on unknown id", lambda: KeyErrorOnUnknown(_cfg())),
    Broken("check_source_unknown_id", "EpisodeError without the id", lambda: AnonymousEpisodeError(_cfg())),
    Broken("check_source_video", "float frames", lambda: FloatFrames(_cfg())),
    Broken("check_source_video", "video capability without cameras", lambda: VideoWithoutCameras(_cfg())),
    Broken("check_source_hand_identity", "hands swapped", lambda: SwappedHands(_cfg())),
    Broken("check_source_hand_identity", "closure columns swapped", lambda: SwappedClosureColumns(_cfg())),
    Broken("check_source_quat_convention", "wxyz read as xyzw", lambda: ReadsXyzw(_cfg())),
    Broken("check_source_nan_fields", "NaN read as zero", lambda: NanBecomesZero(_cfg())),
]
