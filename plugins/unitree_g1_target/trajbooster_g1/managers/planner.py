"""The ``planner`` manager: an offline, privileged base planner over the whole reference.

It sees every environment's full wrist reference at reset and plans a base path ``[x, y, yaw, h]`` on the
control grid so both wrists stay in a comfortable region in front of the pelvis:

* height: the pelvis stays at standing height while the lower wrist target is within ``height_band`` of the
  comfortable wrist height ``h + comfort_dz``; below that it squats so the wrist sits ``height_band`` below
  the comfortable height (clipped to the worker's height range);
* heading: the normal of the line from the right to the left wrist target, followed only once it is more
  than ``yaw_band`` away (a leash, so static tasks do not turn); directions more than 2 rad away (crossed
  hands) are ignored;
* position: the wrist midpoint should sit ``comfort_x`` ahead of the pelvis, followed only beyond
  ``reach_band`` (a leash); the leashes are wide because every step costs balance;
* a task whose wide-leash plan moves the base more than ``move_threshold`` is re-planned with the tight
  ``follow_band`` leash, since the base must walk anyway and a wide leash makes it trail the hands;
* the path is smoothed with a zero-phase Gaussian (``smooth_s``), which also starts motions early;
* with a worker that walks only from some height up (``CommandLimits.walk_height``), the height is raised to
  it wherever the base moves, and position feedback waits while the plan squats, so the command never
  chatters between squatting and walking.

Commands: ``v = R(yaw)^T db/dt (k + velocity_lookahead) + kp_pos R(yaw)^T (b(k) - b_measured)`` in the
heading frame, ``vyaw`` likewise, ``h = h_plan(k + lookahead)``; velocities look further ahead than the
height because a walking worker answers a command after up to one step. The measured base is the feet
midpoint (plus its offset from the plan's start), not the pelvis, which also moves with posture; errors
inside ``pos_deadband`` / ``yaw_deadband`` get no feedback, so a static task stands instead of stepping.
The measurements behind each choice: ``docs/experiments/g1_tracking.md`` (section "The planner").
"""

from __future__ import annotations

import math
from typing import Literal

import numpy as np
from pydantic import Field
from scipy.ndimage import gaussian_filter1d

from trajbooster.core.rotations import to_heading_frame
from trajbooster_g1.managers.base import (
    ManagerBase,
    ManagerConfigBase,
    dead_zone,
    heading,
    stance_xy,
    wrap_angle,
)
from trajbooster_g1.retarget.reference import Reference
from trajbooster_g1.sim.observation import Observation

_MOVING = 0.02
"""Planned speed (m/s or rad/s, any component) above which the base counts as moving."""


class PlannerManagerConfig(ManagerConfigBase):
    """Settings of the offline planner (lengths in m, angles in rad, times in s)."""

    type: Literal["planner"] = "planner"
    comfort_x: float = Field(0.30, description="comfortable forward distance of the wrist midpoint from the pelvis")
    comfort_dz: float = Field(0.12, description="comfortable wrist height above the pelvis")
    height_band: float = Field(0.0, ge=0, description="how far below the comfortable height the arms alone reach")
    reach_band: float = Field(0.15, ge=0, description="horizontal leash of the pelvis to its comfortable spot")
    yaw_band: float = Field(1.0, ge=0, description="heading leash (the waist yaw and the arms cover the rest)")
    smooth_s: float = Field(0.4, ge=0, description="Gaussian smoothing sigma of the plan")
    lookahead_s: float = Field(0.3, ge=0, description="how far ahead height commands look")
    velocity_lookahead_s: float = Field(0.7, ge=0, description="how far ahead velocity commands look (a walking "
                                                               "worker answers a command after up to a step)")
    kp_pos: float = Field(2.0, ge=0, description="position feedback gain (1/s)")
    kp_yaw: float = Field(1.0, ge=0, description="heading feedback gain (1/s)")
    pos_deadband: float = Field(0.05, ge=0, description="position error the feedback ignores (m)")
    yaw_deadband: float = Field(0.1, ge=0, description="heading error the feedback ignores (rad)")
    follow_band: float | None = Field(0.0, ge=0, description="position leash of a task whose wide-leash plan "
                                                          "moves the base (None: keep reach_band)")
    move_threshold: float = Field(0.10, ge=0, description="base travel (m) of the wide-leash plan above which "
                                                          "the task counts as moving")


