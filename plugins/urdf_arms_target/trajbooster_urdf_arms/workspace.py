"""Statistics of where a robot's hands can be, for source mappers that z-score against the target's workspace
(``agibot_to_target``'s ``target_stats``) when no target-domain dataset of the robot exists.

Joint configurations are drawn uniformly inside the URDF limits (seeded); a hand position counts when it lies
in the height band ``[z_min, z_max]`` (m, target_workspace), at least ``min_x`` in front of the robot's root and
on its own side (left hand ``y > 0``, right hand ``y < 0``): the region where a tabletop task puts the hands.
The result is the per-hand mean and standard deviation of x, y, z over the kept samples, in the statistics
format of the ``agibot`` plugin (``{left: {x: {mean, std}, ...}, right: ..., frames, episodes, provenance}``).
"""

from __future__ import annotations

import numpy as np

from trajbooster.core.types import HANDS
from trajbooster_urdf_arms.arm import ArmModel

AXES = ("x", "y", "z")


def workspace_stats(arms: tuple[ArmModel, ArmModel], *, samples: int = 20000, seed: int = 0, z_min: float = 0.15,
                    z_max: float = 1.25, min_x: float = 0.25) -> dict:
    """Per-hand reachable-workspace statistics (see the module docstring).

    Raises:
        ValueError: fewer than 100 samples of a hand fall inside the region.
    """
    rng = np.random.default_rng(seed)
    out: dict = {}
    kept_total = 0
    for h, arm in enumerate(arms):
        lo = np.where(np.isfinite(arm.lower), arm.lower, -np.pi)
        hi = np.where(np.isfinite(arm.upper), arm.upper, np.pi)
        data = arm.model.createData()
        q_full = arm.q0.copy()
        pts = np.empty((samples, 3))
        for i, q in enumerate(rng.uniform(lo, hi, size=(samples, len(lo)))):
            q_full[arm.iq] = q
            pts[i] = arm.fk(q_full, data)[0]
        side = pts[:, 1] > 0 if h == 0 else pts[:, 1] < 0
        keep = pts[(pts[:, 2] >= z_min) & (pts[:, 2] <= z_max) & (pts[:, 0] >= arm.base_pos[0] + min_x) & side]
        if keep.shape[0] < 100:
            raise ValueError(f"only {keep.shape[0]} of {samples} {HANDS[h]}-hand samples lie in the region "
                             f"(z in [{z_min}, {z_max}] m, x >= {min_x} m ahead, own side); widen it")
        out[HANDS[h]] = {a: {"mean": float(keep[:, j].mean()), "std": float(keep[:, j].std())}
                         for j, a in enumerate(AXES)}
        kept_total += keep.shape[0]
    out.update(frames=kept_total, episodes=0, excluded_frames=0,
               provenance={"method": "urdf_arms reachable workspace, uniform joint samples", "samples": samples,
                           "seed": seed, "z_min": z_min, "z_max": z_max, "min_x": min_x})
    return out
