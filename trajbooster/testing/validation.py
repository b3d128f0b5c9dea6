"""Structural validation of the episodes that cross the interfaces, as lists of problems in words.

:func:`validate_source_episode` and :func:`validate_target_episode` return one string per problem
(``"<field>: <what is wrong>"``) and an empty list when the episode is fine. The contract checks use them,
and so can the pipeline, to skip a bad episode with a recorded reason instead of crashing later.
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from typing import Any

import numpy as np

from trajbooster.core.types import Layout, SourceEpisode, TargetEpisode
from trajbooster.core.video import VideoStream

QUAT_NORM_TOL = 1e-3
"""Largest allowed ``| ||q|| - 1 |`` of a quaternion."""
T0_TOL = 1e-3
"""Largest allowed first timestamp, seconds."""
FPS_REL_TOL = 0.1
"""Allowed relative difference between ``1 / fps`` and the median timestamp step."""
ERR_TOL = 1e-4
"""Allowed disagreement between reported tracking errors and the ones recomputed from the poses
(metres for positions, radians for rotations)."""
END_EFFECTORS = ("gripper", "dexterous")
SAFE_ID = re.compile(r"^[A-Za-z0-9_.-]+$")
"""Episode ids must be usable as file names."""


def _array(problems: list[str], name: str, value: Any, shape: tuple[int | None, ...],
           dtype_kind: str = "f", dtype: type | None = None, finite: bool = True) -> np.ndarray | None:
    """Check one array's type, shape (None = any size), dtype and finiteness; return it when usable."""
    if not isinstance(value, np.ndarray):
        problems.append(f"{name}: expected a numpy array, got {type(value).__name__}")
        return None
    if value.ndim != len(shape) or any(s is not None and s != v for s, v in zip(shape, value.shape, strict=False)):
        want = "(" + ", ".join("?" if s is None else str(s) for s in shape) + ")"
        problems.append(f"{name}: shape {value.shape}, expected {want}")
        return None
    if dtype is not None and value.dtype != dtype:
        problems.append(f"{name}: dtype {value.dtype}, expected {np.dtype(dtype)}")
        return None
    if value.dtype.kind != dtype_kind:
        kinds = {"f": "floating point", "b": "bool"}
        problems.append(f"{name}: dtype {value.dtype}, expected {kinds.get(dtype_kind, dtype_kind)}")
        return None
    if finite and dtype_kind == "f" and not np.all(np.isfinite(value)):
        bad = np.argwhere(~np.isfinite(value))[0]
        problems.append(f"{name}: non-finite value at index {tuple(int(i) for i in bad)}")
        return None
    return value


def _quats(problems: list[str], name: str, q: np.ndarray | None, rows: np.ndarray | None = None) -> None:
    """Unit-norm check of ``(T, 2, 4)`` quaternions (only frames where ``rows`` is True)."""
    if q is None:
        return
    sel = q if rows is None else q[rows]
    if sel.size == 0:
        return
    dev = np.abs(np.linalg.norm(sel, axis=-1) - 1.0)
    if not np.all(np.isfinite(dev)) or dev.max() > QUAT_NORM_TOL:
        idx = np.unravel_index(int(np.nanargmax(np.where(np.isfinite(dev), dev, np.inf))), dev.shape)
        problems.append(f"{name}: not unit quaternions (| |q| - 1 | = {float(dev[idx]):.3g} at frame {idx[0]}, "
                        f"hand {idx[1]}; wxyz expected)")


def _timestamps(problems: list[str], t: Any, fps: Any) -> np.ndarray | None:
    ts = _array(problems, "timestamps", t, (None,))
    if ts is None:
        return None
    if ts.shape[0] == 0:
        problems.append("timestamps: episode has no frames")
        return None
    steps = np.diff(ts)
    if np.any(steps <= 0):
        i = int(np.argmax(steps <= 0))
        problems.append(f"timestamps: not strictly increasing at frame {i + 1} ({ts[i]:.6g} -> {ts[i + 1]:.6g} s)")
    if abs(float(ts[0])) > T0_TOL:
        problems.append(f"timestamps: start at {float(ts[0]):.6g} s, expected 0 (seconds from the first frame)")
    if not isinstance(fps, int | float | np.number) or not np.isfinite(fps) or fps <= 0:
        problems.append(f"fps: {fps!r}, expected a positive number")
    elif steps.size and np.all(steps > 0):
        med = float(np.median(steps))
        if abs(med * float(fps) - 1.0) > FPS_REL_TOL:
            problems.append(f"fps: {fps} Hz but the median timestamp step is {med:.6g} s ({1.0 / med:.4g} Hz)")
    return ts