class PlannerManager(ManagerBase):
    """Offline privileged planner: keeps both wrist targets reachable with a comfortable arm posture."""

    def __init__(self, config: PlannerManagerConfig):
        super().__init__(config)
        self.plans: list[np.ndarray | None] = []
        self.offsets = np.zeros((0, 2))  # plan start minus feet midpoint at reset, per env
        self.dt = 0.02

    def _reset(self, num_envs: int, env_ids: list[int], obs: Observation) -> None:
        if len(self.plans) != num_envs:
            self.plans = [None] * num_envs
            self.offsets = np.zeros((num_envs, 2))
        yaw0 = heading(obs.base_quat)
        for i in env_ids:
            self.plans[i] = self.plan(self.refs[i], obs.base_pos[i, :2], float(yaw0[i]))
            self.offsets[i] = self.plans[i][0, :2] - stance_xy(obs)[i]

    def plan(self, ref: Reference, base_xy: np.ndarray, yaw0: float) -> np.ndarray:
        """``(K, 4)`` base plan ``[x, y, yaw, h]`` for one reference, starting at the measured pelvis."""
        c = self.config
        self.dt = ref.dt
        lo, hi = self.limits.height
        out = self._leashed(ref, base_xy, yaw0, c.reach_band)
        k_steps = out.shape[0]
        if c.follow_band is not None and np.linalg.norm(out[:, :2] - out[0, :2], axis=1).max() > c.move_threshold:
            out = self._leashed(ref, base_xy, yaw0, c.follow_band)
        if c.smooth_s > 0 and k_steps > 1:
            out[:, 2] = np.unwrap(out[:, 2])
            out = gaussian_filter1d(out, c.smooth_s / ref.dt, axis=0, mode="nearest")
            out[:, 3] = np.clip(out[:, 3], lo, hi)
        walk_h = self.limits.walk_height
        if walk_h is not None and k_steps > 1:
            speed = np.abs(np.gradient(out[:, :3], ref.dt, axis=0)).max(axis=1)
            moving = speed > _MOVING
            reach = int(round((max(c.lookahead_s, c.velocity_lookahead_s) + 2 * c.smooth_s) / ref.dt))
            if moving.any() and reach > 0:
                moving = np.convolve(moving, np.ones(2 * reach + 1), mode="same") > 0
            if moving.any():
                h = np.where(moving, np.maximum(out[:, 3], walk_h), out[:, 3])
                if c.smooth_s > 0:
                    h = gaussian_filter1d(h, c.smooth_s / ref.dt, mode="nearest")
                out[:, 3] = np.clip(np.where(moving, np.maximum(h, walk_h), h), lo, hi)
        return out

    def _leashed(self, ref: Reference, base_xy: np.ndarray, yaw0: float, reach_band: float) -> np.ndarray:
        """The unsmoothed plan: heading and position follow the wrists on the ``yaw_band`` / ``reach_band``
        leashes.

        What does not depend on the leashed state (hand line direction, wrist midpoint, height) is computed
        for all steps at once; the leash recursion itself runs on Python floats, whose arithmetic is the same
        IEEE double arithmetic as numpy's (one reference step costs ~3 us instead of ~50 us with small arrays).
        """
        c = self.config
        lo, hi = self.limits.height
        pos = ref.pos
        side = pos[:, 0, :2] - pos[:, 1, :2]
        has_line = (np.linalg.norm(side, axis=1) > 1e-3).tolist()
        yaw_des = np.arctan2(-side[:, 0], side[:, 1]).tolist()
        mid = pos[:, :, :2].mean(1).tolist()
        h = np.clip(np.minimum(hi, pos[:, :, 2].min(1) - c.comfort_dz + c.height_band), lo, hi)
        xyyaw = np.empty((pos.shape[0], 3))
        bx, by = (float(v) for v in base_xy)
        yaw = float(yaw0)
        cos, sin = math.cos(yaw), math.sin(yaw)
        for k in range(pos.shape[0]):
            if has_line[k]:
                err = (yaw_des[k] - yaw + math.pi) % (2 * math.pi) - math.pi   # wrap_angle
                if c.yaw_band < abs(err) < 2.0:  # ignore crossed hands (a flipped hand line)
                    yaw = yaw + err - math.copysign(c.yaw_band, err)
                    cos, sin = math.cos(yaw), math.sin(yaw)
            dx = mid[k][0] - c.comfort_x * cos - bx
            dy = mid[k][1] - c.comfort_x * sin - by
            dist = math.sqrt(dx * dx + dy * dy)
            if dist > reach_band:
                f = 1.0 - reach_band / dist
                bx, by = bx + dx * f, by + dy * f
            xyyaw[k] = (bx, by, yaw)
        return np.column_stack([xyyaw, h])

    def _act(self, step: np.ndarray, obs: Observation) -> np.ndarray:
        c = self.config
        n = obs.num_envs
        cmd = np.empty((n, 4))
        yaw_m = heading(obs.base_quat)
        base_m = stance_xy(obs) + self.offsets
        la = int(round(c.lookahead_s / self.dt))
        lv = int(round(c.velocity_lookahead_s / self.dt))
        for i in range(n):
            p = self.plans[i]
            k = min(int(step[i]), p.shape[0] - 1)
            ka = min(k + la, p.shape[0] - 1)
            kv = min(k + lv, p.shape[0] - 1)
            k0, k1 = max(kv - 1, 0), min(kv + 1, p.shape[0] - 1)
            vel = (p[k1] - p[k0]) / (max(k1 - k0, 1) * self.dt)
            err_xy = dead_zone(p[k, :2] - base_m[i], c.pos_deadband)
            v = to_heading_frame(vel[:2] + c.kp_pos * err_xy, yaw_m[i])
            vyaw = vel[2] + c.kp_yaw * dead_zone(wrap_angle(p[k, 2] - yaw_m[i]), c.yaw_deadband)
            if self.limits.walk_height is not None and p[ka, 3] < self.limits.walk_height:
                v, vyaw = np.zeros(2), 0.0  # squatting: no stepping until the plan rises to walking height
            cmd[i] = (v[0], v[1], vyaw, p[ka, 3])
        return cmd
