"""Reading and checking one ``proprio_stats.h5`` file.

Every problem becomes an :class:`~trajbooster.core.errors.EpisodeError` that names the file, the
episode and the HDF5 key. Quaternions are converted here, at the IO boundary, from the file's order
(``xyzw`` on the real robot, ``wxyz`` in the simulated variant) to the framework's ``wxyz``.

Real AgiBot-World files store many datasets with shape ``(0,)`` (``state/robot/*``, ``action/*/force``,
``effort``, ``velocity``, ...): a size-0 dataset means "not recorded" and is treated as absent, never as a
shape error. ``/action/<group>/index`` lists the frames at which a command was sent and is usually shorter
than the state (it may be empty); the action arrays themselves have one row per frame, or one per index
entry.
"""

from __future__ import annotations

import contextlib
from dataclasses import dataclass
from pathlib import Path

import h5py
import numpy as np

from trajbooster.core.errors import EpisodeError
from trajbooster.core.rotations import xyzw_to_wxyz
from trajbooster.core.safe_io import check_regular_file
from trajbooster_agibot.storage import FileRef, open_h5

TIMESTAMP = "/timestamp"
END_POS = "/state/end/position"
END_QUAT = "/state/end/orientation"
EFFECTOR = "/state/effector/position"
META_KEYS = {
    "joint_position": ("/state/joint/position", None),
    "head_position": ("/state/head/position", None),
    "waist_position": ("/state/waist/position", None),
    "base_position": ("/state/robot/position", (3,)),
    "base_orientation": ("/state/robot/orientation", (4,)),
}
"""Optional per-frame state arrays kept as metadata: name -> (key, trailing shape or None for any)."""
MAX_FILE_BYTES = 4 * 1024**3
MAX_DATASET_BYTES = 1024**3
"""Size limits (bytes) of a proprio file and of one dataset in it: real files are a few MB, so a header that
claims more is corrupt and must not make the reader allocate it."""


@dataclass(frozen=True)
class Proprio:
    """Checked contents of one proprio file.

    Attributes:
        timestamps_ns: ``(N,)`` int64 raw timestamps, ns, strictly increasing.
        flange_pos: ``(N, 2, 3)`` flange positions in the Agibot base frame, m.
        flange_quat: ``(N, 2, 4)`` unit flange orientations, wxyz.
        effector: ``(N, 2)`` gripper opening in mm, or ``(N, 2 * J)`` dexterous joint angles in rad.
        meta: Optional state arrays (waist, head, base pose wxyz, arm joints) with ``N`` rows.
        action_index: ``/action/<group>/index`` arrays found, by group (possibly empty).
        action_effector: ``(N, W)`` ``/action/effector/position`` when it has one row per frame (gripper:
            commanded closure 0 open .. 1 closed), else None (absent, empty, or unusable: see ``warnings``).
        empty: Keys stored with size 0 ("not recorded"), treated as absent.
        warnings: What was accepted with doubt (inconsistent action arrays, with ``check_actions: warn``).
    """

    timestamps_ns: np.ndarray
    flange_pos: np.ndarray
    flange_quat: np.ndarray
    effector: np.ndarray
    meta: dict[str, np.ndarray]
    action_index: dict[str, np.ndarray]
    action_effector: np.ndarray | None = None
    empty: tuple[str, ...] = ()
    warnings: tuple[str, ...] = ()


class _Reader:
    def __init__(self, f: h5py.File, path: FileRef, episode: str):
        self.f, self.path, self.episode = f, path, episode
        self.empty: list[str] = []

    def error(self, message: str, key: str) -> EpisodeError:
        return EpisodeError(message, episode=self.episode, file=str(self.path), field=key)

    def dataset(self, key: str, required: bool = True) -> h5py.Dataset | None:
        try:
            obj = self.f.get(key)
        except (OSError, RuntimeError, KeyError) as exc:
            raise self.error(f"cannot read HDF5 object ({exc})", key) from None
        if obj is None:
            if required:
                raise self.error("missing key", key)
            return None
        if not isinstance(obj, h5py.Dataset):
            raise self.error(f"expected a dataset, found {type(obj).__name__}", key)
        return obj

    def array(self, key: str, shape: tuple[int | None, ...], required: bool = True) -> np.ndarray | None:
        ds = self.dataset(key, required)
        if ds is None:
            return None
        if ds.size == 0:  # real files store "not recorded" as shape (0,)
            self.empty.append(key)
            if required:
                raise self.error(f"empty dataset (shape {list(ds.shape)}): not recorded in this episode", key)
            return None
        if len(ds.shape) != len(shape) or any(s is not None and s != d for s, d in zip(shape, ds.shape, strict=True)):
            want = "[" + ", ".join("N" if s is None else str(s) for s in shape) + "]"
            raise self.error(f"wrong shape {list(ds.shape)}, expected {want}", key)
        if ds.dtype.kind not in "iuf":
            raise self.error(f"non-numeric dtype {ds.dtype}", key)
        if ds.size * ds.dtype.itemsize > MAX_DATASET_BYTES:
            raise self.error(f"{ds.size * ds.dtype.itemsize} bytes, above the {MAX_DATASET_BYTES} byte limit", key)
        try:
            data = ds[()]
        except (OSError, RuntimeError) as exc:  # truncated or corrupt storage
            raise self.error(f"cannot read data ({exc})", key) from None
        if data.dtype.kind == "f":
            bad = ~np.isfinite(data)
            if bad.any():
                frame = int(np.argwhere(bad)[0][0])
                raise self.error(f"{int(bad.sum())} non-finite values (NaN/inf), first at frame {frame}", key)
        return data

    def rows(self, key: str, data: np.ndarray, n: int) -> None:
        if data.shape[0] != n:
            raise self.error(f"has {data.shape[0]} rows but {TIMESTAMP} has {n}", key)


