"""Dataset inspection: per-task counts and durations, and the paper's Fig. 2 workspace heat maps.

Fig. 2 shows kernel density estimates of left and right hand positions in the Z-X plane (x forward
horizontal, z height vertical), before and after the workspace mapping.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from trajbooster.core.errors import EpisodeError
from trajbooster.core.types import HANDS, SourceEpisode


@dataclass
class TaskSummary:
    """Counts and durations of one task's readable episodes, how their closure was obtained (source and
    calibration -> episodes), the video files used per camera, and the number of reader warnings."""

    task_id: str
    name: str = ""
    gripper: int = 0
    dexterous: int = 0
    frames: int = 0
    durations: list[float] = field(default_factory=list)
    errors: int = 0
    closure: dict[str, int] = field(default_factory=dict)
    cameras: dict[str, int] = field(default_factory=dict)
    warnings: int = 0

    @property
    def episodes(self) -> int:
        """Readable episodes."""
        return self.gripper + self.dexterous


def summarize(episodes: Iterable[SourceEpisode], errors: Sequence[EpisodeError] = (),
              task_of: dict[str, str] | None = None) -> list[TaskSummary]:
    """Per-task summaries of ``episodes``; ``errors`` are counted against their task via ``task_of``
    (episode id -> task id)."""
    out: dict[str, TaskSummary] = {}
    for ep in episodes:
        s = out.setdefault(ep.task_id, TaskSummary(ep.task_id))
        s.name = s.name or str(ep.meta.get("task_name", ep.instruction))
        if ep.end_effector == "dexterous":
            s.dexterous += 1
        else:
            s.gripper += 1
        s.frames += ep.num_frames
        s.durations.append(ep.duration)
        note = ep.meta.get("closure") or {}
        how = str(note.get("from", "?"))
        if "open_mm" in note:
            how += f" {note['open_mm']:g}->{note['closed_mm']:g} mm"
        s.closure[how] = s.closure.get(how, 0) + 1
        for name, path in (ep.meta.get("files", {}).get("videos") or {}).items():
            key = f"{name}={Path(path).stem}"
            s.cameras[key] = s.cameras.get(key, 0) + 1
        s.warnings += len(ep.meta.get("warnings", ()))
    for err in errors:
        tid = (task_of or {}).get(err.episode or "", "?")
        out.setdefault(tid, TaskSummary(tid)).errors += 1
    return [out[k] for k in sorted(out)]


def _kde(points: np.ndarray, xg: np.ndarray, zg: np.ndarray, max_points: int, seed: int) -> np.ndarray:
    from scipy.stats import gaussian_kde

    if points.shape[0] > max_points:
        points = points[np.random.default_rng(seed).choice(points.shape[0], max_points, replace=False)]
    if points.shape[0] < 3 or np.linalg.matrix_rank(np.cov(points.T)) < 2:
        return np.zeros((zg.size, xg.size))
    xx, zz = np.meshgrid(xg, zg)
    return gaussian_kde(points.T)(np.vstack([xx.ravel(), zz.ravel()])).reshape(xx.shape)


def workspace_heatmap(positions: np.ndarray, path: str | Path, title: str, *,
                      x_range: tuple[float, float] = (-0.2, 1.0), z_range: tuple[float, float] = (0.0, 1.6),
                      z_bounds: tuple[float, float] | None = None, max_points: int = 4000, seed: int = 0) -> Path:
    """Write a PNG of left/right hand position densities in the Z-X plane.

    Args:
        positions: ``(T, 2, 3)`` hand positions (all episodes concatenated), m.
        path: Output PNG.
        title: Figure title (e.g. the frame name).
        x_range: Horizontal axis range (x, forward), m.
        z_range: Vertical axis range (z, height), m.
        z_bounds: Draw these heights as dashed lines (the mapping's clip bounds).
        max_points: Subsample to this many points per hand for the KDE.
        seed: Subsampling seed.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    xg, zg = np.linspace(*x_range, 120), np.linspace(*z_range, 160)
    fig, axes = plt.subplots(1, 2, figsize=(9, 5.2), sharey=True)
    for h, ax in enumerate(axes):
        dens = _kde(positions[:, h][:, [0, 2]], xg, zg, max_points, seed + h)
        ax.imshow(dens, origin="lower", extent=(*x_range, *z_range), aspect="auto", cmap="magma")
        if z_bounds is not None:
            for zb in z_bounds:
                ax.axhline(zb, color="cyan", ls="--", lw=1)
        ax.set_title(f"{HANDS[h]} hand ({positions.shape[0]} frames)")
        ax.set_xlabel("x (forward) [m]")
    axes[0].set_ylabel("z (height) [m]")
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path
