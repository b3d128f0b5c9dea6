"""Checks for :class:`~trajbooster.core.interfaces.WorkspaceMapper` components.

Input episodes: ``mapper.contract_episode()`` when the mapper defines it (a short episode in the source
frame it expects), else :func:`~trajbooster.testing.fixtures.synthetic_episode` in ``"agibot_base"``.
Fittable mappers are first fitted on a few synthetic episodes in the same frame.
"""

from __future__ import annotations

import json

import numpy as np

from trajbooster.core.errors import EpisodeError
from trajbooster.core.rotations import quat_angle_error, quat_multiply
from trajbooster.core.types import SourceEpisode
from trajbooster.testing.base import check, ensure, ensure_identical, fail
from trajbooster.testing.fixtures import synthetic_episode
from trajbooster.testing.validation import validate_source_episode

ROTATION_RATE_TOL = 1e-4
"""rad; allowed change of the frame-to-frame rotation angle under a workspace mapping."""


def contract_input(mapper) -> SourceEpisode:
    """The episode the checks map."""
    make = getattr(mapper, "contract_episode", None)
    return make() if callable(make) else synthetic_episode(0, num_frames=45, with_video=False)


def fit_episodes(mapper) -> list[SourceEpisode]:
    """Episodes a fittable mapper is fitted on: the contract input and four synthetic ones in its frame."""
    ep = contract_input(mapper)
    return [ep] + [synthetic_episode(s, num_frames=45, frame=ep.frame, with_video=False) for s in range(1, 5)]


def ready(mapper):
    """Fit a fittable mapper that is not fitted yet; return it."""
    if "fittable" in mapper.capabilities and not mapper.fitted:
        mapper.fit(fit_episodes(mapper))
    return mapper


def _same_map(a: SourceEpisode, b: SourceEpisode, what: str) -> None:
    for name in ("ee_pos", "ee_quat", "closure", "timestamps"):
        ensure_identical(getattr(a, name), getattr(b, name), f"{what}: {name}")
    ensure_identical(np.asarray(a.clipped), np.asarray(b.clipped), f"{what}: clipped")


def _identical_maps(a: SourceEpisode, b: SourceEpisode) -> bool:
    try:
        _same_map(a, b, "")
    except AssertionError:
        return False
    return True


@check("workspace_mapper", requires="fittable")
def check_mapper_fit(mapper) -> None:
    """``fit`` on synthetic episodes runs and ``fitted`` is True afterwards."""
    mapper.fit(fit_episodes(mapper))
    ensure(mapper.fitted is True, f"fitted is {mapper.fitted!r} after fit(), expected True")


@check("workspace_mapper")
def check_mapper_map_valid(mapper) -> None:
    """``map`` returns a valid episode in ``target_frame`` with the same frames and a ``(T,)`` bool ``clipped``."""
    ep = contract_input(mapper)
    out = ready(mapper).map(ep)
    ensure(isinstance(out, SourceEpisode), f"map returned {type(out).__name__}, expected SourceEpisode")
    ensure(out.frame == mapper.target_frame,
           f"mapped frame is {out.frame!r}, expected the mapper's target_frame {mapper.target_frame!r}")
    ensure(out.num_frames == ep.num_frames, f"map changed T from {ep.num_frames} to {out.num_frames}")
    ensure(out.episode_id == ep.episode_id, f"map changed the episode id to {out.episode_id!r}")
    clipped = out.clipped
    ensure(isinstance(clipped, np.ndarray) and clipped.shape == (ep.num_frames,) and clipped.dtype == bool,
           f"clipped is {getattr(clipped, 'shape', None)} {getattr(clipped, 'dtype', type(clipped).__name__)}, "
           f"expected ({ep.num_frames},) bool")
    problems = validate_source_episode(out)
    ensure(not problems, "; ".join(problems))


@check("workspace_mapper")
def check_mapper_deterministic(mapper) -> None:
    """Mapping the same episode twice gives identical results."""
    ep = contract_input(mapper)
    ready(mapper)
    _same_map(mapper.map(ep), mapper.map(ep), "two maps of the same episode")


