"""Persist :class:`TargetEpisode` between pipeline stages (one ``.npz`` per episode, written atomically).

The format is plain numpy arrays plus one JSON string; it loads with ``allow_pickle=False``.
Camera streams are not stored: the exporter re-opens them from the source dataset.
"""

from __future__ import annotations

import json
import os
import zipfile
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from trajbooster.core.errors import EpisodeError
from trajbooster.core.types import Layout, TargetEpisode
from trajbooster.core.video import VideoStream

_ARRAYS = ("timestamps", "state", "action", "ee_target_pos", "ee_target_quat", "ee_pos", "ee_quat",
           "pos_err", "rot_err", "valid")


def save_target_episode(path: Path, ep: TargetEpisode) -> Path:
    """Write ``ep`` to ``path`` (``.npz``) via a temporary file and an atomic rename."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    meta = {
        "episode_id": ep.episode_id, "task_id": ep.task_id, "instruction": ep.instruction, "fps": ep.fps,
        "reason": ep.reason, "state_layout": ep.state_layout.to_dict(),
        "action_layout": ep.action_layout.to_dict(), "extras": sorted(ep.extras),
    }
    arrays = {k: np.asarray(getattr(ep, k)) for k in _ARRAYS}
    arrays.update({f"extra__{k}": np.asarray(v) for k, v in ep.extras.items()})
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "wb") as fh:
        np.savez_compressed(fh, __meta__=np.array(json.dumps(meta)), **arrays)
        fh.flush()
        os.fsync(fh.fileno())
    os.replace(tmp, path)
    return path


def load_target_episode(path: Path, cameras: Mapping[str, VideoStream] | None = None) -> TargetEpisode:
    """Read what :func:`save_target_episode` wrote; attach ``cameras`` if given.

    Raises:
        EpisodeError: the file is missing, truncated or not such a file (naming it).
    """
    try:
        with np.load(Path(path), allow_pickle=False) as data:
            meta = json.loads(str(data["__meta__"]))
            arrays = {k: data[k] for k in _ARRAYS}
            extras = {k: data[f"extra__{k}"] for k in meta["extras"]}
    except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile) as exc:
        raise EpisodeError(f"retargeted episode unreadable ({type(exc).__name__}: {exc})", episode=Path(path).stem,
                           file=str(path), field="(file)") from None
    return TargetEpisode(
        episode_id=meta["episode_id"], task_id=meta["task_id"], instruction=meta["instruction"],
        fps=float(meta["fps"]), state_layout=Layout.from_dict(meta["state_layout"]),
        action_layout=Layout.from_dict(meta["action_layout"]), reason=meta["reason"],
        cameras=dict(cameras or {}), extras=extras, **arrays)
