"""Progress reporting without printing from library code.

Library code opens tasks with :func:`task` and advances them; what the user sees depends on the
reporter installed by the caller: the CLI installs rich bars on a terminal and a :class:`LineReporter`
otherwise (CI, ``nohup``, output redirected to a file). Without a reporter, progress goes to the
``trajbooster.progress`` logger at DEBUG level. A task without a total is a stage (fitting, aggregating).

Example::

    with progress.task("retargeting", total=len(ids)) as t:
        for ...:
            t.advance()
"""

from __future__ import annotations

import contextlib
import contextvars
import logging
import os
import sys
import threading
import time
import warnings
from collections.abc import Callable, Iterator
from typing import IO, Protocol

log = logging.getLogger("trajbooster.progress")


class TaskHandle(Protocol):
    """A running task."""

    def advance(self, n: float = 1, **fields: object) -> None:
        """Advance by ``n`` units; ``fields`` are shown beside the bar (e.g. ``loss=0.1``)."""


class Reporter(Protocol):
    """Something that shows tasks to a person."""

    def start(self, description: str, total: float | None) -> TaskHandle: ...

    def stop(self, handle: TaskHandle) -> None: ...


class _LogHandle:
    def __init__(self, description: str, total: float | None):
        self.description, self.total, self.done = description, total, 0.0

    def advance(self, n: float = 1, **fields: object) -> None:
        self.done += n
        log.debug("%s: %s/%s %s", self.description, self.done, self.total, fields or "")


class LogReporter:
    """Default reporter: DEBUG log lines."""

    def start(self, description: str, total: float | None) -> TaskHandle:
        return _LogHandle(description, total)

    def stop(self, handle: TaskHandle) -> None:
        pass


EVERY_ENV = "TRAJBOOSTER_PROGRESS_SECONDS"
"""Environment variable: seconds between progress lines when output is not a terminal (default 10)."""


def _num(x: float) -> str:
    return str(int(x)) if float(x).is_integer() else f"{x:.4g}"


def _duration(seconds: float) -> str:
    if seconds == float("inf"):
        return "unknown"
    seconds = int(round(seconds))
    h, rest = divmod(seconds, 3600)
    m, s = divmod(rest, 60)
    return f"{h}h{m:02d}m{s:02d}s" if h else f"{m}m{s:02d}s" if m else f"{s}s"


class _LineHandle:
    def __init__(self, owner: LineReporter, description: str, total: float | None):
        self.owner, self.description, self.total = owner, description, total
        self.done = 0.0
        self.fields: dict[str, object] = {}
        self.started = self.last_line = owner.clock()

    def advance(self, n: float = 1, **fields: object) -> None:
        with self.owner.lock:
            self.done += n
            self.fields.update(fields)
            due = self.owner.clock() - self.last_line >= self.owner.every
        if due:
            self.owner.emit(self)

    def status(self, now: float) -> str:
        elapsed = now - self.started
        info = " ".join(f"{k}={v:.4g}" if isinstance(v, float) else f"{k}={v}" for k, v in self.fields.items())
        if self.total is None:
            text = f"{self.description}: running for {_duration(elapsed)}"
        else:
            pct = f" ({100 * self.done / self.total:.0f}%)" if self.total else ""
            rate = self.done / elapsed if elapsed > 0 else 0.0
            text = f"{self.description}: {_num(self.done)}/{_num(self.total)}{pct}"
            if self.done:
                eta = (self.total - self.done) / rate if rate > 0 else float("inf")
                text += f", {rate:.3g}/s, ETA {_duration(eta)}"
        return f"{text} {info}".rstrip()