def _check_timestamps(r: _Reader, ts: np.ndarray, fps: float, tol: float, max_gap_s: float) -> None:
    if ts.shape[0] < 2:
        raise r.error(f"needs at least 2 frames, got {ts.shape[0]}", TIMESTAMP)
    dt = np.diff(ts.astype(np.int64))
    if (dt <= 0).any():
        i = int(np.argmax(dt <= 0))
        raise r.error(f"timestamps not strictly increasing at frame {i + 1} ({ts[i]} -> {ts[i + 1]} ns)", TIMESTAMP)
    measured = 1e9 / float(np.median(dt))
    if abs(measured - fps) > tol * fps:
        raise r.error(f"frame rate {measured:.2f} Hz, expected {fps:g} Hz (+-{100 * tol:g} %)", TIMESTAMP)
    gap = float(dt.max()) * 1e-9
    if gap > max_gap_s:
        raise r.error(f"gap of {gap:.3f} s at frame {int(np.argmax(dt)) + 1} exceeds {max_gap_s:g} s", TIMESTAMP)


def _quats(r: _Reader, q: np.ndarray, key: str, order: str, tol: float) -> np.ndarray:
    q = q.astype(np.float64)
    norm = np.linalg.norm(q, axis=-1)
    bad = np.abs(norm - 1.0) > tol
    if bad.any():
        frame, hand = (int(v) for v in np.argwhere(bad)[0][:2])
        raise r.error(f"non-unit quaternion at frame {frame}, hand {hand} (norm {norm[frame, hand]:.4f}; "
                      f"tolerance {tol:g})", key)
    q = q / norm[..., None]
    return xyzw_to_wxyz(q) if order == "xyzw" else q


def _read_actions(r: _Reader, n: int, mode: str) -> tuple[dict[str, np.ndarray], np.ndarray | None, list[str]]:
    """Index arrays, the dense effector action and the warnings of ``/action``.

    An array is consistent when it is empty (not recorded), has ``n`` rows, or one row per entry of its
    group's index. Anything else is an error (``mode="error"``), a warning (``"warn"``) or ignored
    (``"off"``); the array is not used in the last two cases.
    """
    group = r.f.get("/action")
    indices: dict[str, np.ndarray] = {}
    effector, warnings = None, []
    if not isinstance(group, h5py.Group):
        return indices, effector, warnings

    def problem(message: str, key: str) -> None:
        if mode == "error":
            raise r.error(message, key)
        if mode == "warn":
            warnings.append(f"{key}: {message}; not used")

    for gname in sorted(group.keys()):
        g = group[gname]
        if not isinstance(g, h5py.Group):
            continue
        index = None
        key = f"/action/{gname}/index"
        if "index" in g:
            try:
                index = r.array(key, (None,), required=False)
            except EpisodeError as exc:
                problem(exc.message, key)
            index = np.zeros(0, np.int64) if index is None else index
            if index.size and ((np.diff(index) <= 0).any() or index.min() < 0 or index.max() >= n):
                problem(f"must be increasing frame numbers in [0, {n})", key)
                index = None
            if index is not None:
                indices[gname] = index.astype(np.int64)
        for name in sorted(k for k in g.keys() if k != "index"):
            key = f"/action/{gname}/{name}"
            ds = r.dataset(key)
            if ds.size == 0:
                r.empty.append(key)
                continue
            m = ds.shape[0] if ds.shape else 0
            if m == n or (index is not None and index.size and m == index.shape[0]):
                if gname == "effector" and name == "position" and m == n:
                    try:
                        effector = r.array(key, (None, None))
                    except EpisodeError as exc:
                        problem(exc.message, key)
                continue
            have = f"/action/{gname}/index has {index.shape[0]}" if index is not None else \
                f"there is no usable /action/{gname}/index"
            problem(f"action array has {m} rows but the state has {n} and {have}", key)
    return indices, effector, warnings


