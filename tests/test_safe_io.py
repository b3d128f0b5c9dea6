"""Bounded, regular-file-only reads of dataset files (issue 23, point 2)."""

from __future__ import annotations

import json
import os
import threading

import pytest

from trajbooster.core.safe_io import (
    UnsafeFileError,
    check_regular_file,
    read_bytes_bounded,
    read_json_bounded,
)


def test_regular_json_is_read(tmp_path):
    f = tmp_path / "a.json"
    f.write_text(json.dumps([{"episode_id": 1}]))
    assert read_json_bounded(f) == [{"episode_id": 1}]
    assert check_regular_file(f) == f.stat().st_size
    link = tmp_path / "link.json"
    link.symlink_to(f.name)              # a symlink to a regular file is fine
    assert read_json_bounded(link) == [{"episode_id": 1}]


def test_device_is_refused_without_reading(tmp_path):
    link = tmp_path / "task.json"
    link.symlink_to("/dev/zero")
    with pytest.raises(UnsafeFileError, match="not a regular file") as err:
        read_json_bounded(link)
    assert err.value.filename == str(link)
    with pytest.raises(UnsafeFileError):
        check_regular_file(link)


def test_fifo_is_refused_without_blocking(tmp_path):
    fifo = tmp_path / "pipe.json"
    os.mkfifo(fifo)
    result = {}

    def read():
        try:
            read_json_bounded(fifo)
        except UnsafeFileError as exc:
            result["error"] = exc

    t = threading.Thread(target=read, daemon=True)
    t.start()
    t.join(5)
    assert not t.is_alive(), "reading a FIFO blocked"
    assert "not a regular file" in str(result["error"])


def test_size_limit_and_folder_and_loop(tmp_path):
    big = tmp_path / "big.json"
    big.write_text("[" + "0," * 100 + "0]")
    with pytest.raises(UnsafeFileError, match="the limit is 50"):
        read_bytes_bounded(big, 50)
    assert len(read_bytes_bounded(big, 1000)) == big.stat().st_size
    with pytest.raises(UnsafeFileError, match="a folder"):
        read_json_bounded(tmp_path)
    loop = tmp_path / "loop.json"
    loop.symlink_to(loop.name)
    with pytest.raises(OSError):
        read_json_bounded(loop)
    missing = tmp_path / "none.json"
    with pytest.raises(FileNotFoundError):
        read_json_bounded(missing)
    bad = tmp_path / "bad.json"
    bad.write_bytes(b"\xff\xfe not json")
    with pytest.raises(ValueError):
        read_json_bounded(bad)
