"""Checks for :class:`~trajbooster.core.interfaces.SourceDataset` components.

Only the first :data:`MAX_EPISODES` episodes are loaded, so the checks stay fast on real datasets.
"""

from __future__ import annotations

import itertools

import numpy as np

from trajbooster.core.errors import EpisodeError
from trajbooster.core.types import SourceEpisode
from trajbooster.testing.base import check, ensure, ensure_identical, fail
from trajbooster.testing.validation import SAFE_ID, validate_source_episode

MAX_EPISODES = 2
"""How many episodes the checks load."""
UNKNOWN_ID = "trajbooster-contract-no-such-episode"


def _first_ids(source) -> list[str]:
    ids = source.episode_ids()
    ensure(isinstance(ids, list | tuple) and len(ids) > 0, f"episode_ids() returned {ids!r}, expected a non-empty list")
    return list(ids)[:MAX_EPISODES]


@check("source")
def check_source_episode_ids(source) -> None:
    """``episode_ids()`` is a non-empty list of unique, file-name-safe strings."""
    ids = source.episode_ids()
    ensure(isinstance(ids, list | tuple), f"episode_ids() returned {type(ids).__name__}, expected a list")
    ensure(len(ids) > 0, "episode_ids() is empty")
    bad = [i for i in ids if not isinstance(i, str) or not SAFE_ID.match(i)]
    ensure(not bad, f"episode ids {bad[:3]!r} are not file-name-safe strings ([A-Za-z0-9_.-]+)")
    dups = sorted({i for i in ids if ids.count(i) > 1}) if len(set(ids)) != len(ids) else []
    ensure(not dups, f"episode ids are not unique: {dups[:3]!r} repeat")


@check("source")
def check_source_episode_ids_deterministic(source) -> None:
    """Two calls, and a second instance built from the same config, list the same ids in the same order."""
    first, second = list(source.episode_ids()), list(source.episode_ids())
    ensure(first == second, "two calls of episode_ids() give different lists (order must be deterministic)")
    other = type(source)(source.config)
    ensure(list(other.episode_ids()) == first,
           "a second instance from the same config lists different episode ids")


@check("source")
def check_source_load_valid(source) -> None:
    """``load(id)`` returns a :class:`SourceEpisode` that passes :func:`validate_source_episode`."""
    for eid in _first_ids(source):
        ep = source.load(eid)
        ensure(isinstance(ep, SourceEpisode), f"load({eid!r}) returned {type(ep).__name__}, expected SourceEpisode")
        ensure(ep.episode_id == eid, f"load({eid!r}) returned an episode with id {ep.episode_id!r}")
        # an unsafe id is check_source_episode_ids' finding (the id was compared with the listed one above)
        problems = [p for p in validate_source_episode(ep) if not p.startswith("episode_id:")]
        ensure(not problems, f"episode {eid}: " + "; ".join(problems))


@check("source")
def check_source_load_deterministic(source) -> None:
    """Loading the same episode twice gives equal arrays and text."""
    for eid in _first_ids(source):
        a, b = source.load(eid), source.load(eid)
        for name in ("timestamps", "ee_pos", "ee_quat", "closure"):
            ensure_identical(getattr(a, name), getattr(b, name), f"episode {eid} {name} loaded twice")
        ensure((a.instruction, a.task_id, a.fps, a.subtasks) == (b.instruction, b.task_id, b.fps, b.subtasks),
               f"episode {eid}: instruction, task, fps or subtasks differ between two loads")
        ensure(sorted(a.cameras) == sorted(b.cameras), f"episode {eid}: cameras differ between two loads")


@check("source")
def check_source_unknown_id(source) -> None:
    """Loading an id that is not in the dataset raises EpisodeError (not KeyError) naming the id."""
    ensure(UNKNOWN_ID not in source.episode_ids(), "the contract's unknown id is listed by the dataset")
    try:
        source.load(UNKNOWN_ID)
    except EpisodeError as exc:
        ensure(UNKNOWN_ID in str(exc), f"the EpisodeError does not name the id: {exc}")
        return
    except Exception as exc:
        fail(f"load(unknown id) raised {type(exc).__name__} ({exc}), expected EpisodeError naming the id")
    fail("load(unknown id) returned instead of raising EpisodeError")


@check("source", requires="video")
def check_source_video(source) -> None:
    """A ``"video"`` source's episodes carry cameras; one decodes to ``(H, W, 3)`` uint8 frames.

    Only the first two frames are decoded (a whole real video would take seconds and gigabytes).
    """
    eid = _first_ids(source)[0]
    ep = source.load(eid)
    ensure(len(ep.cameras) > 0, f"episode {eid} has no cameras although the source declares 'video'")
    name, stream = next(iter(ep.cameras.items()))
    frames = list(itertools.islice(stream.iter_frames(), 2))
    ensure(frames, f"episode {eid} camera {name!r} decoded no frames")
    stack = np.stack([np.asarray(f) for f in frames])
    ensure(stack.ndim == 4 and stack.shape[-1] == 3 and stack.dtype == np.uint8,
           f"episode {eid} camera {name!r} decodes to {stack.shape} {stack.dtype}, expected (N, H, W, 3) uint8")
