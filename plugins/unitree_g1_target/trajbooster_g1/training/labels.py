"""Heuristic labels ``a* = [vx*, vy*, vyaw*, h*]`` from a reference's base path (Algorithm 1).

* ``h*``: the augmentation's (PCHIP) pelvis height now;
* ``vx*, vy*``: the base displacement still to cover over ``horizon`` seconds, from the *measured* base to
  the path point ``horizon`` ahead, divided by ``horizon``, in the heading frame: path velocity plus drift
  correction on a moving path, drift correction only on a static one. The measured base is the pelvis by
  default; :func:`~.rollout.collect` passes the feet midpoint with a dead zone while the path is still (the
  pelvis also moves with posture over planted feet), and the pelvis while it moves (``moving_xy``: the
  reference's wrists were made around its pelvis path);
* a look-ahead (``lookahead_steps``; ``TrainConfig.label_lookahead_s``, default 0 = the paper's labels)
  takes the path's motion over the horizon starting that far ahead, for a worker that answers late;
* ``vyaw*``: the path's heading change over ``horizon`` plus the heading error beyond ``yaw_deadband``,
  divided by ``horizon`` (without the dead zone, heading noise of a standing robot became turn labels).

Labels are clipped to the paper's ranges (vx [-0.8, 1.2], vy [-0.5, 0.5], vyaw [-1, 1]) and then to the
worker's command limits, so a worker that cannot walk gets zero velocity labels. What each choice measured:
``docs/experiments/g1_tracking.md`` (section "Heuristic labels").
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from trajbooster.core.rotations import to_heading_frame
from trajbooster_g1.managers.base import dead_zone, heading, wrap_angle
from trajbooster_g1.retarget.reference import Reference
from trajbooster_g1.sim.observation import Observation
from trajbooster_g1.workers.base import CommandLimits

LABEL_LOW = np.array([-0.8, -0.5, -1.0, 0.0])
LABEL_HIGH = np.array([1.2, 0.5, 1.0, 10.0])
STILL_PATH = 0.01
"""Path displacement over the label horizon (m) below which the path counts as still (drift dead zone on)."""


def heuristic_labels(refs: Sequence[Reference], step: np.ndarray, obs: Observation, horizon_steps: int,
                     limits: CommandLimits, base_xy: np.ndarray | None = None, deadband: float = 0.0,
                     yaw_deadband: float = 0.0, still_path: float = STILL_PATH,
                     moving_xy: np.ndarray | None = None, lookahead_steps: int = 0) -> np.ndarray:
    """``(N, 4)`` labels for environments at control steps ``step`` ``(N,)``.

    Args:
        base_xy: ``(N, 2)`` measured base positions (world, m); None: the pelvis.
        deadband: Drift (path now minus measured base, m) left uncorrected while the path is still.
        yaw_deadband: Heading error (path now minus measured, rad) left uncorrected.
        still_path: The path is still where it moves less than this over the horizon (m).
        moving_xy: ``(N, 2)`` measured base positions used instead of ``base_xy`` where the path moves (world,
            m); None: ``base_xy`` everywhere.
        lookahead_steps: The path's displacement and turn are taken over the horizon starting this many steps
            ahead (the drift still against the path now); 0 is the paper's label.

    Raises:
        ValueError: a reference has no base path.
    """
    n = obs.num_envs
    out = np.empty((n, 4))
    yaw = heading(obs.base_quat)
    horizon = horizon_steps * refs[0].dt
    base_xy = obs.base_pos[:, :2] if base_xy is None else base_xy
    for i, r in enumerate(refs):
        if r.base is None:
            raise ValueError("heuristic labels need references with a base path (Reference.base)")
        k = min(int(step[i]), r.num_steps - 1)
        ka = min(k + horizon_steps, r.num_steps - 1)
        path = r.base[ka, :2] - r.base[k, :2]
        still = np.hypot(path[0], path[1]) < still_path
        measured = base_xy[i] if still or moving_xy is None else moving_xy[i]
        drift = dead_zone(r.base[k, :2] - measured, deadband if still else 0.0)
        kl = min(k + lookahead_steps, r.num_steps - 1)
        kla = min(kl + horizon_steps, r.num_steps - 1)
        ahead = path if still else r.base[kla, :2] - r.base[kl, :2]
        d = to_heading_frame(ahead + drift, yaw[i]) / horizon
        turn = r.base[kla, 2] - r.base[kl, 2] + dead_zone(wrap_angle(r.base[k, 2] - yaw[i]), yaw_deadband)
        out[i] = (d[0], d[1], turn / horizon, r.base[k, 3])
    return limits.clip(np.clip(out, LABEL_LOW, LABEL_HIGH))