def _cameras(problems: list[str], cameras: Any) -> None:
    if not isinstance(cameras, Mapping):
        problems.append(f"cameras: expected a mapping name -> VideoStream, got {type(cameras).__name__}")
        return
    for name, stream in cameras.items():
        if not isinstance(name, str) or not name:
            problems.append(f"cameras: camera name {name!r} is not a non-empty string")
        if not isinstance(stream, VideoStream):
            problems.append(f"cameras[{name!r}]: {type(stream).__name__} is not a VideoStream")


def _identity_problems(ep: SourceEpisode | TargetEpisode) -> list[str]:
    """Problems with the id, task id and instruction fields shared by both episode types."""
    problems: list[str] = []
    if not isinstance(ep.episode_id, str) or not SAFE_ID.match(ep.episode_id):
        problems.append(f"episode_id: {ep.episode_id!r} is not a file-name-safe string ([A-Za-z0-9_.-]+)")
    for name in ("task_id", "instruction"):
        if not isinstance(getattr(ep, name), str):
            problems.append(f"{name}: expected a string, got {type(getattr(ep, name)).__name__}")
    return problems


def validate_source_episode(ep: Any) -> list[str]:
    """Problems with a :class:`~trajbooster.core.types.SourceEpisode`, one string each.

    Checks: array types, shapes ``(T,)``, ``(T, 2, 3)``, ``(T, 2, 4)``, ``(T, 2)``, float dtypes, finite
    values, unit quaternions (within :data:`QUAT_NORM_TOL`), strictly increasing timestamps starting at 0,
    closure in ``[0, 1]``, ``fps`` positive and consistent with the timestamps, a non-empty frame name, a
    known end effector, subtasks inside the episode, cameras that are VideoStreams, ``clipped`` ``(T,)``
    bool when set, and a file-name-safe episode id.

    Args:
        ep: The episode.

    Returns:
        The problems; empty when the episode is valid.
    """
    if not isinstance(ep, SourceEpisode):
        return [f"(episode): expected a SourceEpisode, got {type(ep).__name__}"]
    problems = _identity_problems(ep)
    if not isinstance(ep.frame, str) or not ep.frame:
        problems.append(f"frame: {ep.frame!r} is not a non-empty frame name")
    if ep.end_effector not in END_EFFECTORS:
        problems.append(f"end_effector: {ep.end_effector!r}, expected one of {list(END_EFFECTORS)}")
    ts = _timestamps(problems, ep.timestamps, ep.fps)
    n = None if ts is None else ts.shape[0]
    _array(problems, "ee_pos", ep.ee_pos, (n, 2, 3))
    _quats(problems, "ee_quat", _array(problems, "ee_quat", ep.ee_quat, (n, 2, 4)))
    closure = _array(problems, "closure", ep.closure, (n, 2))
    if closure is not None and (closure.min() < 0.0 or closure.max() > 1.0):
        problems.append(f"closure: values in [{closure.min():.4g}, {closure.max():.4g}], expected within [0, 1]")
    if ep.clipped is not None:
        _array(problems, "clipped", ep.clipped, (n,), dtype_kind="b")
    for i, st in enumerate(ep.subtasks):
        ok = isinstance(st.start_frame, int | np.integer) and isinstance(st.end_frame, int | np.integer)
        if not ok or not 0 <= st.start_frame <= st.end_frame or (n is not None and st.end_frame >= n):
            problems.append(f"subtasks[{i}]: frames {st.start_frame}..{st.end_frame} outside the episode "
                            f"(0..{'?' if n is None else n - 1})")
    _cameras(problems, ep.cameras)
    return problems


