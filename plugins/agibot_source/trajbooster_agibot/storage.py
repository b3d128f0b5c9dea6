"""Files of an AgiBot-World root: extracted folders, or the ``.tar`` archives the hub ships, read in place.

A download of a multi-terabyte dataset arrives as ``.tar`` archives (per folder, task or range of
episodes). Nothing must be extracted first: :class:`DatasetFiles` indexes the members of every ``*.tar``
in the root, in a layout folder (``task_info/``, ``proprio_stats/``, ``observations/``, ``parameters/``) or
one task folder below one, and serves them by their logical path in the raw layout. A member's logical
path is its own name when that starts with a layout folder (``proprio_stats/327/648642/proprio_stats.h5``),
else the archive's folder joined with it (``observations/327/648642.tar`` holding
``648642/videos/head_color.mp4``). Extracted files win over archived ones with the same logical path.

Reading a member needs no extraction and no ``tarfile`` object: :class:`TarMember` records the member's
byte range and opens a window on the archive (uncompressed tars store members contiguously), so HDF5 and
PyAV read it as a seekable file, and the reference pickles to worker processes. Compressed archives
(``.tar.gz``) cannot be read at random and are reported, not indexed. Member names that are absolute or
contain ``..`` are ignored, so paths from an archive never leave the root.
"""

from __future__ import annotations

import contextlib
import io
import logging
import os
import tarfile
from dataclasses import dataclass
from pathlib import Path, PurePosixPath
from typing import TYPE_CHECKING, BinaryIO

from trajbooster.core.safe_io import read_bytes_bounded

if TYPE_CHECKING:
    from collections.abc import Iterator

    import h5py

log = logging.getLogger(__name__)
LAYOUT_FOLDERS = ("task_info", "proprio_stats", "observations", "parameters")


class _Window(io.RawIOBase):
    """Read-only, seekable view of ``size`` bytes of a file from ``offset``."""

    def __init__(self, path: Path, offset: int, size: int):
        self._f = open(path, "rb")  # noqa: SIM115 - closed with the window
        self._start, self._size, self._pos = offset, size, 0

    def readable(self) -> bool:
        return True

    def seekable(self) -> bool:
        return True

    def readinto(self, buffer) -> int:
        n = max(0, min(len(buffer), self._size - self._pos))
        if n == 0:
            return 0
        self._f.seek(self._start + self._pos)
        data = self._f.read(n)
        buffer[: len(data)] = data
        self._pos += len(data)
        return len(data)

    def seek(self, offset: int, whence: int = os.SEEK_SET) -> int:
        base = {os.SEEK_SET: 0, os.SEEK_CUR: self._pos, os.SEEK_END: self._size}[whence]
        self._pos = max(0, base + offset)
        return self._pos

    def tell(self) -> int:
        return self._pos

    def close(self) -> None:
        if not self.closed:
            self._f.close()
        super().close()


@dataclass(frozen=True)
class TarMember:
    """One regular file inside an uncompressed ``.tar`` archive, opened in place.

    Attributes:
        archive: The ``.tar`` file.
        name: The member's name inside it.
        offset: Byte offset of the member's data in the archive.
        size: Its size, bytes.
    """

    archive: Path
    name: str
    offset: int
    size: int

    def is_file(self) -> bool:
        """Whether the archive is still there (members are regular files by construction)."""
        return self.archive.is_file()

    def open(self, mode: str = "rb") -> BinaryIO:
        """A buffered, seekable binary reader of the member's bytes."""
        if mode != "rb":
            raise ValueError(f"{self}: archive members are read-only")
        return io.BufferedReader(_Window(self.archive, self.offset, self.size), buffer_size=1 << 20)

    def read_bytes(self) -> bytes:
        """The member's bytes."""
        with self.open() as f:
            return f.read()

    def __str__(self) -> str:
        return f"{self.archive}::{self.name}"


FileRef = Path | TarMember
"""Where one file of the dataset is: a path on disk or a member of an archive."""


def _logical(archive_dir: PurePosixPath, member: str) -> PurePosixPath | None:
    name = PurePosixPath(member[2:] if member.startswith("./") else member)
    if name.is_absolute() or ".." in name.parts or not name.parts:
        return None
    return name if name.parts[0] in LAYOUT_FOLDERS else archive_dir / name


