"""ZMP preview control of the linear inverted pendulum (cart-table model, Kajita et al. 2003).

Per horizontal axis the CoM state ``x = [c, c', c'']`` (m, m/s, m/s^2) follows the discrete triple integrator
with the jerk as input, and the ZMP is ``p = c - (z_c / g) c''``. The controller minimises
``sum Q (p - p_ref)^2 + R u^2`` over an infinite horizon with ``N_L`` samples of the future ZMP reference known:

``u_k = -K x_k + sum_{j=1..N_L} f_j p_ref[k + j]``

with ``K`` from the discrete algebraic Riccati equation and ``f_j = (R + B'PB)^-1 B' ((A - BK)')^(j-1) C' Q``.
Gains depend on the CoM height only and are cached per height (1 cm bins) and time step.
"""

from __future__ import annotations

import functools
from typing import NamedTuple

import numpy as np
from scipy.linalg import solve_discrete_are

GRAVITY = 9.81


class PreviewGains(NamedTuple):
    """Gains of the preview controller for one CoM height and time step.

    Attributes:
        a: ``(3, 3)`` state transition.
        b: ``(3,)`` input vector (jerk).
        c: ``(3,)`` ZMP output row.
        k: ``(3,)`` state feedback gain.
        f: ``(N_L,)`` preview gains on ``p_ref[k+1 .. k+N_L]``.
    """

    a: np.ndarray
    b: np.ndarray
    c: np.ndarray
    k: np.ndarray
    f: np.ndarray


def preview_gains(com_height: float, dt: float, horizon: int, q: float = 1.0, r: float = 1e-6) -> PreviewGains:
    """Gains for CoM height ``com_height`` (m, rounded to 1 cm), step ``dt`` (s) and ``horizon`` samples."""
    return _gains(round(float(com_height), 2), float(dt), int(horizon), float(q), float(r))


@functools.cache
def _gains(zc: float, dt: float, horizon: int, q: float, r: float) -> PreviewGains:
    if zc <= 0:
        raise ValueError(f"CoM height must be positive, got {zc}")
    a = np.array([[1.0, dt, dt * dt / 2], [0.0, 1.0, dt], [0.0, 0.0, 1.0]])
    b = np.array([[dt ** 3 / 6], [dt * dt / 2], [dt]])
    c = np.array([[1.0, 0.0, -zc / GRAVITY]])
    p = solve_discrete_are(a, b, q * c.T @ c, np.array([[r]]))
    s = r + (b.T @ p @ b)[0, 0]
    k = (b.T @ p @ a)[0] / s
    ac = (a - b @ k[None]).T
    f = np.empty(horizon)
    x = c.T * q
    for j in range(horizon):
        f[j] = (b.T @ x)[0, 0] / s
        x = ac @ x
    return PreviewGains(a, b[:, 0], c[0], k, f)


def preview_step(gains: PreviewGains, state: np.ndarray, zmp_ref: np.ndarray) -> np.ndarray:
    """Advance CoM states by one step.

    Args:
        gains: From :func:`preview_gains`.
        state: ``(..., 3)`` CoM states ``[c, c', c'']`` per axis.
        zmp_ref: ``(..., N_L)`` future ZMP reference ``p_ref[k+1 .. k+N_L]`` (m).

    Returns:
        ``(..., 3)`` next states.
    """
    u = -state @ gains.k + zmp_ref @ gains.f
    return state @ gains.a.T + u[..., None] * gains.b


def momentum_acceleration(rate: np.ndarray, mass: float, com_height: np.ndarray) -> np.ndarray:
    """``(N, 2)`` horizontal CoM acceleration that cancels the ZMP shift of an angular-momentum rate.

    With a centroidal angular-momentum rate ``L'`` the ZMP is ``p = c - (z / g) c'' + (-L'_y, L'_x) / (m g)``;
    adding ``(-L'_y, L'_x) / (m z)`` to the CoM acceleration keeps ``p`` where ``c''`` alone would put it.

    Args:
        rate: ``(N, 3)`` ``L'`` about the CoM, world axes (Nm).
        mass: Total mass (kg).
        com_height: ``(N,)`` CoM height above the floor (m).
    """
    return np.column_stack([-rate[:, 1], rate[:, 0]]) / (mass * np.maximum(com_height, 0.1)[:, None])