@check("workspace_mapper")
def check_mapper_state_dict_round_trip(mapper) -> None:
    """``state_dict()`` is JSON-serialisable; loaded into a fresh instance it gives identical maps."""
    ep = contract_input(mapper)
    state = ready(mapper).state_dict()
    ensure(isinstance(state, dict), f"state_dict() returned {type(state).__name__}, expected a dict")
    try:
        text = json.dumps(state)
    except (TypeError, ValueError) as exc:
        fail(f"state_dict() is not JSON-serialisable: {exc}")
    fresh = type(mapper)(mapper.config)
    fresh.load_state_dict(json.loads(text))
    first = mapper.map(ep)
    if not _identical_maps(first, mapper.map(ep)):
        return  # nondeterminism is check_mapper_deterministic's finding
    _same_map(first, fresh.map(ep), "map of the original vs a fresh instance given its state_dict")


NAN_FIELDS = ("ee_pos", "ee_quat", "closure")
"""The float fields a NaN is planted in, one at a time."""


@check("workspace_mapper")
def check_mapper_nan_input(mapper) -> None:
    """An episode with one NaN in ``ee_pos``, ``ee_quat`` or ``closure`` raises EpisodeError naming the episode."""
    ep = contract_input(mapper)
    ready(mapper)
    for name in NAN_FIELDS:
        arr = np.array(getattr(ep, name), dtype=np.float64, copy=True)
        arr.reshape(arr.shape[0], -1)[ep.num_frames // 2, 0] = np.nan
        eid = f"contract_nan_{name}"
        try:
            mapper.map(ep.replace(episode_id=eid, **{name: arr}))
        except EpisodeError as exc:
            ensure(eid in str(exc), f"the EpisodeError for a NaN in {name} does not name the episode: {exc}")
            continue
        except Exception as exc:
            fail(f"map(episode with a NaN in {name}) raised {type(exc).__name__} ({exc}), expected EpisodeError")
        fail(f"map(episode with a NaN in {name}) returned instead of raising EpisodeError")


def _increments(q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Frame-to-frame rotations of ``(T, 2, 4)`` wxyz tracks: body-frame ``q_t^-1 q_t+1`` and world-frame
    ``q_t+1 q_t^-1``, each ``(T - 1, 2, 4)``."""
    conj = q * np.array([1.0, -1.0, -1.0, -1.0])
    return quat_multiply(conj[:-1], q[1:]), quat_multiply(q[1:], conj[:-1])


@check("workspace_mapper")
def check_mapper_keeps_rotation_rates(mapper) -> None:
    """Orientations change by a constant frame rotation: the frame-to-frame rotations are kept.

    A constant change of base frame (``q' = A q``) keeps the body-frame increments ``q_t^-1 q_t+1``, a
    constant tool offset (``q' = q B``) keeps the world-frame ones; one of the two must be unchanged. This
    catches component-order mistakes (xyzw read as wxyz), which keep the angles but not the axes. A mapper
    that deliberately reshapes orientations declares the capability ``"reorients"`` to skip the check.
    """
    if "reorients" in mapper.capabilities:
        return
    ep = contract_input(mapper)
    out = np.asarray(ready(mapper).map(ep).ee_quat, dtype=np.float64)
    if out.shape != ep.ee_quat.shape:
        return  # a changed frame count is check_mapper_map_valid's finding, not this check's
    before, after = _increments(np.asarray(ep.ee_quat, dtype=np.float64)), _increments(out)
    worst = [float(np.max(quat_angle_error(a, b))) if a.size else 0.0 for a, b in zip(after, before, strict=True)]
    ensure(min(worst) <= ROTATION_RATE_TOL,
           f"frame-to-frame rotations change by up to {min(worst):.3g} rad under the mapping (neither a constant "
           f"base-frame nor a constant tool-frame rotation; are quaternions wxyz?)")
