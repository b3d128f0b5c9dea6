"""Footstep and ZMP-reference planning of one environment (linear-inverted-pendulum walking).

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
beside the stance foot (no crossing on lateral steps). A capture step (:meth:`EnvGait.steer`) may move the
real landing away from the planned one; the plan (ZMP reference, walking centre) keeps the planned footsteps.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from trajbooster_g1.workers.model_based.swing import SwingPath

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


def _rot2(yaw: float) -> np.ndarray:
    c, s = np.cos(yaw), np.sin(yaw)
    return np.array([[c, -s], [s, c]])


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


@dataclass
class EnvGait:
    """Gait state of one environment.

    Attributes:
        params: Gait parameters.
        feet: ``(2, 3)`` planned ``(x, y, yaw)`` of each sole centre (world); the swing foot's moves.
        lift: ``(2,)`` planned sole height above the floor (m).
        support: ``(2,)`` share of each foot in carrying the robot.
        walking: True while stepping (or settling after the last step).
        offset: ``(2, 2)`` capture-step offset of each foot: its real (commanded) sole position minus the
            planned one (world, m). The ZMP / CoM plan keeps the planned footsteps, so a foot placed by
            ``offset`` moves the real ZMP, not the planned one, and the DCM error to the plan shrinks.
    """

    params: GaitParams
    feet: np.ndarray
    center: np.ndarray = field(default_factory=lambda: np.zeros(3))
    lift: np.ndarray = field(default_factory=lambda: np.zeros(2))
    support: np.ndarray = field(default_factory=lambda: np.full(2, 0.5))
    walking: bool = False
    phases: list[Phase] = field(default_factory=list)
    tick: int = 0
    _zmp: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    _zmp_pos: int = 0
    _support0: np.ndarray = field(default_factory=lambda: np.full(2, 0.5))
    touchdown: int | None = None
    offset: np.ndarray = field(default_factory=lambda: np.zeros((2, 2)))
    _adjust: np.ndarray = field(default_factory=lambda: np.zeros(2))
    _next_swing: int = 0
    _swing: SwingPath | None = None
    _moving: bool = False

    @classmethod
    def standing(cls, params: GaitParams, feet: np.ndarray) -> EnvGait:
        """A standing gait with soles at ``feet`` ``(2, 3)`` = ``(x, y, yaw)``."""
        g = cls(params, np.array(feet, dtype=float))
        g.center = g._centre_of_feet()
        return g

    def _centre_of_feet(self) -> np.ndarray:
        yaw = float(np.arctan2(np.sin(self.feet[:, 2]).sum(), np.cos(self.feet[:, 2]).sum()))
        return np.array([*self.feet[:, :2].mean(axis=0), yaw])

    # planning ------------------------------------------------------------------------------------
    def _nominal(self, center: np.ndarray, side: int) -> np.ndarray:
        off = _rot2(center[2]) @ np.array([0.0, self.params.half_width if side == _LEFT else -self.params.half_width])
        return np.array([center[0] + off[0], center[1] + off[1], center[2]])

    def _aligned(self, feet: np.ndarray, center: np.ndarray) -> bool:
        for s in (_LEFT, _RIGHT):
            d = feet[s] - self._nominal(center, s)
            if np.hypot(d[0], d[1]) > 0.01 or abs(_wrap(d[2])) > 0.02:
                return False
        return True

    def planned_feet(self) -> np.ndarray:
        """``(2, 3)`` planned ``(x, y, yaw)`` of the soles: :attr:`feet` less the capture-step :attr:`offset`."""
        feet = self.feet.copy()
        feet[:, :2] -= self.offset
        return feet

    def _plan(self, command: np.ndarray, first_swing: int, first: bool, slow_start: bool = False,
              zmp_from: np.ndarray | None = None) -> None:
        """Rebuild the phases from the planned feet / centre (a step starts now); ``slow_start``: the first
        double support takes ``first_double_support`` (also when not starting from standing); ``zmp_from``:
        where the first double support takes the ZMP from (default: the centre of the feet when ``first``,
        else the foot about to swing)."""
        p = self.params
        feet, center = self.planned_feet(), self.center.copy()
        moving = _is_moving(command)
        t_step = p.step_period
        zmp_prev = feet[:, :2].mean(axis=0) if first else feet[first_swing, :2].copy()
        if zmp_from is not None:
            zmp_prev = np.array(zmp_from, dtype=float)
        swing = first_swing
        phases: list[Phase] = []
        total = 0
        while total < p.horizon + p.ticks(p.step_period):
            if not moving and self._aligned(feet, center):
                mid = feet[:, :2].mean(axis=0)
                phases.append(Phase(p.ticks(p.final_double_support), zmp_prev, mid, (0.5, 0.5), stop=True))
                phases.append(Phase(p.ticks(p.settle), mid, mid, (0.5, 0.5), stop=True))
                break
            stance = 1 - swing
            zmp_st = feet[stance, :2].copy()
            ds = p.ticks(p.first_double_support if (first or slow_start) and not phases else p.double_support)
            share = (1.0, 0.0) if stance == _LEFT else (0.0, 1.0)
            phases.append(Phase(ds, zmp_prev, zmp_st, share))
            # The centre moves along the heading it has at the end of the step. The commanded velocity is in
            # the pelvis heading frame, and the pelvis (mean of the two soles' yaws) turns ahead of the centre
            # path: with the mid-step heading, (vx, vy, vyaw) = (0.2, 0.1, 0.3) achieved vy 0.078 (measured,
            # g1_walking), with the end-of-step heading 0.097.
            rot = _rot2(center[2] + command[2] * t_step)
            center = np.array([*(center[:2] + rot @ (command[:2] * t_step)), center[2] + command[2] * t_step])
            target = self._nominal(center, swing)
            target[:2] = self._keep_width(target[:2], feet[stance], swing, center[2])   # no crossing
            start = self.feet[swing].copy() if not phases[:-1] else feet[swing].copy()
            phases.append(Phase(p.ticks(p.single_support), zmp_st, zmp_st, share, swing, start, target))
            feet[swing] = target
            zmp_prev = zmp_st
            total += ds + p.ticks(p.single_support)
            swing = stance
        self.phases = phases
        self.tick = 0
        tail = np.repeat(phases[-1].zmp1[None], p.horizon + 1, axis=0)
        self._zmp = np.concatenate([_ramps(phases), tail])
        self._zmp_pos = 0

    def start(self, command: np.ndarray) -> None:
        """Begin walking with ``command`` ``(vx, vy, vyaw)`` from standing."""
        self.offset[:] = 0.0
        self.center = self._centre_of_feet()
        # Swing first the foot on the side the robot moves / turns towards.
        lateral = command[1] if abs(command[1]) > 1e-6 else command[2]
        self.walking = True
        self._moving = True
        self._plan(command, _RIGHT if lateral < 0 else _LEFT, first=True)

    # stepping ------------------------------------------------------------------------------------
    def advance(self, command: np.ndarray) -> None:
        """Move one control period along the plan (re-planning when a step starts)."""
        if self.touchdown is not None:  # the caller did not re-plan after the last touchdown
            self.replan(command)
        moving = _is_moving(command)
        if not self.walking or (moving and self.phases[0].stop):
            if not moving:
                return
            if self.walking:   # the command is back while stopping: keep alternating, from the current ZMP
                self._moving = True
                self._plan(command, self._next_swing, first=False, slow_start=True,
                           zmp_from=self._zmp[min(self._zmp_pos, len(self._zmp) - 1)])
            else:
                self.start(command)
        ph = self.phases[0]
        if self.tick == 0:
            self._support0 = self.support.copy()
        self.tick += 1
        self._zmp_pos += 1
        a = self.tick / ph.ticks
        if ph.swing is not None:
            if self.tick == 1:
                m, span = self.params.swing_margin, ph.ticks * self.params.dt
                self._swing = SwingPath(ph.start, m * span, (1.0 - m) * span)
            landing = self._landing(ph)
            landing[2] = ph.start[2] + _wrap(landing[2] - ph.start[2])
            self.feet[ph.swing] = self._swing.advance(self.params.dt, landing)
            self.lift[ph.swing] = self.params.swing_height * np.sin(np.pi * a) ** 2
            self.support = np.array(ph.stance, dtype=float)
        else:  # double support: the weight moves onto the new stance foot (or both when stopping)
            self.support = (1 - a) * self._support0 + a * np.array(ph.stance)
        if self.tick < ph.ticks:
            return
        self.phases.pop(0)
        self.tick = 0
        if ph.swing is not None:
            self.feet[ph.swing] = self._landing(ph)
            self.offset[ph.swing] = self.feet[ph.swing, :2] - ph.target[:2]
            self._adjust = np.zeros(2)
            self.lift[ph.swing] = 0.0
            self.center = self._next_centre(ph)
            self.touchdown = ph.swing       # the caller may re-anchor (see transform), then calls replan
            self._next_swing = 1 - ph.swing
        elif not self.phases:
            self.walking = False
            self.support = np.full(2, 0.5)

    def swing_phase(self) -> tuple[int, float] | None:
        """``(side, remaining seconds)`` of the current swing, None outside a swing."""
        if not self.walking or not self.phases or self.phases[0].swing is None:
            return None
        ph = self.phases[0]
        return ph.swing, (ph.ticks - self.tick) * self.params.dt

    def steer(self, offset: np.ndarray) -> None:
        """Move the landing of the current swing by ``offset`` ``(2,)`` (world, m) from its planned target
        (capture-step adjustment): clipped to :attr:`GaitParams.max_adjust` in the heading frame, low-passed,
        frozen late in the swing, and kept at least ``min_width`` beside the stance foot."""
        if self.swing_phase() is None:
            return
        ph, p = self.phases[0], self.params
        if self.tick > p.adjust_until * ph.ticks:
            return
        # plain floats (2-vectors, once per env and control period: numpy's call overhead dominated)
        c, s = math.cos(ph.target[2]), math.sin(ph.target[2])
        ox, oy = float(offset[0]), float(offset[1])
        local = [c * ox + s * oy, -s * ox + c * oy]                       # heading frame of the landing
        for k in range(2):
            local[k] -= min(max(local[k], -p.ankle_share[k]), p.ankle_share[k])   # the ankles take the rest
            local[k] = min(max(local[k], -p.max_adjust[k]), p.max_adjust[k])
        lx, ly = local
        step = p.adjust_filter * (np.array([c * lx - s * ly, s * lx + c * ly]) - self._adjust)
        if p.adjust_rate is not None:   # the re-aimed swing still accelerates ~ change / remaining time^2
            step *= min(1.0, p.adjust_rate * p.dt / max(float(np.hypot(*step)), 1e-12))
        self._adjust = self._adjust + step

    def _landing(self, ph: Phase) -> np.ndarray:
        """Real landing pose of swing ``ph``: the planned target moved by the adjustment, beside the stance."""
        xy = self._keep_width(ph.target[:2] + self._adjust, self.feet[1 - ph.swing], ph.swing, ph.target[2])
        return np.array([xy[0], xy[1], ph.target[2]])

    def replan(self, command: np.ndarray) -> None:
        """Plan the next steps after a touchdown (:attr:`touchdown` is the side that landed)."""
        self.touchdown = None
        moving = _is_moving(command)
        self._plan(command, self._next_swing, first=False, slow_start=moving and not self._moving)
        self._moving = moving

    def _keep_width(self, xy: np.ndarray, stance: np.ndarray, swing: int, yaw: float) -> np.ndarray:
        """Move a swing landing ``xy`` so that it stays at least ``min_width`` beside the stance foot."""
        # plain floats: the 2-vector numpy version cost ~10 us per call, once per env and control period
        c, s = math.cos(yaw), math.sin(yaw)
        sx, sy = float(stance[0]), float(stance[1])
        dx, dy = float(xy[0]) - sx, float(xy[1]) - sy
        rx, ry = c * dx + s * dy, -s * dx + c * dy           # R(yaw)^T (xy - stance)
        side = 1.0 if swing == _LEFT else -1.0
        ry = side * max(side * ry, self.params.min_width)
        return np.array([sx + (c * rx + -s * ry), sy + (s * rx + c * ry)])

    def transform(self, rot: np.ndarray, shift: np.ndarray) -> None:
        """Apply the planar rigid motion ``p -> rot p + shift`` (``rot`` ``(2, 2)``) to the feet and centre."""
        dyaw = float(np.arctan2(rot[1, 0], rot[0, 0]))
        for arr in (self.feet, self.center[None]):
            arr[:, :2] = arr[:, :2] @ rot.T + shift
            arr[:, 2] += dyaw
        self.center = self.center.copy()
        self.offset = self.offset @ rot.T

    def _next_centre(self, ph: Phase) -> np.ndarray:
        off = _rot2(ph.target[2]) @ np.array([0.0, self.params.half_width if ph.swing == _LEFT else
                                              -self.params.half_width])
        return np.array([ph.target[0] - off[0], ph.target[1] - off[1], ph.target[2]])

    def zmp_preview(self) -> np.ndarray:
        """``(horizon, 2)`` ZMP reference for the next ``horizon`` control periods (world, m)."""
        h = self.params.horizon
        return self._zmp[self._zmp_pos:self._zmp_pos + h]
