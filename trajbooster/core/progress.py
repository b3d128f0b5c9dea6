"""Progress reporting without printing from library code.

Library code opens tasks with :func:`task` and advances them; what the user sees depends on the
reporter installed by the caller (the CLI installs a rich one). Without a reporter, progress goes to
the ``trajbooster.progress`` logger at DEBUG level.

Example::

    with progress.task("retargeting", total=len(ids)) as t:
        for ...:
            t.advance()
"""

from __future__ import annotations

import contextlib
import contextvars
import logging
from collections.abc import Iterator
from typing import Protocol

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
