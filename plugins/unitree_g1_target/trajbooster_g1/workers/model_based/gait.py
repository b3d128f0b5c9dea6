"""Footstep and ZMP-reference planning of N environments (linear-inverted-pendulum walking).

A step is a double-support phase (the ZMP moves linearly from the old stance sole to the new one) followed by
a single-support phase (ZMP on the stance sole, the other foot swings). Footsteps follow a walking centre
``(x, y, yaw)`` that advances by the command each step: ``yaw' = yaw + vyaw T``, ``c' = c + R(yaw') [vx, vy] T``
(``T`` the step period), and the swing foot lands at ``c' + R(yaw') [0, +-w]`` with the nominal half width
``w``. Whenever a step starts, the plan (the current step and enough future steps to cover the preview horizon,
assuming the command stays) is rebuilt from the latest command, so a command change acts after at most one
step. With a zero command the feet are brought side by side and the robot stops: a final double support
moves the ZMP to the centre of the soles and the gait returns to standing once the CoM reference has settled.
A command that returns while the gait is stopping resumes walking with the slow first double support of a
start (``first_double_support``; with the normal one the CoM drifted out sideways): at the next touchdown
during the stopping step, or at once during the final double support, where the steps go on alternating
from the current ZMP reference (restarting as from standing swung the foot that had just landed, and fell).

Swing foot: height ``H sin^2(pi s)`` (zero vertical speed at lift-off and touch-down), horizontal position
and yaw on a minimum-jerk profile between the ``swing_margin`` ends of the swing, re-solved every period
from the foot's current motion (:mod:`~trajbooster_g1.workers.model_based.swing`) so that a moving landing
keeps the foot acceleration continuous. Landings keep ``min_width``
beside the stance foot (no crossing on lateral steps). A capture step (:meth:`Gaits.steer`) may move the
real landing away from the planned one; the plan (ZMP reference, walking centre) keeps the planned footsteps.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from trajbooster_g1.workers.model_based.swing import quintic_to_rest_batch

_LEFT, _RIGHT = 0, 1


@dataclass(frozen=True)
class GaitParams:
    """Timing and geometry of the gait.

    Attributes:
        dt: Control period (s).
        single_support: Single-support (swing) duration (s).
        double_support: Double-support duration (s).
        first_double_support: Double support of the first step (s): the ZMP leaves the centre of the feet.
        final_double_support: Double support moving the ZMP back to the centre when stopping (s).
        settle: Standing still at the end of walking before the stand controller takes over (s).
        half_width: Lateral distance of each sole centre from the walking centre (m).
        swing_height: Peak swing-foot clearance (m).
        horizon: Preview horizon (samples).
        min_width: Smallest lateral distance between the sole centres at a landing (m).
        max_adjust: Largest capture-step adjustment ``(forward, lateral)`` in the heading frame (m).
        swing_margin: Share of the swing at each end without horizontal foot motion (lift-off, touch-down).
        adjust_filter: Per-tick low-pass factor of the capture-step adjustment (the swing trajectory is
            differentiated twice by the inverse-dynamics feed-forward).
        adjust_until: Swing phase (0-1) after which the landing no longer moves.
        adjust_rate: Largest speed of the capture-step adjustment (m/s), None: unlimited.
        ankle_share: Part of the predicted DCM error ``(forward, lateral)`` left to the ZMP inside the sole
            (m): only the error beyond it moves the landing (a dead zone, the ankles already shift the ZMP).
    """

    dt: float = 0.02
    single_support: float = 0.40
    double_support: float = 0.10
    first_double_support: float = 0.30
    final_double_support: float = 0.30
    settle: float = 0.6
    half_width: float = 0.1185
    swing_height: float = 0.06
    horizon: int = 80
    min_width: float = 0.14
    max_adjust: tuple[float, float] = (0.08, 0.10)
    adjust_filter: float = 0.2
    swing_margin: float = 0.1
    ankle_share: tuple[float, float] = (0.05, 0.02)
    adjust_until: float = 0.85
    adjust_rate: float | None = None

    def ticks(self, seconds: float) -> int:
        """Whole control periods in ``seconds``."""
        return max(1, int(round(seconds / self.dt)))

    @property
    def step_period(self) -> float:
        """Duration of one step (s)."""
        return self.ticks(self.single_support) * self.dt + self.ticks(self.double_support) * self.dt


@dataclass
class Phase:
    """One phase of the plan: ``ticks`` control periods, ZMP from ``zmp0`` to ``zmp1``; a swing when ``swing``
    is a side index, moving that foot from ``start`` to ``target`` (``(x, y, yaw)`` each)."""

    ticks: int
    zmp0: np.ndarray
    zmp1: np.ndarray
    stance: tuple[float, float]
    swing: int | None = None
    start: np.ndarray | None = None
    target: np.ndarray | None = None
    stop: bool = False


def _is_moving(command: np.ndarray) -> bool:
    """Whether a ``(vx, vy, vyaw)`` command asks for any motion."""
    return abs(command[0]) > 1e-6 or abs(command[1]) > 1e-6 or abs(command[2]) > 1e-6


def _ramps(phases: list[Phase]) -> np.ndarray:
    """The ZMP of every tick of ``phases``, each a linear ramp from ``zmp0`` (excluded) to ``zmp1``: the values of
    ``np.linspace(zmp0, zmp1, ticks + 1)[1:]`` per phase, formed for all phases at once (one linspace call per
    phase was half of a re-plan's cost)."""
    ticks = np.array([ph.ticks for ph in phases])
    z0 = np.array([ph.zmp0 for ph in phases], dtype=float)
    z1 = np.array([ph.zmp1 for ph in phases], dtype=float)
    which = np.repeat(np.arange(len(phases)), ticks)
    j = (np.arange(ticks.sum()) - np.repeat(np.cumsum(ticks) - ticks, ticks) + 1.0)[:, None]   # 1 .. ticks
    div = ticks[:, None].astype(float)
    delta = z1 - z0
    step = delta / div
    # linspace's own arithmetic: j * step + start, or (j / div) * delta where a component of the step is zero
    flat = (step == 0).any(axis=1)[which, None]
    out = np.where(flat, (j / div[which]) * delta[which], j * step[which]) + z0[which]
    out[np.cumsum(ticks) - 1] = z1          # each ramp ends exactly on its end point
    return out


def _wrap(a: float) -> float:
    return float((a + np.pi) % (2 * np.pi) - np.pi)


def _wrap_all(a: np.ndarray) -> np.ndarray:
    return (a + np.pi) % (2 * np.pi) - np.pi


class Gaits:
    """Gait state of ``num_envs`` environments, advanced all at once.

    Every environment's state is one row of the arrays below (no row reads another). The tick-by-tick motion
    (phase clock, swing foot, support shares, capture-step steering) runs on whole arrays; only the rare events
    of one environment (a step starting: its re-plan; a phase ending) run per environment, on its own row.

    Args:
        num_envs: Number of environments ``N``.
        params: Gait parameters (shared).

    Attributes:
        feet: ``(N, 2, 3)`` planned ``(x, y, yaw)`` of each sole centre (world); the swing foot's moves.
        center: ``(N, 3)`` walking centre ``(x, y, yaw)`` (world).
        lift: ``(N, 2)`` planned sole height above the floor (m).
        support: ``(N, 2)`` share of each foot in carrying the robot.
        walking: ``(N,)`` True while stepping (or settling after the last step).
        phases: Per environment, the plan's phases still ahead, the current one first.
        tick: ``(N,)`` control periods done in the current phase.
        touchdown: ``(N,)`` side whose swing just landed (the caller may re-anchor, see :meth:`transform`,
            then calls :meth:`replan`), -1 for none.
        offset: ``(N, 2, 2)`` capture-step offset of each foot: its real (commanded) sole position minus the
            planned one (world, m). The ZMP / CoM plan keeps the planned footsteps, so a foot placed by
            ``offset`` moves the real ZMP, not the planned one, and the DCM error to the plan shrinks.
    """

    def __init__(self, num_envs: int, params: GaitParams):
        n = num_envs
        self.params = params
        self.feet = np.zeros((n, 2, 3))
        self.center = np.zeros((n, 3))
        self.lift = np.zeros((n, 2))
        self.support = np.full((n, 2), 0.5)
        self.walking = np.zeros(n, bool)
        self.phases: list[list[Phase]] = [[] for _ in range(n)]
        self.tick = np.zeros(n, np.int64)
        self.touchdown = np.full(n, -1, np.int64)
        self.offset = np.zeros((n, 2, 2))
        self._adjust = np.zeros((n, 2))
        self._support0 = np.full((n, 2), 0.5)
        self._next_swing = np.zeros(n, np.int64)
        self._moving = np.zeros(n, bool)
        # ZMP reference of each plan, padded with its last value: (N, L, 2), its length and read position
        self._zmp = np.zeros((n, 1, 2))
        self._zmp_len = np.ones(n, np.int64)
        self._zmp_pos = np.zeros(n, np.int64)
        # the current phase of each environment (phases[i][0]) as arrays; swing -1: a double support
        self._ph_ticks = np.ones(n, np.int64)
        self._ph_swing = np.full(n, -1, np.int64)
        self._ph_stance = np.full((n, 2), 0.5)
        self._ph_start = np.zeros((n, 3))
        self._ph_target = np.zeros((n, 3))
        self._ph_stop = np.zeros(n, bool)
        # horizontal swing-foot state (see swing.py): pose, velocity, acceleration, clock and motion window (s)
        self._sw_pos = np.zeros((n, 3))
        self._sw_vel = np.zeros((n, 3))
        self._sw_acc = np.zeros((n, 3))
        self._sw_time = np.zeros(n)
        self._sw_begin = np.zeros(n)
        self._sw_end = np.zeros(n)

    @property
    def num_envs(self) -> int:
        """Number of environments."""
        return len(self.walking)

    def stand(self, env: int, feet: np.ndarray) -> None:
        """Put environment ``env`` in a standing gait with soles at ``feet`` ``(2, 3)`` = ``(x, y, yaw)``."""
        self.feet[env] = np.asarray(feet, dtype=float)
        self.center[env] = self._centre_of_feet(env)
        self.lift[env] = 0.0
        self.support[env] = 0.5
        self.walking[env] = False
        self.phases[env] = []
        self.tick[env] = 0
        self.touchdown[env] = -1
        self.offset[env] = 0.0
        self._adjust[env] = 0.0
        self._support0[env] = 0.5
        self._next_swing[env] = 0
        self._moving[env] = False
        self._zmp[env] = 0.0
        self._zmp_len[env] = 1
        self._zmp_pos[env] = 0
        self._ph_ticks[env], self._ph_swing[env], self._ph_stop[env] = 1, -1, False
        self._sw_time[env] = 0.0

    def _centre_of_feet(self, env: int) -> np.ndarray:
        feet = self.feet[env]
        yaw = float(np.arctan2(np.sin(feet[:, 2]).sum(), np.cos(feet[:, 2]).sum()))
        return np.array([*feet[:, :2].mean(axis=0), yaw])

    # planning (one environment at a time: once per step) ------------------------------------------
    # In plain floats: a plan is a few steps of 3-vector geometry, and numpy's per-call cost on such small
    # arrays was most of a re-plan (which every environment makes at every touchdown).
    def _aligned(self, feet: list[list[float]], cx: float, cy: float, cyaw: float) -> bool:
        """Both soles within 1 cm / 0.02 rad of their nominal poses beside the centre ``(cx, cy, cyaw)``."""
        c, s = math.cos(cyaw), math.sin(cyaw)
        for side in (_LEFT, _RIGHT):
            w = self.params.half_width if side == _LEFT else -self.params.half_width
            dx, dy = feet[side][0] - (cx + -s * w), feet[side][1] - (cy + c * w)
            if math.hypot(dx, dy) > 0.01 or abs(_wrap(feet[side][2] - cyaw)) > 0.02:
                return False
        return True

    def planned_feet(self, env: int) -> np.ndarray:
        """``(2, 3)`` planned ``(x, y, yaw)`` of env ``env``'s soles: :attr:`feet` less the capture-step
        :attr:`offset`."""
        feet = self.feet[env].copy()
        feet[:, :2] -= self.offset[env]
        return feet

    def _plan(self, env: int, command: np.ndarray, first_swing: int, first: bool, slow_start: bool = False,
              zmp_from: np.ndarray | None = None) -> None:
        """Rebuild env ``env``'s phases from its planned feet / centre (a step starts now); ``slow_start``: the
        first double support takes ``first_double_support`` (also when not starting from standing);
        ``zmp_from``: where the first double support takes the ZMP from (default: the centre of the feet when
        ``first``, else the foot about to swing)."""
        p = self.params
        single, double, first_double = p.ticks(p.single_support), p.ticks(p.double_support), \
            p.ticks(p.first_double_support)
        length = p.horizon + p.ticks(p.step_period)
        feet = self.planned_feet(env).tolist()
        cx, cy, cyaw = self.center[env].tolist()
        vx, vy, vyaw = (float(v) for v in command[:3])
        moving = abs(vx) > 1e-6 or abs(vy) > 1e-6 or abs(vyaw) > 1e-6
        t_step = p.step_period
        if zmp_from is not None:
            zmp_prev = np.array(zmp_from, dtype=float)
        elif first:
            zmp_prev = np.array([(feet[0][0] + feet[1][0]) / 2, (feet[0][1] + feet[1][1]) / 2])
        else:
            zmp_prev = np.array(feet[first_swing][:2])
        swing = first_swing
        phases: list[Phase] = []
        total = 0
        while total < length:
            if not moving and self._aligned(feet, cx, cy, cyaw):
                mid = np.array([(feet[0][0] + feet[1][0]) / 2, (feet[0][1] + feet[1][1]) / 2])
                phases.append(Phase(p.ticks(p.final_double_support), zmp_prev, mid, (0.5, 0.5), stop=True))
                phases.append(Phase(p.ticks(p.settle), mid, mid, (0.5, 0.5), stop=True))
                break
            stance = 1 - swing
            zmp_st = np.array(feet[stance][:2])
            ds = first_double if (first or slow_start) and not phases else double
            share = (1.0, 0.0) if stance == _LEFT else (0.0, 1.0)
            phases.append(Phase(ds, zmp_prev, zmp_st, share))
            # The centre moves along the heading it has at the end of the step. The commanded velocity is in
            # the pelvis heading frame, and the pelvis (mean of the two soles' yaws) turns ahead of the centre
            # path: with the mid-step heading, (vx, vy, vyaw) = (0.2, 0.1, 0.3) achieved vy 0.078 (measured,
            # g1_walking), with the end-of-step heading 0.097.
            cyaw = cyaw + vyaw * t_step
            c, s = math.cos(cyaw), math.sin(cyaw)
            dx, dy = vx * t_step, vy * t_step
            cx, cy = cx + (c * dx + -s * dy), cy + (s * dx + c * dy)
            w = p.half_width if swing == _LEFT else -p.half_width
            tx, ty = _keep_width((cx + -s * w, cy + c * w), feet[stance], swing, cyaw, p.min_width)   # no crossing
            start = self.feet[env, swing].copy() if len(phases) == 1 else np.array(feet[swing])
            phases.append(Phase(single, zmp_st, zmp_st, share, swing, start, np.array([tx, ty, cyaw])))
            feet[swing] = [tx, ty, cyaw]
            zmp_prev = zmp_st
            total += ds + single
            swing = stance
        self.phases[env] = phases
        self.tick[env] = 0
        tail = np.repeat(phases[-1].zmp1[None], p.horizon + 1, axis=0)
        zmp = np.concatenate([_ramps(phases), tail])
        if len(zmp) > self._zmp.shape[1]:   # a longer plan than any before: widen every row's buffer
            grown = np.zeros((self.num_envs, len(zmp), 2))
            grown[:, :self._zmp.shape[1]] = self._zmp
            grown[:, self._zmp.shape[1]:] = self._zmp[:, -1:]
            self._zmp = grown
        self._zmp[env, :len(zmp)] = zmp
        self._zmp[env, len(zmp):] = zmp[-1]
        self._zmp_len[env] = len(zmp)
        self._zmp_pos[env] = 0
        self._load(env)

    def _load(self, env: int) -> None:
        """Copy env ``env``'s current phase (``phases[env][0]``) into the phase arrays."""
        ph = self.phases[env][0]
        self._ph_ticks[env] = ph.ticks
        self._ph_stance[env] = ph.stance
        self._ph_stop[env] = ph.stop
        if ph.swing is None:
            self._ph_swing[env] = -1
        else:
            self._ph_swing[env] = ph.swing
            self._ph_start[env] = ph.start
            self._ph_target[env] = ph.target

    def start(self, env: int, command: np.ndarray) -> None:
        """Begin walking env ``env`` with ``command`` ``(vx, vy, vyaw)`` from standing."""
        self.offset[env] = 0.0
        self.center[env] = self._centre_of_feet(env)
        # Swing first the foot on the side the robot moves / turns towards.
        lateral = command[1] if abs(command[1]) > 1e-6 else command[2]
        self.walking[env] = True
        self._moving[env] = True
        self._plan(env, command, _RIGHT if lateral < 0 else _LEFT, first=True)

    def replan(self, env: int, command: np.ndarray) -> None:
        """Plan env ``env``'s next steps after a touchdown (:attr:`touchdown` is the side that landed)."""
        self.touchdown[env] = -1
        moving = _is_moving(command)
        self._plan(env, command, int(self._next_swing[env]), first=False,
                   slow_start=moving and not self._moving[env])
        self._moving[env] = moving

    # stepping (all environments at once) ----------------------------------------------------------
    def advance(self, command: np.ndarray) -> None:
        """Move every environment one control period along its plan (re-planning where a step starts).

        Args:
            command: ``(N, 3)`` ``(vx, vy, vyaw)`` per environment.
        """
        for i in np.flatnonzero(self.touchdown >= 0):   # the caller did not re-plan after the last touchdown
            self.replan(i, command[i])
        moving = (np.abs(command) > 1e-6).any(axis=1)
        idle = ~self.walking | (moving & self._ph_stop)
        for i in np.flatnonzero(idle & moving):
            if self.walking[i]:   # the command is back while stopping: keep alternating, from the current ZMP
                self._moving[i] = True
                pos = min(int(self._zmp_pos[i]), int(self._zmp_len[i]) - 1)
                self._plan(i, command[i], int(self._next_swing[i]), first=False, slow_start=True,
                           zmp_from=self._zmp[i, pos].copy())
            else:
                self.start(i, command[i])
        act = np.flatnonzero(~idle | moving)
        if not len(act):
            return
        first = act[self.tick[act] == 0]
        self._support0[first] = self.support[first]
        self.tick[act] += 1
        self._zmp_pos[act] += 1
        a = self.tick[act] / self._ph_ticks[act]
        swinging = self._ph_swing[act] >= 0
        s, a_s = act[swinging], a[swinging]
        if len(s):
            self._advance_swings(s, a_s)
        d, a_d = act[~swinging], a[~swinging][:, None]
        if len(d):   # double support: the weight moves onto the new stance foot (or both when stopping)
            self.support[d] = (1 - a_d) * self._support0[d] + a_d * self._ph_stance[d]
        for i in act[self.tick[act] >= self._ph_ticks[act]]:
            self._end_phase(i)

    def _advance_swings(self, s: np.ndarray, a: np.ndarray) -> None:
        """Swing feet of envs ``s`` (phase fractions ``a``): horizontal min-jerk path, ``H sin^2`` lift."""
        p = self.params
        side = self._ph_swing[s]
        new = s[self.tick[s] == 1]
        if len(new):   # lift-off: the horizontal path starts at the phase's start pose
            span = self._ph_ticks[new] * p.dt
            self._sw_begin[new] = p.swing_margin * span
            self._sw_end[new] = (1.0 - p.swing_margin) * span
            self._sw_time[new] = 0.0
            self._sw_pos[new] = self._ph_start[new]
            self._sw_vel[new] = 0.0
            self._sw_acc[new] = 0.0
        landing = self._landing(s)
        start_yaw = self._ph_start[s, 2]
        landing[:, 2] = start_yaw + _wrap_all(landing[:, 2] - start_yaw)
        t0 = np.maximum(self._sw_time[s], self._sw_begin[s])
        self._sw_time[s] += p.dt
        t1 = np.minimum(self._sw_time[s], self._sw_end[s])
        move = t1 > t0
        if move.any():
            m = s[move]
            self._sw_pos[m], self._sw_vel[m], self._sw_acc[m] = quintic_to_rest_batch(
                self._sw_pos[m], self._sw_vel[m], self._sw_acc[m], landing[move], self._sw_end[m] - t0[move],
                t1[move] - t0[move])
        over = self._sw_time[s] >= self._sw_end[s]
        if over.any():
            o = s[over]
            self._sw_pos[o] = landing[over]
            self._sw_vel[o] = 0.0
            self._sw_acc[o] = 0.0
        self.feet[s, side] = self._sw_pos[s]
        self.lift[s, side] = p.swing_height * np.sin(np.pi * a) ** 2
        self.support[s] = self._ph_stance[s]

    def _end_phase(self, env: int) -> None:
        """Env ``env``'s current phase is over: a swing lands (:attr:`touchdown`), the last phase stands."""
        ph = self.phases[env].pop(0)
        self.tick[env] = 0
        if ph.swing is not None:
            self.feet[env, ph.swing] = self._landing(np.array([env]))[0]
            self.offset[env, ph.swing] = self.feet[env, ph.swing, :2] - ph.target[:2]
            self._adjust[env] = 0.0
            self.lift[env, ph.swing] = 0.0
            self.center[env] = self._next_centre(ph)
            self.touchdown[env] = ph.swing
            self._next_swing[env] = 1 - ph.swing
        elif not self.phases[env]:
            self.walking[env] = False
            self.support[env] = 0.5
        if self.phases[env]:
            self._load(env)

    def swing_left(self) -> np.ndarray:
        """``(N,)`` seconds left in each environment's current swing, NaN outside a swing."""
        swinging = self.walking & (self._ph_swing >= 0)
        return np.where(swinging, (self._ph_ticks - self.tick) * self.params.dt, np.nan)

    def swing_phase(self, env: int) -> tuple[int, float] | None:
        """``(side, remaining seconds)`` of env ``env``'s current swing, None outside a swing."""
        if not self.walking[env] or not self.phases[env] or self._ph_swing[env] < 0:
            return None
        return int(self._ph_swing[env]), float((self._ph_ticks[env] - self.tick[env]) * self.params.dt)

    def steer(self, envs: np.ndarray, offset: np.ndarray) -> None:
        """Move the landing of the current swing of ``envs`` by ``offset`` ``(k, 2)`` (world, m) from its planned
        target (capture-step adjustment): clipped to :attr:`GaitParams.max_adjust` in the heading frame,
        low-passed, frozen late in the swing, and kept at least ``min_width`` beside the stance foot. Envs not
        in a swing are left alone."""
        p = self.params
        envs = np.asarray(envs, dtype=np.int64)
        offset = np.asarray(offset, dtype=float)
        keep = (self.walking[envs] & (self._ph_swing[envs] >= 0)
                & (self.tick[envs] <= p.adjust_until * self._ph_ticks[envs]))
        e, off = envs[keep], offset[keep]
        if not len(e):
            return
        yaw = self._ph_target[e, 2]
        c, s = np.cos(yaw), np.sin(yaw)
        ox, oy = off[:, 0], off[:, 1]
        local = np.stack([c * ox + s * oy, -s * ox + c * oy], axis=1)       # heading frame of the landing
        share, limit = np.asarray(p.ankle_share), np.asarray(p.max_adjust)
        local -= np.clip(local, -share, share)                                # the ankles take the rest
        local = np.clip(local, -limit, limit)
        lx, ly = local[:, 0], local[:, 1]
        step = p.adjust_filter * (np.stack([c * lx - s * ly, s * lx + c * ly], axis=1) - self._adjust[e])
        if p.adjust_rate is not None:   # the re-aimed swing still accelerates ~ change / remaining time^2
            norm = np.hypot(step[:, 0], step[:, 1])
            step *= np.minimum(1.0, p.adjust_rate * p.dt / np.maximum(norm, 1e-12))[:, None]
        self._adjust[e] = self._adjust[e] + step

    def _landing(self, envs: np.ndarray) -> np.ndarray:
        """``(k, 3)`` real landing poses of the current swings of ``envs``: the planned targets moved by the
        adjustment, beside the stance feet."""
        side = self._ph_swing[envs]
        target = self._ph_target[envs]
        stance = self.feet[envs, 1 - side]
        out = np.empty((len(envs), 3))
        out[:, :2] = _keep_width_all(target[:, :2] + self._adjust[envs], stance, side, target[:, 2],
                                     self.params.min_width)
        out[:, 2] = target[:, 2]
        return out

    def transform(self, env: int, rot: np.ndarray, shift: np.ndarray) -> None:
        """Apply the planar rigid motion ``p -> rot p + shift`` (``rot`` ``(2, 2)``) to env ``env``'s feet and
        centre."""
        dyaw = float(np.arctan2(rot[1, 0], rot[0, 0]))
        for arr in (self.feet[env], self.center[env][None]):
            arr[:, :2] = arr[:, :2] @ rot.T + shift
            arr[:, 2] += dyaw
        self.offset[env] = self.offset[env] @ rot.T

    def _next_centre(self, ph: Phase) -> np.ndarray:
        x, y, yaw = ph.target.tolist()
        w = self.params.half_width if ph.swing == _LEFT else -self.params.half_width
        return np.array([x - -math.sin(yaw) * w, y - math.cos(yaw) * w, yaw])

    def zmp_preview(self, env: int) -> np.ndarray:
        """``(horizon, 2)`` ZMP reference of env ``env`` for the next ``horizon`` control periods (world, m)."""
        pos = int(self._zmp_pos[env])
        return self._zmp[env, pos:min(pos + self.params.horizon, int(self._zmp_len[env]))].copy()

    def zmp_previews(self, envs: np.ndarray) -> np.ndarray:
        """``(k, horizon, 2)`` ZMP references of ``envs`` (each read within its own plan, which always holds
        ``horizon`` values past its read position)."""
        idx = self._zmp_pos[envs, None] + np.arange(self.params.horizon)
        return self._zmp[np.asarray(envs)[:, None], idx]


def _keep_width(xy, stance, swing: int, yaw: float, min_width: float) -> tuple[float, float]:
    """Move a swing landing ``xy`` so that it stays at least ``min_width`` beside the stance foot (plain floats)."""
    c, s = math.cos(yaw), math.sin(yaw)
    sx, sy = float(stance[0]), float(stance[1])
    dx, dy = float(xy[0]) - sx, float(xy[1]) - sy
    rx, ry = c * dx + s * dy, -s * dx + c * dy           # R(yaw)^T (xy - stance)
    side = 1.0 if swing == _LEFT else -1.0
    ry = side * max(side * ry, min_width)
    return sx + (c * rx + -s * ry), sy + (s * rx + c * ry)


def _keep_width_all(xy: np.ndarray, stance: np.ndarray, swing: np.ndarray, yaw: np.ndarray,
                    min_width: float) -> np.ndarray:
    """:func:`_keep_width` of ``k`` landings: ``xy`` ``(k, 2)``, ``stance`` ``(k, >=2)``, ``swing`` / ``yaw``
    ``(k,)``."""
    c, s = np.cos(yaw), np.sin(yaw)
    sx, sy = stance[:, 0], stance[:, 1]
    dx, dy = xy[:, 0] - sx, xy[:, 1] - sy
    rx, ry = c * dx + s * dy, -s * dx + c * dy
    side = np.where(swing == _LEFT, 1.0, -1.0)
    ry = side * np.maximum(side * ry, min_width)
    return np.stack([sx + (c * rx + -s * ry), sy + (s * rx + c * ry)], axis=1)


class EnvGait:
    """The gait of one environment: a one-row :class:`Gaits` with the per-environment interface (tools, tests).

    Attributes mirror one row of :class:`Gaits`: ``feet`` ``(2, 3)``, ``center`` ``(3,)``, ``lift`` /
    ``support`` ``(2,)`` and ``offset`` ``(2, 2)`` are views of it; ``touchdown`` is the landed side or None.
    """

    def __init__(self, params: GaitParams, feet: np.ndarray):
        self._g = Gaits(1, params)
        self._g.stand(0, feet)

    @classmethod
    def standing(cls, params: GaitParams, feet: np.ndarray) -> EnvGait:
        """A standing gait with soles at ``feet`` ``(2, 3)`` = ``(x, y, yaw)``."""
        return cls(params, feet)

    params = property(lambda self: self._g.params)
    feet = property(lambda self: self._g.feet[0])
    center = property(lambda self: self._g.center[0])
    lift = property(lambda self: self._g.lift[0])
    support = property(lambda self: self._g.support[0])
    offset = property(lambda self: self._g.offset[0])
    _adjust = property(lambda self: self._g._adjust[0])
    phases = property(lambda self: self._g.phases[0])
    walking = property(lambda self: bool(self._g.walking[0]))
    tick = property(lambda self: int(self._g.tick[0]))

    @property
    def touchdown(self) -> int | None:
        """Side whose swing just landed, None when none did."""
        t = int(self._g.touchdown[0])
        return None if t < 0 else t

    def planned_feet(self) -> np.ndarray:
        """``(2, 3)`` planned ``(x, y, yaw)`` of the soles (see :meth:`Gaits.planned_feet`)."""
        return self._g.planned_feet(0)

    def start(self, command: np.ndarray) -> None:
        """Begin walking with ``command`` ``(vx, vy, vyaw)`` from standing."""
        self._g.start(0, np.asarray(command, dtype=float))

    def advance(self, command: np.ndarray) -> None:
        """Move one control period along the plan."""
        self._g.advance(np.asarray(command, dtype=float).reshape(1, 3))

    def replan(self, command: np.ndarray) -> None:
        """Plan the next steps after a touchdown."""
        self._g.replan(0, np.asarray(command, dtype=float))

    def swing_phase(self) -> tuple[int, float] | None:
        """``(side, remaining seconds)`` of the current swing, None outside a swing."""
        return self._g.swing_phase(0)

    def steer(self, offset: np.ndarray) -> None:
        """Capture-step adjustment of the current swing's landing (see :meth:`Gaits.steer`)."""
        self._g.steer(np.zeros(1, np.int64), np.asarray(offset, dtype=float).reshape(1, 2))

    def transform(self, rot: np.ndarray, shift: np.ndarray) -> None:
        """Planar rigid motion of the feet and centre (see :meth:`Gaits.transform`)."""
        self._g.transform(0, rot, shift)

    def zmp_preview(self) -> np.ndarray:
        """``(horizon, 2)`` ZMP reference for the next ``horizon`` control periods (world, m)."""
        return self._g.zmp_preview(0)