def read_proprio(path: FileRef, episode: str, *, fps: float, fps_tolerance: float, max_gap_s: float,
                 quaternion_order: str, quat_norm_tolerance: float, check_actions: str) -> Proprio:
    """Read and check one ``proprio_stats.h5``.

    Args:
        path: The file (on disk or inside a ``.tar``).
        episode: Episode id used in error messages.
        fps: Expected frame rate in Hz; ``fps_tolerance`` is relative.
        max_gap_s: Largest allowed timestamp gap, s.
        quaternion_order: ``"xyzw"`` or ``"wxyz"``, the order stored in the file.
        quat_norm_tolerance: Allowed deviation of quaternion norms from 1.
        check_actions: ``"error"``, ``"warn"`` or ``"off"``: what an ``/action/*`` array whose length is
            neither the state's nor its index's does (see :class:`~trajbooster_agibot.config.AgibotSourceConfig`).

    Raises:
        EpisodeError: naming ``path``, ``episode`` and the offending key.
    """
    try:
        if isinstance(path, Path):
            check_regular_file(path, MAX_FILE_BYTES)
        elif path.size > MAX_FILE_BYTES or not path.is_file():
            raise OSError(f"{path}: archive missing or member larger than {MAX_FILE_BYTES} bytes")
    except FileNotFoundError:
        raise EpisodeError("proprio file missing", episode=episode, file=str(path), field="(file)") from None
    except OSError as exc:  # permissions, a device or FIFO, a file over the limit
        raise EpisodeError(f"cannot read ({exc.strerror or exc})", episode=episode, file=str(path),
                           field="(file)") from None
    with contextlib.ExitStack() as stack:
        try:
            f = stack.enter_context(open_h5(path))
        except OSError as exc:
            raise EpisodeError(f"not a readable HDF5 file, truncated or corrupt ({exc})", episode=episode,
                               file=str(path), field="(file)") from None
        stack.enter_context(np.errstate(over="ignore", invalid="ignore"))
        try:
            return _read(_Reader(f, path, episode), fps, fps_tolerance, max_gap_s, quaternion_order,
                         quat_norm_tolerance, check_actions)
        except (OSError, RuntimeError, KeyError) as exc:  # corrupt HDF5 structure found while walking it
            raise EpisodeError(f"corrupt HDF5 structure ({exc})", episode=episode, file=str(path),
                               field="(file)") from None


def _read(r: _Reader, fps: float, fps_tolerance: float, max_gap_s: float, quaternion_order: str,
          quat_norm_tolerance: float, check_actions: str) -> Proprio:
    ts = r.array(TIMESTAMP, (None,))
    if ts.dtype.kind == "f":
        raise r.error(f"timestamps must be integer nanoseconds, got {ts.dtype}", TIMESTAMP)
    _check_timestamps(r, ts, fps, fps_tolerance, max_gap_s)
    n = ts.shape[0]
    pos = r.array(END_POS, (None, 2, 3))
    r.rows(END_POS, pos, n)
    quat = r.array(END_QUAT, (None, 2, 4))
    r.rows(END_QUAT, quat, n)
    quat = _quats(r, quat, END_QUAT, quaternion_order, quat_norm_tolerance)
    eff = r.array(EFFECTOR, (None, None))
    r.rows(EFFECTOR, eff, n)
    meta = {}
    for name, (key, trailing) in META_KEYS.items():
        shape = (None,) + (trailing if trailing is not None else (None,))
        arr = r.array(key, shape, required=False)
        if arr is not None:
            r.rows(key, arr, n)
            meta[name] = arr.astype(np.float64)
    if "base_orientation" in meta:
        meta["base_orientation"] = _quats(r, meta["base_orientation"][:, None], META_KEYS["base_orientation"][0],
                                          quaternion_order, quat_norm_tolerance)[:, 0]
    try:
        action_index, action_eff, warnings = _read_actions(r, n, check_actions)
    except (OSError, RuntimeError, KeyError) as exc:
        raise r.error(f"corrupt HDF5 structure under /action ({exc})", "/action") from None
    if action_eff is not None and action_eff.shape[1] != eff.shape[1]:
        warnings.append(f"/action/effector/position: width {action_eff.shape[1]} differs from the state's "
                        f"{eff.shape[1]}; not used")
        action_eff = None
    return Proprio(ts.astype(np.int64), pos.astype(np.float64), quat, eff.astype(np.float64), meta, action_index,
                   None if action_eff is None else action_eff.astype(np.float64), tuple(r.empty), tuple(warnings))