def _errors_consistent(problems: list[str], ep: TargetEpisode, rows: np.ndarray) -> None:
    """Reported pos/rot errors must be the documented functions of achieved and target poses.

    The rotation angle comes from scipy (the magnitude of the relative rotation, read as wxyz), not from the
    core's helper, so a wrong core formula cannot agree with itself here.
    """
    from scipy.spatial.transform import Rotation

    pos = np.linalg.norm(ep.ee_pos[rows] - ep.ee_target_pos[rows], axis=-1)
    q, q_ref = (np.asarray(a, dtype=np.float64)[rows].reshape(-1, 4) for a in (ep.ee_quat, ep.ee_target_quat))
    if q.shape[0] == 0:
        return
    rot = (Rotation.from_quat(q, scalar_first=True).inv() * Rotation.from_quat(q_ref, scalar_first=True)
           ).magnitude().reshape(pos.shape)
    for name, reported, recomputed in (("pos_err", ep.pos_err[rows], pos), ("rot_err", ep.rot_err[rows], rot)):
        diff = np.abs(reported - recomputed)
        if diff.size and diff.max() > ERR_TOL:
            problems.append(f"{name}: disagrees with the achieved and target poses by up to {diff.max():.3g} "
                            f"(expected {'||p - p*||' if name == 'pos_err' else '2 acos |<q, q*>|, wxyz'})")


def validate_target_episode(ep: Any) -> list[str]:
    """Problems with a :class:`~trajbooster.core.types.TargetEpisode`, one string each.

    Checks: strictly increasing timestamps starting at 0 and consistent with ``fps``; ``state``
    ``(T, state_layout.dim)`` and ``action`` ``(T, action_layout.dim)`` float32 and finite; pose arrays
    ``(T, 2, 3)`` / ``(T, 2, 4)`` with unit quaternions; errors ``(T, 2)`` non-negative and equal to the
    documented functions of the poses; ``valid`` ``(T,)`` bool; a reason whenever a frame is invalid;
    ``extras`` with ``T`` rows. Pose and error values are required to be finite on valid frames only.

    Args:
        ep: The episode.

    Returns:
        The problems; empty when the episode is valid.
    """
    if not isinstance(ep, TargetEpisode):
        return [f"(episode): expected a TargetEpisode, got {type(ep).__name__}"]
    problems = _identity_problems(ep)
    ts = _timestamps(problems, ep.timestamps, ep.fps)
    n = None if ts is None else ts.shape[0]
    for name in ("state_layout", "action_layout"):
        if not isinstance(getattr(ep, name), Layout):
            problems.append(f"{name}: expected a Layout, got {type(getattr(ep, name)).__name__}")
    if isinstance(ep.state_layout, Layout):
        _array(problems, "state", ep.state, (n, ep.state_layout.dim), dtype=np.float32)
    if isinstance(ep.action_layout, Layout):
        _array(problems, "action", ep.action, (n, ep.action_layout.dim), dtype=np.float32)
    valid = _array(problems, "valid", ep.valid, (n,), dtype_kind="b")
    if valid is not None and not valid.all() and not (isinstance(ep.reason, str) and ep.reason):
        problems.append(f"reason: {int((~valid).sum())} frames are invalid but no reason is given")
    rows = valid if valid is not None else None
    shapes = {"ee_target_pos": (n, 2, 3), "ee_target_quat": (n, 2, 4), "ee_pos": (n, 2, 3),
              "ee_quat": (n, 2, 4), "pos_err": (n, 2), "rot_err": (n, 2)}
    arrays = {}
    for name, shape in shapes.items():
        arr = _array(problems, name, getattr(ep, name), shape, finite=False)
        if arr is not None and rows is not None and not np.all(np.isfinite(arr[rows])):
            problems.append(f"{name}: non-finite values on valid frames")
            arr = None
        arrays[name] = arr
    _quats(problems, "ee_target_quat", arrays["ee_target_quat"], rows)
    _quats(problems, "ee_quat", arrays["ee_quat"], rows)
    for name in ("pos_err", "rot_err"):
        arr = arrays[name]
        if arr is not None and rows is not None and arr[rows].size and arr[rows].min() < 0:
            problems.append(f"{name}: negative error {arr[rows].min():.3g}")
    if rows is not None and all(a is not None for a in arrays.values()) and not problems:
        _errors_consistent(problems, ep, rows)
    _cameras(problems, ep.cameras)
    if not isinstance(ep.extras, Mapping):
        problems.append(f"extras: expected a mapping, got {type(ep.extras).__name__}")
    else:
        for key, val in ep.extras.items():
            if not isinstance(val, np.ndarray) or val.ndim < 1 or (n is not None and val.shape[0] != n):
                problems.append(f"extras[{key!r}]: expected an array with {n} rows, got "
                                f"{getattr(val, 'shape', type(val).__name__)}")
    return problems
