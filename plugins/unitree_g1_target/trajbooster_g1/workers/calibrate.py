"""Measure a worker's command response on a grid (``trajbooster g1-calibrate-worker``).

Every grid point runs in its own environment of one :class:`~trajbooster_g1.sim.VecSim` (arms and waist at
their default targets): the robot stands for ``settle`` s, then holds the command for ``warmup`` s and is
measured over the next ``window`` s. ``achieved`` is the mean velocity in the pelvis heading frame (pelvis
displacement rotated into the heading at each step; yaw: the unwrapped heading change) and the mean pelvis
height. From the table: per velocity axis the dead band (smallest magnitude of which at least half is
achieved, without a fall), and the height offset (mean achieved minus commanded height at zero velocity).
The worker is measured raw: a calibration file already in its config is ignored.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from trajbooster_g1.managers.base import heading
from trajbooster_g1.sim import SimConfig, VecSim
from trajbooster_g1.workers.calibration import CalibrationRow, WorkerCalibration

SPEEDS = (0.05, 0.1, 0.15, 0.2, 0.25, 0.3, 0.4, 0.6)
"""Velocity magnitudes tried on each axis and side (m/s or rad/s), those inside the worker's limits."""
AXES = ("vx", "vy", "vyaw")


def grid(limits, heights: int = 5, speeds: tuple[float, ...] = SPEEDS) -> np.ndarray:
    """``(G, 4)`` commands: ``heights`` heights across the height range at zero velocity, then each speed of
    each velocity axis (both signs) inside the limits, at the top of the height range."""
    lo, hi = limits.height
    rows = [[0.0, 0.0, 0.0, h] for h in np.linspace(lo, hi, heights)] if hi > lo else [[0.0, 0.0, 0.0, hi]]
    walk_h = hi
    for a, (vlo, vhi) in enumerate((limits.vx, limits.vy, limits.vyaw)):
        for s in speeds:
            for v in (-s, s):
                if vlo <= v <= vhi and v != 0:
                    c = [0.0, 0.0, 0.0, walk_h]
                    c[a] = v
                    rows.append(c)
    return np.array(rows, float)


def measure(worker, commands: np.ndarray, sim_config: SimConfig, settle: float = 1.0, warmup: float = 2.0,
            window: float = 4.0) -> list[CalibrationRow]:
    """Run each ``(G, 4)`` command in its own environment; one row each."""
    n = len(commands)
    sim = VecSim(n, sim_config)
    obs = sim.reset(seeds=list(range(n)))
    worker.reset(n, obs=obs)
    stand = np.tile([0.0, 0.0, 0.0, 0.0], (n, 1))
    stand[:, 3] = commands[:, 3]
    fell = np.zeros(n, bool)
    disp, turned, height, samples = np.zeros((n, 2)), np.zeros(n), np.zeros(n), 0
    yaw_prev = heading(obs.base_quat)
    start, steps = settle + warmup, int(round((settle + warmup + window) / sim.dt))
    for k in range(steps):
        t = k * sim.dt
        cmd = commands if t >= settle else stand
        out = worker.act(obs, cmd, sim.dt)
        sim.set_targets(out.q_target, joint_names=worker.joint_names, tau_ff=out.tau_ff)
        prev = obs
        obs = sim.step(skip=fell)
        fell |= sim.fallen(obs)[0]
        yaw = heading(obs.base_quat)
        if t >= start:
            d = obs.base_pos[:, :2] - prev.base_pos[:, :2]
            c, s = np.cos(yaw), np.sin(yaw)
            disp += np.column_stack([c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1]])
            turned += np.angle(np.exp(1j * (yaw - yaw_prev)))
            height += obs.base_pos[:, 2]
            samples += 1
        yaw_prev = yaw
    rows = []
    for i in range(n):
        ach = None if fell[i] else (disp[i, 0] / window, disp[i, 1] / window, turned[i] / window, height[i] / samples)
        rows.append(CalibrationRow(command=tuple(float(v) for v in commands[i]),
                                   achieved=None if ach is None else tuple(round(float(v), 4) for v in ach),
                                   fell=bool(fell[i])))
    return rows


