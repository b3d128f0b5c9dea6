"""G1 upper-body seed motions from a G1 LeRobot dataset (v3 layout: ``meta/info.json``, ``data/**/*.parquet``).

Arm columns of ``observation.state`` are matched by name when ``meta/info.json`` names the state channels
with the URDF joint names; otherwise the layout of Unitree's G1 Dex-3 datasets is assumed (left arm 7,
right arm 7, then the hands; REFERENCE section 3) and the assumption is logged.
"""

from __future__ import annotations

import json
import logging
from pathlib import Path

import numpy as np

from trajbooster.core.errors import EpisodeError
from trajbooster_g1.robot import names

log = logging.getLogger(__name__)


def _state_names(info: dict) -> list[str] | None:
    feat = info.get("features", {}).get("observation.state", {})
    raw = feat.get("names")
    if isinstance(raw, dict):  # {"motors": [...]} style
        raw = next(iter(raw.values()), None)
    return list(raw) if isinstance(raw, list) and all(isinstance(n, str) for n in raw) else None


def load_arm_motions(root: Path, min_frames: int = 30) -> tuple[list[np.ndarray], float]:
    """Arm joint trajectories of every episode of a G1 LeRobot dataset.

    Returns:
        ``(motions, fps)``: one ``(T, 14)`` array per episode (rad, :data:`names.ARM_JOINTS` order) and the
        dataset frame rate.

    Raises:
        EpisodeError: missing metadata, missing ``observation.state``, too few columns or NaN values,
            naming the file and field.
    """
    import pandas as pd

    root = Path(root)
    info_path = root / "meta" / "info.json"
    if not info_path.is_file():
        raise EpisodeError("not a LeRobot dataset (no meta/info.json)", file=str(info_path))
    info = json.loads(info_path.read_text())
    fps = float(info.get("fps", 30.0))
    state_names = _state_names(info)
    if state_names and set(names.ARM_JOINTS) <= set(state_names):
        cols = [state_names.index(j) for j in names.ARM_JOINTS]
    else:
        log.info("%s: observation.state names %s do not name the arm joints; assuming Unitree's layout "
                 "(left arm 7, right arm 7 first)", root, (state_names or [])[:4])
        cols = list(range(14))
    motions = []
    for file in sorted((root / "data").rglob("*.parquet")):
        df = pd.read_parquet(file, columns=["episode_index", "frame_index", "observation.state"])
        for ep, g in df.groupby("episode_index", sort=True):
            g = g.sort_values("frame_index")
            state = np.stack(g["observation.state"].to_numpy()).astype(float)
            if state.ndim != 2 or state.shape[1] <= max(cols):
                raise EpisodeError(f"observation.state has {state.shape[-1]} columns, need {max(cols) + 1}",
                                   episode=str(ep), file=str(file), field="observation.state")
            if not np.all(np.isfinite(state[:, cols])):
                raise EpisodeError("observation.state holds NaN", episode=str(ep), file=str(file),
                                   field="observation.state")
            if len(state) >= min_frames:
                motions.append(state[:, cols])
    if not motions:
        raise EpisodeError(f"no episode with at least {min_frames} frames", file=str(root / "data"))
    return motions, fps
