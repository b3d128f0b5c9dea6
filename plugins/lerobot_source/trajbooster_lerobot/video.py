"""A camera of one episode inside a LeRobot v3 video file (many episodes share one mp4)."""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from pathlib import Path

import numpy as np

from trajbooster.core.video import VideoError, VideoStream

CHUNK = 32
"""Frames decoded per call of LeRobot's decoder while iterating (bounds memory on long episodes)."""


class LeRobotVideo(VideoStream):
    """Frames ``from_timestamp + i / fps`` (``i < num_frames``) of a LeRobot video file, decoded lazily with
    LeRobot's own decoder (``lerobot.datasets.video_utils.decode_video_frames``, PyAV backend).

    Args:
        path: The mp4 file.
        from_timestamp: The episode's first frame time in the file, s (``videos/<key>/from_timestamp``).
        num_frames: Frames of the episode.
        fps: Dataset frame rate, Hz.
        tolerance_s: Largest gap allowed between a requested time and the decoded frame's, s.
    """

    def __init__(self, path: Path, from_timestamp: float, num_frames: int, fps: float, tolerance_s: float = 1e-4,
                 backend: str = "pyav"):
        self.path = Path(path)
        self.from_timestamp = float(from_timestamp)
        self.frames = int(num_frames)
        self.fps = float(fps)
        self.tolerance_s = tolerance_s
        self.backend = backend

    @property
    def uri(self) -> str:
        return f"{self.path}@{self.from_timestamp:.3f}s"

    def __repr__(self) -> str:
        return f"LeRobotVideo({str(self.path)!r}, from={self.from_timestamp}, frames={self.frames})"

    def num_frames(self) -> int:
        return self.frames

    def _decode(self, indices: Sequence[int]) -> np.ndarray:
        from lerobot.datasets.video_utils import decode_video_frames

        if not self.path.is_file():
            raise VideoError(f"{self.path}: video file missing")
        ts = [self.from_timestamp + i / self.fps for i in indices]
        try:
            frames = decode_video_frames(self.path, ts, self.tolerance_s, self.backend)
        except Exception as exc:  # PyAV / tolerance errors: the file is unreadable or shorter than its index
            raise VideoError(f"{self.path}: cannot decode frames at {ts[0]:.3f}-{ts[-1]:.3f} s ({exc})") from exc
        # float32 (N, C, H, W) in [0, 1] from uint8 pixels: * 255 and rounding restores them exactly.
        return (frames.numpy().transpose(0, 2, 3, 1) * 255.0).round().astype(np.uint8)

    def iter_frames(self) -> Iterator[np.ndarray]:
        for start in range(0, self.frames, CHUNK):
            yield from self._decode(range(start, min(start + CHUNK, self.frames)))

    def read(self, indices: Sequence[int] | None = None) -> np.ndarray:
        if indices is None:
            return np.stack(list(self.iter_frames()))
        bad = [int(i) for i in indices if not 0 <= int(i) < self.frames]
        if bad:
            raise VideoError(f"{self.uri}: frame indices {bad[:5]} out of range (episode has {self.frames} frames)")
        wanted = sorted(set(int(i) for i in indices))
        got = {}
        for start in range(0, len(wanted), CHUNK):
            part = wanted[start:start + CHUNK]
            got.update(zip(part, self._decode(part), strict=True))
        return np.stack([got[int(i)] for i in indices])
