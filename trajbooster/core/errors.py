"""Errors the framework raises and records.

:class:`EpisodeError` is the one bad-input error every component raises for a bad episode. It names
the file, the episode and the field, so the run summary can say exactly what was wrong; the pipeline
skips that episode and goes on.
"""

from __future__ import annotations


class TrajBoosterError(Exception):
    """Base class of the framework's own errors."""


class EpisodeError(TrajBoosterError, ValueError):
    """One episode is unusable.

    Args:
        message: What is wrong, in words.
        episode: Episode id (or None when unknown).
        file: The file involved (or None).
        field: The key, field or dataset path involved (e.g. ``"/state/end/orientation"``).
    """

    def __init__(self, message: str, *, episode: str | None = None, file: str | None = None,
                 field: str | None = None):
        self.message = message
        self.episode = episode
        self.file = str(file) if file is not None else None
        self.field = field
        super().__init__(str(self))

    def __str__(self) -> str:
        parts = []
        if self.episode is not None:
            parts.append(f"episode {self.episode}")
        if self.file is not None:
            parts.append(f"file {self.file}")
        if self.field is not None:
            parts.append(f"field {self.field}")
        where = ", ".join(parts)
        return f"{where}: {self.message}" if where else self.message

    def to_dict(self) -> dict[str, str | None]:
        """JSON form for run records."""
        return {"message": self.message, "episode": self.episode, "file": self.file, "field": self.field}


class ConfigError(TrajBoosterError, ValueError):
    """A run configuration is invalid. ``problems`` lists ``(path, message)`` pairs."""

    def __init__(self, problems: list[tuple[str, str]], source: str | None = None):
        self.problems = problems
        self.source = source
        head = f"invalid configuration{f' {source}' if source else ''}"
        super().__init__(head + ":\n" + "\n".join(f"  {p}: {m}" for p, m in problems))


class CheckpointError(TrajBoosterError, ValueError):
    """A checkpoint or saved training state cannot be read (corrupt, truncated, not this format) or does
    not fit the configured model. The message names the file."""


class RegistryError(TrajBoosterError):
    """A plugin tried to register something invalid (duplicate name, wrong base class, unknown kind)."""