def summarise(rows: list[CalibrationRow]) -> tuple[tuple[float, float, float], float, tuple[str, ...]]:
    """``(dead_band, height_offset, unexecuted axes)`` from the measured rows (see the module docstring).

    Per axis and side, the smallest executed magnitude (at least half achieved, no fall); the axis's dead band
    is the larger of the two sides' (a side with nothing executed does not count), 0 when that is the
    smallest magnitude tried (nothing below it was measured)."""
    band, unexecuted = [0.0, 0.0, 0.0], []
    for a, axis in enumerate(AXES):
        mine = [r for r in rows if r.command[a] != 0]
        if not mine:
            continue
        firsts = []
        for sign in (-1.0, 1.0):
            done = [abs(r.command[a]) for r in mine if np.sign(r.command[a]) == sign and not r.fell
                    and r.achieved[a] * sign >= 0.5 * abs(r.command[a])]
            if done:
                firsts.append(min(done))
        if not firsts:
            unexecuted.append(axis)
            continue
        first = max(firsts)
        band[a] = 0.0 if first <= min(abs(r.command[a]) for r in mine) else float(first)
    still = [r for r in rows if all(v == 0 for v in r.command[:3]) and not r.fell]
    offset = float(np.mean([r.achieved[3] - r.command[3] for r in still])) if still else 0.0
    return (band[0], band[1], band[2]), round(offset, 4), tuple(unexecuted)


def calibrate(worker_config: dict[str, Any], registry, settle: float = 1.0, warmup: float = 2.0,
              window: float = 4.0, heights: int = 5, speeds: tuple[float, ...] = SPEEDS) -> WorkerCalibration:
    """Build the worker (without any calibration file), measure its grid, summarise."""
    cfg = registry.parse_config("g1.worker", dict(worker_config))
    if "calibration" in type(cfg).model_fields:
        cfg = cfg.model_copy(update={"calibration": None})
    worker = registry.create("g1.worker", cfg)
    needs = worker.needs
    sim_config = SimConfig() if needs.control_dt is None else SimConfig(control_dt=needs.control_dt)
    rows = measure(worker, grid(worker.command_limits, heights, speeds), sim_config, settle, warmup, window)
    band, offset, unexecuted = summarise(rows)
    return WorkerCalibration(worker=cfg.model_dump(mode="json"), dead_band=band, height_offset=offset,
                             unexecuted=unexecuted, rows=rows, seconds=window)


def plot(cal: WorkerCalibration, path: Path) -> None:
    """Achieved against commanded, per velocity axis and for the height (falls marked x), to ``path`` (PNG)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 4, figsize=(16, 3.8))
    for a, (ax, name) in enumerate(zip(axes, (*AXES, "height"), strict=True)):
        if a < 3:
            rows = [r for r in cal.rows if r.command[a] != 0]
        else:
            rows = [r for r in cal.rows if all(v == 0 for v in r.command[:3])]
        c = np.array([r.command[a] for r in rows])
        ok = np.array([not r.fell for r in rows], bool)
        got = np.array([r.achieved[a] if r.achieved else np.nan for r in rows])
        if len(c):
            span = [min(c.min(), 0 if a < 3 else c.min()), max(c.max(), 0 if a < 3 else c.max())]
            ax.plot(span, span, color="0.7", lw=1, label="achieved = commanded")
            ax.plot(c[ok], got[ok], "o", label="measured")
            if (~ok).any():
                ax.plot(c[~ok], np.zeros((~ok).sum()) if a < 3 else c[~ok], "x", color="red", label="fell")
        if a < 3 and cal.dead_band[a] > 0:
            ax.axvspan(-cal.dead_band[a], cal.dead_band[a], color="orange", alpha=0.15, label="dead band")
        unit = "rad/s" if name == "vyaw" else "m" if name == "height" else "m/s"
        ax.set_title(name if a < 3 else f"height (offset {cal.height_offset * 100:+.1f} cm)")
        ax.set_xlabel(f"commanded ({unit})")
        ax.set_ylabel(f"achieved ({unit})")
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=7)
    fig.suptitle(f"worker {cal.worker.get('type')}: {cal.seconds:g} s per grid point")
    fig.tight_layout()
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=90)
    plt.close(fig)