class LineReporter:
    """Plain one-line progress for output that is not a terminal.

    A line when a task starts, one at least every ``every`` seconds while it runs (from a timer thread, so
    a task that does not advance for a while still reports), and one when it ends. Each line reads
    ``[elapsed] stage: n/N (pct), rate/s, ETA`` and is flushed at once. Use as a context manager (the timer
    thread stops on exit).

    Args:
        stream: Where lines go (default: ``sys.stderr`` at the time of each line).
        every: Seconds between lines of a running task; default from ``TRAJBOOSTER_PROGRESS_SECONDS``, else
            10 (well inside the 30 s a log watcher should wait).
        clock: Monotonic clock in seconds (tests).
        timer: Run the timer thread; without it lines come only from ``advance`` (tests with a fake clock).
    """

    def __init__(self, stream: IO[str] | None = None, every: float | None = None,
                 clock: Callable[[], float] = time.monotonic, timer: bool = True):
        if every is None:
            every = float(os.environ.get(EVERY_ENV, "") or 10.0)
        if every <= 0:
            raise ValueError(f"{EVERY_ENV} must be positive, got {every}")
        self.stream, self.every, self.clock = stream, every, clock
        self.lock = threading.Lock()
        self.open: list[_LineHandle] = []
        self.t0 = clock()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._timer = timer

    def write(self, text: str) -> None:
        """One line, prefixed with the time since the reporter started."""
        stream = self.stream or sys.stderr
        stream.write(f"[{_duration(self.clock() - self.t0):>8}] {text}\n")
        stream.flush()

    def emit(self, handle: _LineHandle) -> None:
        with self.lock:
            now = self.clock()
            handle.last_line = now
            line = handle.status(now)
        self.write(line)

    def start(self, description: str, total: float | None) -> TaskHandle:
        handle = _LineHandle(self, description, total)
        with self.lock:
            self.open.append(handle)
            if self._thread is None and self._timer:
                self._thread = threading.Thread(target=self._tick, name="trajbooster-progress", daemon=True)
                self._thread.start()
        self.write(f"{description}: started" + (f" (0/{_num(total)})" if total is not None else ""))
        return handle

    def stop(self, handle: TaskHandle) -> None:
        with self.lock:
            if handle in self.open:
                self.open.remove(handle)
            elapsed = self.clock() - handle.started
        count = f"{_num(handle.done)}/{_num(handle.total)} " if handle.total is not None else ""
        self.write(f"{handle.description}: finished {count}in {_duration(elapsed)}")

    def _tick(self) -> None:
        while not self._stop.wait(min(1.0, self.every / 4)):
            with self.lock:
                now = self.clock()
                due = [h for h in self.open if now - h.last_line >= self.every]
            for h in due:
                self.emit(h)

    def close(self) -> None:
        """Stop the timer thread."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=2)

    def __enter__(self) -> LineReporter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


TORCHVISION_VIDEO_WARNING = "The video decoding and encoding capabilities of torchvision"
"""Start of torchvision's deprecation warning, raised on every video read or write through it."""
THIRD_PARTY_BAR_ENV = ("TQDM_DISABLE",)
"""Variables that switch off third-party bars: tqdm's default ``disable``, which also covers the bars of
``datasets`` and the hub (both tqdm). Not ``HF_DATASETS_DISABLE_PROGRESS_BARS``: LeRobot re-enables
``datasets``' bars after each use, and with that variable set every re-enable prints a warning."""


def quiet_third_party() -> None:
    """Switch off third-party progress bars (ours report the same work) and show torchvision's video
    deprecation warning once per process.

    Call before LeRobot, ``datasets`` or tqdm are imported: tqdm reads ``TQDM_DISABLE`` when it is imported.
    A variable already set is left alone, so ``TQDM_DISABLE=0`` brings the bars back. The warning is held
    back by wrapping ``warnings.showwarning``, not by a ``"once"`` filter: every ``catch_warnings`` block
    (LeRobot and torch use them) bumps the filters' version, which clears the "already shown" registries,
    ``once`` included, so a filter lets it through again after each.
    """
    for var in THIRD_PARTY_BAR_ENV:
        os.environ.setdefault(var, "1")
    if getattr(warnings.showwarning, "_trajbooster_once", False):
        return
    previous = warnings.showwarning
    shown: set[str] = set()

    def showwarning(message, category, filename, lineno, file=None, line=None):  # noqa: ANN001
        text = str(message)
        if text.startswith(TORCHVISION_VIDEO_WARNING):
            if text in shown:
                return
            shown.add(text)
        previous(message, category, filename, lineno, file, line)

    showwarning._trajbooster_once = True  # type: ignore[attr-defined]
    warnings.showwarning = showwarning


_DEFAULT = LogReporter()
_current: contextvars.ContextVar[Reporter | None] = contextvars.ContextVar("trajbooster_reporter", default=None)


@contextlib.contextmanager
def use_reporter(reporter: Reporter) -> Iterator[Reporter]:
    """Install ``reporter`` for the duration of the block."""
    token = _current.set(reporter)
    try:
        yield reporter
    finally:
        _current.reset(token)


@contextlib.contextmanager
def task(description: str, total: float | None = None) -> Iterator[TaskHandle]:
    """Open a progress task on the current reporter."""
    reporter = _current.get() or _DEFAULT
    handle = reporter.start(description, total)
    try:
        yield handle
    finally:
        reporter.stop(handle)
