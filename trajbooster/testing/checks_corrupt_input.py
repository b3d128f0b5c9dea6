"""Corrupt-input checks any source plugin runs against its own file format.

The plugin supplies a :class:`CorruptInputFormat`: a writer of good episodes (given the end-effector
positions, it writes the files of a small dataset in the plugin's own format), a factory of its source
over such a folder, and where an episode's files are. The kit then derives the bad cases from good
episodes and checks that each bad episode, and only it, fails with an
:class:`~trajbooster.core.errors.EpisodeError` while its neighbours still load unchanged:

* a NaN position, and one position at 1e6 m (the error names the frame),
* an episode file truncated to half its size,
* an episode folder the reader may not enter (mode 000; run as an unprivileged user when the tests run
  as root, since root ignores modes),
* an episode file replaced by a symlink loop or by a symlink to ``/dev/zero``, and a folder symlink loop
  in the dataset root (listing must terminate).

Usage in a plugin's tests::

    from trajbooster.testing import CorruptInputFormat, corrupt_input_checks

    FORMAT = CorruptInputFormat(write=write_my_dataset, make_source=lambda root: MySource(MyConfig(root=root)),
                                episode_files=my_episode_files)

    @pytest.mark.parametrize("check", corrupt_input_checks(), ids=lambda c: c.__name__)
    def test_corrupt_input(check, tmp_path):
        check(FORMAT, tmp_path)
"""

from __future__ import annotations

import contextlib
import os
import shutil
import tempfile
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from trajbooster.core.errors import EpisodeError
from trajbooster.testing.base import ensure, fail

OUTLIER_M = 1e6
"""The position of the injected wild frame, m."""
NOBODY = 65534


@dataclass(frozen=True)
class CorruptInputFormat:
    """What a source plugin gives the corrupt-input checks.

    Attributes:
        write: ``write(root, positions) -> episode ids``: write a dataset under ``root`` holding one good
            episode per ``(T, 2, 3)`` array of end-effector positions (m, the source's own frame), every
            other field valid; return the ids the source will list them under, in the same order.
        make_source: ``make_source(root) -> SourceDataset`` reading such a folder.
        episode_files: ``episode_files(root, episode_id) -> paths``: the episode's data files, the one
            holding the positions first.
        num_frames: Frames per written episode.
        fps: Frame rate the writer uses, Hz (the base track moves at a plausible speed at this rate).
    """

    write: Callable[[Path, Sequence[np.ndarray]], Sequence[str]]
    make_source: Callable[[Path], object]
    episode_files: Callable[[Path, str], Sequence[Path]]
    num_frames: int = 60
    fps: float = 30.0


def base_positions(fmt: CorruptInputFormat, count: int = 3) -> list[np.ndarray]:
    """Smooth, plausible ``(T, 2, 3)`` tracks: hands 0.3-0.5 m ahead, 0.2 m to each side, 0.8-1.0 m up,
    moving at under 0.3 m/s."""
    t = np.arange(fmt.num_frames) / fmt.fps
    out = []
    for k in range(count):
        pos = np.empty((fmt.num_frames, 2, 3))
        for h, side in enumerate((1.0, -1.0)):
            pos[:, h, 0] = 0.4 + 0.05 * np.sin(0.8 * t + k + h)
            pos[:, h, 1] = side * 0.2 + 0.02 * np.cos(0.6 * t + k)
            pos[:, h, 2] = 0.9 + 0.05 * np.sin(0.5 * t + 2 * k + h)
        out.append(pos)
    return out


def _is_root() -> bool:
    return hasattr(os, "geteuid") and os.geteuid() == 0


@contextlib.contextmanager
def unprivileged() -> Iterator[None]:
    """Run the block as user ``nobody`` when the process is root (root ignores file modes); otherwise as is."""
    if not _is_root():
        yield
        return
    os.setegid(NOBODY)
    os.seteuid(NOBODY)
    try:
        yield
    finally:
        os.seteuid(0)
        os.setegid(0)


@contextlib.contextmanager
def _dataset(fmt: CorruptInputFormat, parent: Path) -> Iterator[tuple[Path, list[str], list[np.ndarray]]]:
    """A fresh dataset of three good episodes in a folder any user may enter (for :func:`unprivileged`)."""
    # Under root the folder must be reachable by `nobody`, which pytest's private tmp folders are not.
    base = Path(tempfile.mkdtemp(prefix="trajbooster-corrupt-", dir=None if _is_root() else parent))
    os.chmod(base, 0o755)
    root = base / "data"
    pos = base_positions(fmt)
    ids = list(fmt.write(root, pos))
    ensure(len(ids) == len(pos), f"the writer returned {len(ids)} ids for {len(pos)} episodes")
    for dirpath, dirs, files in os.walk(root):
        for name in dirs + files:
            os.chmod(Path(dirpath) / name, 0o755 if name in dirs else 0o644)
    os.chmod(root, 0o755)
    try:
        yield root, ids, pos
    finally:
        for dirpath, dirs, _ in os.walk(base):
            for name in dirs:
                with contextlib.suppress(OSError):
                    os.chmod(Path(dirpath) / name, 0o755)
        shutil.rmtree(base, ignore_errors=True)


def _clean_loads(fmt: CorruptInputFormat, root: Path, ids: Sequence[str]) -> dict[str, np.ndarray]:
    source = fmt.make_source(root)
    listed = list(source.episode_ids())
    ensure(listed == list(ids), f"the source lists {listed}, the writer wrote {list(ids)}")
    out = {}
    for eid in ids:
        try:
            out[eid] = np.asarray(source.load(eid).ee_pos, float)
        except EpisodeError as exc:
            fail(f"a good episode written by the plugin's writer does not load: {exc}")
    return out


