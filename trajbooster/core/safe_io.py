"""Reading files that come from a dataset: regular files only, bounded in size.

A dataset is untrusted input. A ``task_info.json`` that is a symlink to ``/dev/zero`` would be read
until memory runs out, a FIFO would block the run forever, and a 40 GB file named ``.json`` is not an
index. These helpers refuse such files with an :class:`UnsafeFileError` (an ``OSError``, so callers that
already turn file errors into per-episode errors need no new branch). The standard library has no
bounded reader; this one opens without following into blocking devices and checks the opened file
itself (``fstat``), so a file swapped after the check is not read either.
"""

from __future__ import annotations

import errno
import json
import os
import stat
from pathlib import Path
from typing import Any

DEFAULT_MAX_JSON_BYTES = 64 * 1024 * 1024
"""64 MiB: far above any task index (the largest Agibot-World task_info is a few MB)."""


class UnsafeFileError(OSError):
    """A file that is not a regular file, or larger than allowed."""


def check_regular_file(path: str | Path, max_bytes: int | None = None) -> int:
    """Raise unless ``path`` (symlinks followed) is a regular file of at most ``max_bytes``; return its size.

    Raises:
        FileNotFoundError, PermissionError: as ``os.stat`` raises them.
        UnsafeFileError: a device, FIFO, socket or folder, or a file over ``max_bytes``.
    """
    st = os.stat(path)
    _check(st, path, max_bytes)
    return st.st_size


def _check(st: os.stat_result, path: str | Path, max_bytes: int | None) -> None:
    if not stat.S_ISREG(st.st_mode):
        kind = "a folder" if stat.S_ISDIR(st.st_mode) else "not a regular file (device, FIFO or socket)"
        raise UnsafeFileError(errno.EINVAL, f"refusing to read: {kind}", str(path))
    if max_bytes is not None and st.st_size > max_bytes:
        raise UnsafeFileError(errno.EFBIG, f"refusing to read: {st.st_size} bytes, the limit is {max_bytes}",
                              str(path))


def read_bytes_bounded(path: str | Path, max_bytes: int) -> bytes:
    """The bytes of a regular file of at most ``max_bytes``.

    Raises:
        OSError: missing or unreadable; UnsafeFileError: not regular or too large (also when it grows
            past the limit while being read).
    """
    # O_NONBLOCK: opening a FIFO must not wait for a writer; the fstat below then refuses it.
    fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_CLOEXEC", 0))
    try:
        _check(os.fstat(fd), path, max_bytes)
        with os.fdopen(fd, "rb", closefd=False) as fh:
            data = fh.read(max_bytes + 1)
    finally:
        os.close(fd)
    if len(data) > max_bytes:
        raise UnsafeFileError(errno.EFBIG, f"refusing to read: more than {max_bytes} bytes", str(path))
    return data


def read_json_bounded(path: str | Path, max_bytes: int = DEFAULT_MAX_JSON_BYTES) -> Any:
    """Parse a JSON file read with :func:`read_bytes_bounded`.

    Raises:
        OSError / UnsafeFileError: as above. ValueError: not UTF-8 or not JSON.
    """
    return json.loads(read_bytes_bounded(path, max_bytes).decode("utf-8"))
