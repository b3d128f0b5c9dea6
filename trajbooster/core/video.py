"""Lazily decoded camera streams.

A :class:`VideoStream` is a handle; nothing is decoded until :meth:`VideoStream.read` or
:meth:`VideoStream.iter_frames` is called, so episodes can be listed and retargeted without touching
their videos. Frames are ``(H, W, 3)`` uint8 RGB.
"""

from __future__ import annotations

import contextlib
from abc import ABC, abstractmethod
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any

import numpy as np


class VideoError(RuntimeError):
    """A video could not be opened or decoded. The message names the file."""


class VideoStream(ABC):
    """A lazily decoded sequence of RGB frames."""

    @property
    @abstractmethod
    def uri(self) -> str:
        """Where the frames come from (a file path, or ``memory:<name>``)."""

    @abstractmethod
    def iter_frames(self) -> Iterator[np.ndarray]:
        """Yield ``(H, W, 3)`` uint8 frames in order."""

    def read(self, indices: Sequence[int] | None = None) -> np.ndarray:
        """Decode frames.

        Args:
            indices: Frame indices to return (any order, repeats allowed); all frames when None.

        Returns:
            ``(N, H, W, 3)`` uint8 array.
        """
        if indices is None:
            frames = list(self.iter_frames())
            if not frames:
                raise VideoError(f"{self.uri}: no frames decoded")
            return np.stack(frames)
        # Decode once, front to back, keeping only the requested frames (a whole episode can be GBs).
        wanted = sorted(set(int(i) for i in indices))
        kept: dict[int, np.ndarray] = {}
        pos, n = 0, 0
        for n, frame in enumerate(self.iter_frames(), start=1):
            if pos < len(wanted) and wanted[pos] == n - 1:
                kept[n - 1] = frame
                pos += 1
            if pos == len(wanted):
                break
        bad = [i for i in indices if int(i) not in kept]
        if bad:
            raise VideoError(f"{self.uri}: frame indices {bad[:5]} out of range (video has {n} frames)")
        return np.stack([kept[int(i)] for i in indices])

    def num_frames(self) -> int:
        """Number of frames (decodes headers or the stream)."""
        return sum(1 for _ in self.iter_frames())


class Mp4Video(VideoStream):
    """A video file decoded with PyAV (works without system FFmpeg libraries).

    Args:
        path: The video file, or an object with ``is_file()`` and ``open("rb")`` returning a seekable binary
            reader (e.g. a member of an archive, read in place); ``str(path)`` names it in errors.
    """

    def __init__(self, path: str | Path | Any):
        self.path = Path(path) if isinstance(path, str) else path

    @contextlib.contextmanager
    def _container(self) -> Iterator[Any]:
        import av

        if isinstance(self.path, Path):
            with av.open(str(self.path)) as container:
                yield container
            return
        with self.path.open("rb") as f, av.open(f) as container:  # PyAV leaves a file object open
            yield container

    @property
    def uri(self) -> str:
        return str(self.path)

    def __repr__(self) -> str:
        return f"Mp4Video({str(self.path)!r})"

    def iter_frames(self) -> Iterator[np.ndarray]:
        import av

        if not self.path.is_file():
            raise VideoError(f"{self.path}: video file missing")
        try:
            with self._container() as container:
                stream = container.streams.video[0]
                for frame in container.decode(stream):
                    yield frame.to_ndarray(format="rgb24")
        except av.error.FFmpegError as exc:  # corrupt or truncated file
            raise VideoError(f"{self.path}: cannot decode video ({exc})") from exc

    def num_frames(self) -> int:
        """Frame count from the container header (decodes only when the header has none)."""
        frames, _, _ = self.probe()
        return frames if frames > 0 else super().num_frames()

    def probe(self) -> tuple[int, float, tuple[int, int]]:
        """Return ``(frames, fps, (H, W))`` from the container header without decoding frames.

        Raises:
            VideoError: when the file is missing or not a readable video.
        """
        import av

        if not self.path.is_file():
            raise VideoError(f"{self.path}: video file missing")
        try:
            with self._container() as container:
                if not container.streams.video:
                    raise VideoError(f"{self.path}: no video stream")
                s = container.streams.video[0]
                fps = float(s.average_rate) if s.average_rate else 0.0
                return int(s.frames), fps, (int(s.codec_context.height), int(s.codec_context.width))
        except av.error.FFmpegError as exc:
            raise VideoError(f"{self.path}: cannot open video ({exc})") from exc


class ArrayVideo(VideoStream):
    """Frames held in memory (synthetic fixtures, rendered simulation).

    Args:
        frames: ``(N, H, W, 3)`` uint8.
        name: Used in :attr:`uri` for messages.
    """

    def __init__(self, frames: np.ndarray, name: str = "array"):
        if frames.ndim != 4 or frames.shape[-1] != 3 or frames.dtype != np.uint8:
            raise ValueError(f"ArrayVideo needs (N, H, W, 3) uint8 frames, got {frames.shape} {frames.dtype}")
        self.frames = frames
        self.name = name

    @property
    def uri(self) -> str:
        return f"memory:{self.name}"

    def iter_frames(self) -> Iterator[np.ndarray]:
        yield from self.frames

    def read(self, indices: Sequence[int] | None = None) -> np.ndarray:
        if indices is None:
            return self.frames
        return self.frames[np.asarray(indices, dtype=np.int64)]

    def num_frames(self) -> int:
        return int(self.frames.shape[0])


def write_mp4(path: str | Path, frames: np.ndarray | Sequence[np.ndarray], fps: float, crf: int = 23) -> Path:
    """Encode RGB frames to an H.264 mp4 with PyAV.

    Args:
        path: Output file; parent folders are created.
        frames: ``(N, H, W, 3)`` uint8 frames (H and W even).
        fps: Frame rate in Hz.
        crf: H.264 quality (lower is better).

    Returns:
        The path written.
    """
    import fractions

    import av

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    frames = list(frames)
    if not frames:
        raise ValueError(f"{path}: no frames to write")
    h, w = frames[0].shape[:2]
    with av.open(str(path), mode="w") as container:
        stream = container.add_stream("libx264", rate=fractions.Fraction(fps).limit_denominator(1000))
        stream.width, stream.height = w, h
        stream.pix_fmt = "yuv420p"
        stream.options = {"crf": str(crf), "preset": "veryfast"}
        for f in frames:
            for packet in stream.encode(av.VideoFrame.from_ndarray(np.ascontiguousarray(f), format="rgb24")):
                container.mux(packet)
        for packet in stream.encode():
            container.mux(packet)
    return path