def _expect_only(fmt: CorruptInputFormat, root: Path, ids: Sequence[str], bad: str, clean: dict[str, np.ndarray],
                 case: str, must_name: str | None = None) -> None:
    """``bad`` fails with an EpisodeError (naming ``must_name``); every other episode loads as before."""
    try:
        source = fmt.make_source(root)
        listed = list(source.episode_ids())
    except Exception as exc:
        fail(f"{case}: listing the episodes raised {type(exc).__name__}: {exc} (one bad episode stopped the dataset)")
    for eid in ids:
        if eid == bad:
            if eid not in listed:
                continue  # leaving an unreadable episode out of the listing is also fine
            try:
                source.load(eid)
            except EpisodeError as exc:
                if must_name is not None:
                    ensure(must_name in str(exc), f"{case}: the error does not name {must_name!r}: {exc}")
                continue
            except Exception as exc:
                fail(f"{case}: load({eid!r}) raised {type(exc).__name__}: {exc}, expected EpisodeError")
            fail(f"{case}: load({eid!r}) returned an episode instead of raising EpisodeError")
        ensure(eid in listed, f"{case}: good episode {eid} is no longer listed")
        try:
            got = np.asarray(source.load(eid).ee_pos, float)
        except Exception as exc:
            fail(f"{case}: good episode {eid} no longer loads ({type(exc).__name__}: {exc})")
        ensure(np.array_equal(got, clean[eid]), f"{case}: good episode {eid} loads different positions")


def _rewrite_positions(fmt: CorruptInputFormat, root: Path, pos: list[np.ndarray], k: int, frame: int,
                       value: float) -> None:
    """Write the dataset again with one value of episode ``k`` replaced (the writer stays the only one who
    knows the format)."""
    changed = [p.copy() for p in pos]
    changed[k][frame, 0, 0] = value
    shutil.rmtree(root)
    fmt.write(root, changed)


def check_corrupt_nan(fmt: CorruptInputFormat, tmp: Path) -> None:
    """A NaN position fails that episode only."""
    with _dataset(fmt, tmp) as (root, ids, pos):
        clean = _clean_loads(fmt, root, ids)
        _rewrite_positions(fmt, root, pos, 1, 17, np.nan)
        _expect_only(fmt, root, ids, ids[1], clean, "NaN position", must_name="17")


def check_corrupt_outlier(fmt: CorruptInputFormat, tmp: Path) -> None:
    """One position at 1e6 m fails that episode only, and the error names the frame."""
    with _dataset(fmt, tmp) as (root, ids, pos):
        clean = _clean_loads(fmt, root, ids)
        _rewrite_positions(fmt, root, pos, 1, 23, OUTLIER_M)
        _expect_only(fmt, root, ids, ids[1], clean, "1e6 m frame", must_name="frame 23")


def check_corrupt_truncated(fmt: CorruptInputFormat, tmp: Path) -> None:
    """An episode file cut to half its size fails that episode only."""
    with _dataset(fmt, tmp) as (root, ids, _):
        clean = _clean_loads(fmt, root, ids)
        f = Path(fmt.episode_files(root, ids[1])[0])
        data = f.read_bytes()
        f.write_bytes(data[: len(data) // 2])
        _expect_only(fmt, root, ids, ids[1], clean, "truncated file")


def check_corrupt_permission(fmt: CorruptInputFormat, tmp: Path) -> None:
    """An episode folder the reader may not enter fails that episode only (listing included)."""
    with _dataset(fmt, tmp) as (root, ids, _):
        clean = _clean_loads(fmt, root, ids)
        folder = Path(fmt.episode_files(root, ids[1])[0]).parent
        os.chmod(folder, 0)
        with unprivileged():
            _expect_only(fmt, root, ids, ids[1], clean, "folder with mode 000")


def check_corrupt_symlink_loop(fmt: CorruptInputFormat, tmp: Path) -> None:
    """An episode file that is a symlink to itself, and a folder loop in the root: listing terminates and
    only that episode fails."""
    with _dataset(fmt, tmp) as (root, ids, _):
        clean = _clean_loads(fmt, root, ids)
        f = Path(fmt.episode_files(root, ids[1])[0])
        f.unlink()
        f.symlink_to(f.name)
        (root / "loop").symlink_to(".", target_is_directory=True)
        _expect_only(fmt, root, ids, ids[1], clean, "symlink loop")


def check_corrupt_device_file(fmt: CorruptInputFormat, tmp: Path) -> None:
    """An episode file that is a symlink to ``/dev/zero`` fails that episode (it is not read forever)."""
    if not Path("/dev/zero").exists():
        return
    with _dataset(fmt, tmp) as (root, ids, _):
        clean = _clean_loads(fmt, root, ids)
        f = Path(fmt.episode_files(root, ids[1])[0])
        f.unlink()
        f.symlink_to("/dev/zero")
        _expect_only(fmt, root, ids, ids[1], clean, "symlink to /dev/zero")


def corrupt_input_checks() -> list[Callable[[CorruptInputFormat, Path], None]]:
    """Every corrupt-input check, each ``check(format, tmp_dir)``."""
    return [check_corrupt_nan, check_corrupt_outlier, check_corrupt_truncated, check_corrupt_permission,
            check_corrupt_symlink_loop, check_corrupt_device_file]


def run_corrupt_input_checks(fmt: CorruptInputFormat, tmp: Path) -> None:
    """Run every check (raises :class:`~trajbooster.testing.base.CheckFailure` at the first failure)."""
    for check in corrupt_input_checks():
        check(fmt, Path(tmp))