class DatasetFiles:
    """The files of one AgiBot-World root, extracted or archived (see the module docstring).

    Args:
        root: The dataset root.
    """

    def __init__(self, root: Path):
        self.root = Path(root)
        self._members: dict[PurePosixPath, TarMember] | None = None
        self._dirs: dict[PurePosixPath, set[str]] = {}
        self.archive_problems: list[str] = []

    def archives(self) -> list[Path]:
        """``*.tar`` files in the root, a layout folder, or a task folder one level below one."""
        found = []
        for folder in [self.root] + [self.root / p for p in LAYOUT_FOLDERS]:
            if not folder.is_dir():
                continue
            try:
                entries = sorted(folder.iterdir())
            except OSError as exc:
                self.archive_problems.append(f"{folder}: cannot list ({exc})")
                continue
            for entry in entries:
                if entry.suffix == ".tar" and entry.is_file():
                    found.append(entry)
                elif folder != self.root and entry.is_dir():
                    try:
                        found.extend(sorted(p for p in entry.iterdir() if p.suffix == ".tar" and p.is_file()))
                    except OSError as exc:
                        self.archive_problems.append(f"{entry}: cannot list ({exc})")
                elif entry.name.endswith((".tar.gz", ".tgz", ".tar.zst", ".tar.xz")):
                    self.archive_problems.append(f"{entry}: compressed archives cannot be read in place; "
                                                 "decompress it to a .tar or extract it")
        return found

    def _index(self) -> dict[PurePosixPath, TarMember]:
        if self._members is None:
            self._members = {}
            archives = self.archives()
            for archive in archives:
                rel_dir = PurePosixPath(archive.parent.relative_to(self.root).as_posix())
                try:
                    with tarfile.open(archive, "r:") as tf:
                        members = tf.getmembers()
                except (OSError, tarfile.TarError) as exc:
                    self.archive_problems.append(f"{archive}: not a readable uncompressed tar ({exc})")
                    continue
                for m in members:
                    if not m.isfile() or m.issparse():
                        continue
                    rel = _logical(rel_dir, m.name)
                    if rel is not None:
                        self._members.setdefault(rel, TarMember(archive, m.name, m.offset_data, m.size))
                        for i in range(1, len(rel.parts)):
                            self._dirs.setdefault(PurePosixPath(*rel.parts[:i]), set()).add(rel.parts[i])
            if self._members:
                log.info("%s: %d files inside %d archives", self.root, len(self._members), len(archives))
            for problem in self.archive_problems:
                log.warning(problem)
        return self._members

    def file(self, *parts: str) -> FileRef:
        """The file at a logical path: on disk when it exists there, else in an archive, else the (missing)
        path on disk, so that an error names where it was expected."""
        path = self.root.joinpath(*parts)
        try:
            if path.is_file():
                return path
        except OSError:  # e.g. an unreadable folder on the way: reading the path reports it per episode
            return path
        member = self._index().get(PurePosixPath(*parts))
        return member if member is not None else path

    def subdirs(self, *parts: str) -> set[str]:
        """Names of the folders directly below a logical folder, on disk and in archives.

        Raises:
            OSError: the folder exists on disk but cannot be listed.
        """
        names: set[str] = set()
        folder = self.root.joinpath(*parts)
        if folder.is_dir():
            names.update(p.name for p in folder.iterdir() if p.is_dir())
        self._index()
        key = PurePosixPath(*parts)
        for child in self._dirs.get(key, ()):
            if (key / child) in self._dirs:  # a folder, not a file
                names.add(child)
        return names

    def files(self, *parts: str, suffix: str = "") -> dict[str, FileRef]:
        """Entries (not folders) directly in a logical folder whose names end with ``suffix``, by name (disk
        first)."""
        out: dict[str, FileRef] = {}
        self._index()
        key = PurePosixPath(*parts)
        for child in sorted(self._dirs.get(key, ())):
            member = self._members.get(key / child) if self._members else None
            if member is not None and child.endswith(suffix):
                out[child] = member
        folder = self.root.joinpath(*parts)
        if folder.is_dir():
            try:
                # not only regular files: a reader refuses a device or FIFO by name instead of missing it
                out.update({p.name: p for p in sorted(folder.iterdir()) if not p.is_dir() and p.name.endswith(suffix)})
            except OSError as exc:
                log.warning("%s: cannot list (%s)", folder, exc)
        return dict(sorted(out.items()))

    def has_layout(self) -> bool:
        """Whether the root looks like an AgiBot-World root (folders or archives of the layout)."""
        if any((self.root / p).is_dir() for p in ("task_info", "proprio_stats")):
            return True
        return any(rel.parts[0] in ("task_info", "proprio_stats") for rel in self._index())


@contextlib.contextmanager
def open_h5(ref: FileRef) -> Iterator[h5py.File]:
    """An HDF5 file opened read-only, from disk or from an archive member read in place; on exit both the
    HDF5 file and the member's reader are closed (h5py leaves a file object it was given open).

    Raises:
        OSError: not a readable HDF5 file.
    """
    import h5py

    if isinstance(ref, Path):
        with h5py.File(ref, "r") as f:
            yield f
        return
    with ref.open("rb") as raw, h5py.File(raw, "r") as f:
        yield f


def read_bytes(ref: FileRef, max_bytes: int) -> bytes:
    """A whole file, refusing one larger than ``max_bytes`` or not a regular file.

    Raises:
        OSError: unreadable, not a regular file, or too large.
    """
    if isinstance(ref, TarMember):
        if ref.size > max_bytes:
            raise OSError(f"{ref}: {ref.size} bytes, more than the {max_bytes} allowed")
        return ref.read_bytes()
    return read_bytes_bounded(ref, max_bytes)
