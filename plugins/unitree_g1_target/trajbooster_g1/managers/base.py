"""The manager interface: wrist references and body state -> base command ``[vx, vy, vyaw, h]``.

A manager is a component of the plugin kind ``"g1.manager"``. It runs at one rate, ``config.rate_hz``, the
same in training and in retargeting (the reference implementation trained at 10 Hz and played at another
rate; here the rate is part of the manager's own config, so whoever runs it reads it from there). Between
calls the caller holds the last command.

Per call it gets the batched observation of N environments and each environment's control-step index
into its :class:`~trajbooster_g1.retarget.reference.Reference`, and returns an ``(N, 4)`` command in the
worker's units: ``vx``, ``vy`` (m/s, pelvis heading frame), ``vyaw`` (rad/s), ``h`` (pelvis height above the
floor, m), clipped to the worker's :class:`~trajbooster_g1.workers.base.CommandLimits`.
All per-environment state (plans, histories) lives in the manager and is indexed by environment.
"""

from __future__ import annotations

from abc import abstractmethod
from collections.abc import Sequence
from typing import ClassVar

import numpy as np
from pydantic import Field

from trajbooster.core.config import ComponentConfig
from trajbooster.core.interfaces import Component
from trajbooster_g1.retarget.reference import Reference
from trajbooster_g1.sim.observation import Observation
from trajbooster_g1.workers.base import CommandLimits


class ManagerConfigBase(ComponentConfig):
    """Fields every manager config has."""

    rate_hz: float = Field(10.0, gt=0, description="manager rate (Hz), used identically in training and retargeting")
    stand_deadband: tuple[float, float, float] | None = Field(
        None, description="|vx| (m/s), |vy| (m/s), |vyaw| (rad/s): a command whose three velocities are all "
                          "below these is sent with zero velocities, so a walking worker stands instead of "
                          "stepping on the spot. None by default: on 30 s references the walking worker then starts "
                          "and stops more often and falls more (docs/experiments/g1_tracking.md)")


class ManagerBase(Component):
    """Base class of G1 managers (kind ``"g1.manager"``).

    Subclasses implement :meth:`reset` and :meth:`_act`; callers use :meth:`act`.
    """

    kind: ClassVar[str] = "g1.manager"

    def __init__(self, config: ManagerConfigBase):
        super().__init__(config)
        self.limits = CommandLimits()
        self.refs: list[Reference | None] = []

    @property
    def rate_hz(self) -> float:
        """Manager rate (Hz)."""
        return float(self.config.rate_hz)

    def decimation(self, control_dt: float) -> int:
        """Control steps per manager step.

        Raises:
            ValueError: the manager period is not a whole multiple of ``control_dt``.
        """
        n = 1.0 / (self.rate_hz * control_dt)
        if abs(n - round(n)) > 1e-6 or round(n) < 1:
            raise ValueError(f"manager rate {self.rate_hz} Hz is not a whole fraction of the control rate "
                             f"{1.0 / control_dt:g} Hz")
        return int(round(n))

    def reset(self, num_envs: int, env_ids: Sequence[int], refs: Sequence[Reference], obs: Observation,
              limits: CommandLimits) -> None:
        """Start new references in some environments.

        Args:
            num_envs: Total number of environments (state is (re)allocated when it changes).
            env_ids: Environments that start now.
            refs: Their references, one per id.
            obs: Observation of all environments right after their reset.
            limits: The worker's command limits (commands are clipped into them).
        """
        if len(self.refs) != num_envs:
            self.refs = [None] * num_envs
        for i, r in zip(env_ids, refs, strict=True):
            self.refs[i] = r
        self.limits = limits
        self._reset(num_envs, list(env_ids), obs)

    @abstractmethod
    def _reset(self, num_envs: int, env_ids: list[int], obs: Observation) -> None:
        """Clear (or build) per-environment state of ``env_ids``; :attr:`refs` is already set."""

    @abstractmethod
    def _act(self, step: np.ndarray, obs: Observation) -> np.ndarray:
        """``(N, 4)`` raw command for control steps ``step`` ``(N,)``."""

    def act(self, step: np.ndarray, obs: Observation) -> np.ndarray:
        """``(N, 4)`` command ``[vx, vy, vyaw, h]`` clipped to the worker's limits, with zero velocities where
        all three are inside ``config.stand_deadband``.

        Args:
            step: ``(N,)`` control-step index of each environment into its reference.
            obs: Batched observation.
        """
        step = np.asarray(step, dtype=np.int64)
        if step.shape != (obs.num_envs,) or len(self.refs) != obs.num_envs or any(r is None for r in self.refs):
            raise RuntimeError(f"{type(self).__name__}: reset() every one of the {obs.num_envs} environments "
                               f"before act() (got steps of shape {step.shape})")
        cmd = np.asarray(self._act(step, obs), dtype=float)
        if cmd.shape != (obs.num_envs, 4) or not np.all(np.isfinite(cmd)):
            raise RuntimeError(f"{type(self).__name__} returned a command of shape {cmd.shape} (or non-finite)")
        cmd = self.limits.clip(cmd)
        band = self.config.stand_deadband
        if band is not None:
            cmd[np.all(np.abs(cmd[:, :3]) < band, axis=1), :3] = 0.0
        return cmd


def heading(quat_wxyz: np.ndarray) -> np.ndarray:
    """``(...)`` yaw (rad) of the x axis of ``(..., 4)`` wxyz orientations, projected on the floor."""
    w, x, y, z = np.moveaxis(np.asarray(quat_wxyz, float), -1, 0)
    return np.arctan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def wrap_angle(a: np.ndarray) -> np.ndarray:
    """Angles wrapped into ``[-pi, pi)``."""
    return (np.asarray(a) + np.pi) % (2 * np.pi) - np.pi


def stance_xy(obs: Observation) -> np.ndarray:
    """``(N, 2)`` midpoint of the feet (world xy, m): where walking moves the robot, unlike the pelvis, which
    also moves with posture over planted feet."""
    return obs.foot_pos[:, :, :2].mean(axis=1)


def dead_zone(err: np.ndarray | float, band: float) -> np.ndarray | float:
    """``err`` (a vector or a scalar) shortened by ``band`` (zero inside it), keeping its direction."""
    norm = float(np.linalg.norm(err))
    return err * (max(norm - band, 0.0) / norm) if norm > 0 else err
