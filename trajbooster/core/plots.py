"""Figures shared by the inspection commands and the run report (matplotlib, Agg backend, PNG files)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from trajbooster.core.types import HANDS, TargetEpisode

BASE_UNITS = {"vx": "m/s", "vy": "m/s", "vyaw": "rad/s", "height": "m"}
"""Units of the base-command channels a retarget model commonly names."""


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def kde_grid(x: np.ndarray, z: np.ndarray, xlim: tuple[float, float], zlim: tuple[float, float],
             n: int = 80, max_points: int = 4000, seed: int = 0) -> np.ndarray:
    """Gaussian kernel density of points ``(x, z)`` on an ``n x n`` grid (rows: z, cols: x).

    At most ``max_points`` points (a seeded subsample) are used, which keeps it fast on long datasets.
    """
    from scipy.stats import gaussian_kde

    pts = np.stack([x, z])
    pts = pts[:, np.all(np.isfinite(pts), axis=0)]
    if pts.shape[1] > max_points:
        idx = np.random.default_rng(seed).choice(pts.shape[1], max_points, replace=False)
        pts = pts[:, idx]
    gx, gz = np.meshgrid(np.linspace(*xlim, n), np.linspace(*zlim, n))
    if pts.shape[1] < 3 or np.linalg.matrix_rank(np.cov(pts)) < 2:
        return np.zeros_like(gx)
    return gaussian_kde(pts)(np.stack([gx.ravel(), gz.ravel()])).reshape(gx.shape)


def zx_heatmaps(positions: dict[str, np.ndarray], path: Path, title: str = "",
                xlim: tuple[float, float] = (-0.2, 1.2), zlim: tuple[float, float] = (0.0, 1.6)) -> Path:
    """The paper's Fig. 2: density of left and right hand positions in the Z-X plane.

    Args:
        positions: ``{label: (N, 2, 3) positions}`` (e.g. ``{"source": ..., "mapped": ...}``); one row of
            two panels (left hand, right hand) per label.
        path: PNG file to write.
        title: Figure title.
        xlim: Forward range shown, metres.
        zlim: Height range shown, metres.
    """
    plt = _plt()
    rows = len(positions)
    fig, axes = plt.subplots(rows, 2, figsize=(8.8, 3.6 * rows), squeeze=False, layout="constrained")
    for r, (label, pos) in enumerate(positions.items()):
        pos = np.asarray(pos).reshape(-1, 2, 3)
        dens = [kde_grid(pos[:, h, 0], pos[:, h, 2], xlim, zlim) for h in range(len(HANDS))]
        vmax = max(float(d.max()) for d in dens) or 1.0  # one colour scale per row, so both hands compare
        for h, hand in enumerate(HANDS):
            ax = axes[r, h]
            im = ax.imshow(dens[h], origin="lower", extent=(*xlim, *zlim), aspect="auto", cmap="magma",
                           vmin=0.0, vmax=vmax)
            ax.set_title(f"{label}: {hand} hand ({pos.shape[0]} frames)")
            ax.set_xlabel("x, forward (m)")
            ax.set_ylabel("z, height (m)")
        fig.colorbar(im, ax=axes[r, :], label="density of hand positions (1/m²)", shrink=0.9)
    if title:
        fig.suptitle(title)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def tracking_errors(records: Sequence[dict], path: Path) -> Path:
    """Bar chart of each retargeted episode's mean position (cm) and rotation (deg) error."""
    from matplotlib.patches import Patch

    plt = _plt()
    recs = [r for r in records if r.get("pos_err_mean_cm") is not None]
    ids = [r["episode_id"] for r in recs]
    fig, axes = plt.subplots(2, 1, figsize=(max(6, 0.35 * len(ids) + 2), 5), sharex=True)
    colors = ["tab:blue" if r["status"] == "ok" else "tab:red" for r in recs]
    axes[0].bar(ids, [r["pos_err_mean_cm"] for r in recs], color=colors)
    axes[0].set_ylabel("position (cm)")
    axes[1].bar(ids, [r["rot_err_mean_deg"] for r in recs], color=colors)
    axes[1].set_ylabel("orientation (deg)")
    axes[1].tick_params(axis="x", rotation=90)
    axes[1].set_xlabel("episode")
    axes[0].set_title("mean wrist tracking error per episode")
    axes[0].legend(handles=[Patch(color="tab:blue", label="valid"), Patch(color="tab:red", label="invalid")],
                   loc="upper right", fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return Path(path)


def wrist_tracks(ep: TargetEpisode, path: Path) -> Path:
    """Target vs achieved wrist positions over time (x, y, z per hand)."""
    plt = _plt()
    fig, axes = plt.subplots(3, 2, figsize=(10, 6.5), sharex=True)
    t = ep.timestamps
    for h, hand in enumerate(HANDS):
        for a, axis in enumerate("xyz"):
            ax = axes[a, h]
            ax.plot(t, ep.ee_target_pos[:, h, a], "k--", lw=1, label="target")
            ax.plot(t, ep.ee_pos[:, h, a], "tab:blue", lw=1.2, label="achieved")
            ax.set_ylabel(f"{axis} (m)")
            if a == 0:
                ax.set_title(f"{hand} wrist")
    axes[-1, 0].set_xlabel("time (s)")
    axes[-1, 1].set_xlabel("time (s)")
    axes[0, 0].legend(loc="best", fontsize=8)
    fig.suptitle(f"{ep.episode_id}: {ep.instruction}")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return Path(path)


def base_commands(ep: TargetEpisode, path: Path, group: str = "base") -> Path | None:
    """The action's base-command group over time (e.g. vx, vy, vyaw, height); None if absent."""
    names = [g.name for g in ep.action_layout.groups]
    if group not in names:
        return None
    plt = _plt()
    sl = ep.action_layout.slice(group)
    cols = ep.action_layout.group(group).names
    fig, axes = plt.subplots(len(cols), 1, figsize=(8, 1.6 * len(cols) + 0.6), sharex=True, squeeze=False)
    for i, name in enumerate(cols):
        axes[i, 0].plot(ep.timestamps, ep.action[:, sl][:, i], lw=1.2)
        axes[i, 0].set_ylabel(f"{name} ({BASE_UNITS[name]})" if name in BASE_UNITS else name)
    axes[-1, 0].set_xlabel("time (s)")
    axes[0, 0].set_title(f"{ep.episode_id}: commanded {group}")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return Path(path)


def side_by_side(left: np.ndarray, right: np.ndarray) -> np.ndarray:
    """Concatenate two ``(T, H, W, 3)`` videos horizontally (the right one resized to the left's height)."""
    from PIL import Image

    n = min(len(left), len(right))
    h = left.shape[1]
    out = []
    for i in range(n):
        r = right[i]
        if r.shape[0] != h:
            w = int(round(r.shape[1] * h / r.shape[0]))
            r = np.asarray(Image.fromarray(r).resize((w, h), Image.BILINEAR))
        frame = np.concatenate([left[i], r], axis=1)
        if frame.shape[1] % 2:  # H.264 needs even sizes
            frame = frame[:, :-1]
        out.append(frame)
    return np.stack(out)
