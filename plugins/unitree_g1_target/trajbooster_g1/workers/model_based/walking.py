"""Locomotion of the model-based worker: per-environment gaits and the ZMP preview CoM reference.

Every environment has a gait, one row of :class:`~trajbooster_g1.workers.model_based.gait.Gaits` (footsteps,
swing foot, ZMP reference; all rows advanced at once), and a linear-inverted-pendulum CoM state per horizontal
axis driven by ZMP preview control (:mod:`~trajbooster_g1.workers.model_based.preview`). While standing the CoM
state follows the stand controller's reference, so starting to walk continues from where the CoM is.
"""

from __future__ import annotations

import numpy as np

from trajbooster_g1.workers.model_based.gait import GaitParams, Gaits
from trajbooster_g1.workers.model_based.preview import GRAVITY, preview_gains, preview_step


class Locomotion:
    """Gaits and preview-controlled CoM references of ``num_envs`` environments.

    Args:
        num_envs: Number of environments.
        params: Gait parameters (shared).

    Attributes:
        gaits: The gaits of all environments (:class:`Gaits`, one row each).
        lip: ``(N, 2, 3)`` CoM states ``[c, c', c'']`` of the x and y axes (world, m, m/s, m/s^2).
        walking: ``(N,)`` bool, environment is stepping.
    """

    def __init__(self, num_envs: int, params: GaitParams):
        self.params = params
        self.gaits = Gaits(num_envs, params)
        for i in range(num_envs):
            self.gaits.stand(i, np.array([[0, 0.1185, 0], [0, -0.1185, 0]]))
        self.lip = np.zeros((num_envs, 2, 3))
        self.walking = np.zeros(num_envs, bool)
        self.com_height = np.full(num_envs, 0.65)

    def reset_env(self, env: int, feet: np.ndarray, com_xy: np.ndarray) -> None:
        """Stand environment ``env`` with soles at ``feet`` ``(2, 3)`` = ``(x, y, yaw)`` and CoM at ``com_xy``."""
        self.gaits.stand(env, feet)
        self.lip[env] = 0.0
        self.lip[env, :, 0] = com_xy
        self.walking[env] = False
        self.com_height[env] = 0.65

    def step(self, command: np.ndarray, com_ref: np.ndarray, com_height: np.ndarray,
             measure_sole=None, com_meas: np.ndarray | None = None, capture_gain: float = 0.0,
             capture_horizon: float = 0.0) -> list[tuple[int, np.ndarray, np.ndarray]]:
        """Advance every gait by one control period and the CoM of the walking environments.

        Args:
            command: ``(N, 3)`` ``(vx, vy, vyaw)`` in the heading frame (m/s, rad/s).
            com_ref: ``(N, 2)`` the stand controller's CoM reference (taken over when a walk starts).
            com_height: ``(N,)`` CoM height above the floor (m), for the pendulum model.
            measure_sole: ``(env, side) -> (x, y, yaw)`` of the measured sole; when given, every touchdown
                re-anchors the plan: the planar rigid motion taking the commanded landing pose onto the
                measured one is applied to the gait and the CoM state, so errors (foot slip, yaw drift)
                do not accumulate. The other foot keeps its (moved) planned pose: snapping it onto its
                measured pose as well made its IK target jump at every touchdown, and the inverse-dynamics
                feed-forward turned the jump into ankle torque spikes (over 30 Nm at 60 % of touchdowns,
                measured); it is about to swing anyway.
            com_meas: ``(N, 2, 2)`` measured CoM position and velocity (world, m, m/s).
            capture_gain: Capture-step gain: during a swing the landing moves by this times the error ``e``
                of the divergent component of motion ``xi = c + c'/omega`` (measured minus planned),
                extrapolated ``e exp(omega t)`` over ``t = min(t_left, capture_horizon)`` towards the
                touchdown. The plan keeps its footsteps, so the real ZMP moves under the error and cancels it
                over the next step.
            capture_horizon: Longest extrapolation of the DCM error (s).

        Returns:
            ``(env, rot (2, 2), shift (2,))`` of each re-anchoring done, for the caller's own state.
        """
        h = self.params.horizon
        com_height = np.maximum(com_height, 0.1)   # a diverged (fallen) env must not break the others
        g = self.gaits
        moved = []
        omega_all = np.sqrt(GRAVITY / np.maximum(self.com_height, 0.1))
        was = g.walking.copy()
        if capture_gain > 0 and com_meas is not None:   # DCM error of the swinging envs, before any lip changes
            left = g.swing_left()
            s = np.flatnonzero(~np.isnan(left))
            if len(s):
                w = omega_all[s, None]
                dcm_err = (com_meas[s, 0] + com_meas[s, 1] / w) - (self.lip[s, :, 0] + self.lip[s, :, 1] / w)
                t_left = np.minimum(left[s] + 0.5 * self.params.double_support, capture_horizon)
                g.steer(s, capture_gain * dcm_err * np.exp(omega_all[s] * t_left)[:, None])
        g.advance(command)
        for i in np.flatnonzero(g.touchdown >= 0):
            if measure_sole is not None:
                landed = int(g.touchdown[i])
                rot, shift = _anchor(g.feet[i, landed], measure_sole(i, landed))
                g.transform(i, rot, shift)
                self.lip[i, :, 0] = rot @ self.lip[i, :, 0] + shift
                self.lip[i, :, 1:] = rot @ self.lip[i, :, 1:]
                moved.append((i, rot, shift))
            g.replan(i, command[i])
        started = g.walking & ~was
        if started.any():
            self.lip[started] = 0.0
            self.lip[started, :, 0] = com_ref[started]
        self.walking[:] = g.walking
        self.com_height[:] = com_height
        idx = np.flatnonzero(self.walking)
        if not len(idx):
            return moved
        zmp = np.swapaxes(g.zmp_previews(idx), 1, 2)     # (k, 2, h)
        bins = np.round(com_height[idx], 2)
        for zc in np.unique(bins):
            sel = idx[bins == zc]
            gains = preview_gains(float(zc), self.params.dt, h)
            self.lip[sel] = preview_step(gains, self.lip[sel], zmp[bins == zc])
        return moved

    def zmp(self) -> np.ndarray:
        """``(N, 2)`` ZMP of the planned CoM motion, ``c - (z_c / g) c''`` (world, m)."""
        return self.lip[:, :, 0] - (self.com_height / GRAVITY)[:, None] * self.lip[:, :, 2]

    def feet(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Planned ``(N, 2, 3)`` sole ``(x, y, yaw)``, ``(N, 2)`` lift heights (m), ``(N, 2)`` support shares.

        In double support the shares put the planned ZMP (:meth:`zmp`) between the soles, so the feed-forward
        loads the feet the way the planned CoM motion needs (not ahead of it).
        """
        feet, support = self.gaits.feet.copy(), self.gaits.support.copy()
        both = (support > 1e-3).all(axis=1) & self.walking
        if both.any():
            a, b = feet[both, 0, :2], feet[both, 1, :2]
            ab = b - a
            s = np.einsum("nk,nk->n", self.zmp()[both] - a, ab) / np.maximum(np.einsum("nk,nk->n", ab, ab), 1e-9)
            s = np.clip(s, 0.0, 1.0)
            support[both] = np.column_stack([1 - s, s])
        return feet, self.gaits.lift.copy(), support


def _anchor(planned: np.ndarray, measured: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Planar rigid motion ``p -> rot p + shift`` taking pose ``planned`` onto ``measured`` (``(x, y, yaw)``)."""
    d = measured[2] - planned[2]
    c, s = np.cos(d), np.sin(d)
    rot = np.array([[c, -s], [s, c]])
    return rot, measured[:2] - rot @ planned[:2]


def clip_zmp(p: np.ndarray, feet: np.ndarray, support: np.ndarray, half_length: float = 0.08,
             half_width: float = 0.03) -> np.ndarray:
    """Keep desired ZMPs inside a conservative support region.

    Args:
        p: ``(N, 2)`` desired ZMPs (world, m).
        feet: ``(N, 2, 3)`` sole ``(x, y, yaw)``.
        support: ``(N, 2)`` support shares; a foot with share 0 is in the air.
        half_length: Half length of the usable sole around its centre (m).
        half_width: Half width of the usable sole around its centre (m).

    Returns:
        ``(N, 2)`` ZMPs inside the box (in the heading frame) spanned by the supporting soles.
    """
    on = support > 1e-3
    yaw = np.arctan2((np.sin(feet[:, :, 2]) * on).sum(1), (np.cos(feet[:, :, 2]) * on).sum(1))
    c, s = np.cos(yaw), np.sin(yaw)
    def to_h(v):
        return np.stack([c * v[..., 0] + s * v[..., 1], -s * v[..., 0] + c * v[..., 1]], axis=-1)
    fh = to_h(np.swapaxes(feet[:, :, :2], 0, 1))          # (2, N, 2)
    ph = to_h(p)
    big = 1e9
    lo = np.min(np.where(on.T[..., None], fh, big), axis=0) - [half_length, half_width]
    hi = np.max(np.where(on.T[..., None], fh, -big), axis=0) + [half_length, half_width]
    ph = np.clip(ph, lo, hi)
    return np.stack([c * ph[:, 0] - s * ph[:, 1], s * ph[:, 0] + c * ph[:, 1]], axis=-1)
