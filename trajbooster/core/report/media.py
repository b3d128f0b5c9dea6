"""Videos for the report: labelled side-by-side clips and poster frames (shown before a video is played)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

POSTER_AT = 0.4
"""Where in a clip its poster frame is taken (fraction of its length): past the start, when things move."""


def label(frames: np.ndarray, text: str) -> np.ndarray:
    """``frames`` ``(T, H, W, 3)`` with ``text`` in white on a dark band across the top (a copy)."""
    from PIL import Image, ImageDraw, ImageFont

    h, w = frames.shape[1:3]
    size = max(10, h // 22)
    font = ImageFont.load_default(size=size)
    band = int(size * 1.6)
    # the band (and text) is drawn once on a transparent overlay, then composited onto every frame
    overlay = Image.new("RGBA", (w, band), (15, 18, 25, 190))
    ImageDraw.Draw(overlay).text((size // 2, (band - size) // 2 - 1), text, fill=(255, 255, 255, 255), font=font)
    alpha = np.asarray(overlay)[..., 3:4].astype(np.float32) / 255.0
    rgb = np.asarray(overlay)[..., :3].astype(np.float32)
    out = frames.copy()
    top = out[:, :band].astype(np.float32)
    out[:, :band] = np.round(top * (1 - alpha) + rgb * alpha).astype(np.uint8)
    return out


def side_by_side(left: np.ndarray, right: np.ndarray, left_label: str, right_label: str) -> np.ndarray:
    """Two labelled clips side by side (the right one resized to the left's height; even width for H.264)."""
    from trajbooster.core.plots import side_by_side as join

    n = min(len(left), len(right))
    frames = join(left[:n], right[:n])
    lw = left.shape[2]
    frames[:, :, :lw] = label(frames[:, :, :lw], left_label)
    frames[:, :, lw:] = label(frames[:, :, lw:], right_label)
    return frames


def write_poster(frames: np.ndarray, path: Path) -> Path:
    """Write the :data:`POSTER_AT` frame of ``frames`` as a PNG."""
    from PIL import Image

    Image.fromarray(frames[int(POSTER_AT * (len(frames) - 1))]).save(path)
    return Path(path)


def poster_from_file(video: Path) -> Path | None:
    """Decode the :data:`POSTER_AT` frame of an mp4 into ``<video stem>_poster.png``; None if it cannot be read."""
    import av
    from PIL import Image

    try:
        with av.open(str(video)) as c:
            stream = c.streams.video[0]
            n = stream.frames or 0
            want = int(POSTER_AT * max(n - 1, 0))
            frame = None
            for i, f in enumerate(c.decode(stream)):
                frame = f
                if i >= want:
                    break
    except (av.error.FFmpegError, IndexError, OSError):
        return None
    if frame is None:
        return None
    path = video.with_name(f"{video.stem}_poster.png")
    Image.fromarray(frame.to_ndarray(format="rgb24")).save(path)
    return path
