"""The worker interface: a lower-body controller turning base commands into leg joint targets.

A worker is a component of the plugin kind ``"g1.worker"`` (declared by this plugin's registration hook),
built as ``cls(config)``. Per control step it gets the batched :class:`~trajbooster_g1.sim.Observation`
of N environments and an ``(N, 4)`` command ``[vx, vy, vyaw, h]`` and returns PD position targets for
the 12 leg joints (plus optional feed-forward torques). All per-environment state (histories, filters,
integrators) lives in the worker and is indexed by environment; :meth:`WorkerBase.reset` clears it.

Command units: ``vx``, ``vy`` in m/s in the pelvis heading frame (x forward, y left), ``vyaw`` in rad/s,
``h`` the commanded pelvis height above the floor in m.

Capabilities: ``"walk"`` (non-zero vx / vy), ``"turn"`` (non-zero vyaw), ``"squat"`` (h below the standing
height). A worker's :attr:`WorkerBase.command_limits` must be consistent with them: a worker without
``"walk"`` has vx and vy limits ``(0, 0)``, and so on. :meth:`WorkerBase.check_command` raises
:class:`CommandError` for a command outside the limits, naming the field, the value, the environment and
the missing capability.
"""

from __future__ import annotations

from abc import abstractmethod
from collections.abc import Sequence
from dataclasses import dataclass
from typing import ClassVar, NamedTuple

import numpy as np

from trajbooster.core.interfaces import Component
from trajbooster_g1.robot import names
from trajbooster_g1.sim.observation import Observation

COMMAND_NAMES = ("vx", "vy", "vyaw", "height")
"""Column names of a worker command."""

_CAPABILITY_OF = {"vx": "walk", "vy": "walk", "vyaw": "turn", "height": "squat"}


class CommandError(ValueError):
    """A command a worker cannot follow (outside its limits or capabilities)."""


@dataclass(frozen=True)
class CommandLimits:
    """Inclusive ``(low, high)`` ranges of each command component.

    Attributes:
        vx: Forward velocity range (m/s).
        vy: Lateral velocity range (m/s).
        vyaw: Yaw rate range (rad/s).
        height: Pelvis height range (m).
        walk_height: Lowest height at which the worker accepts non-zero velocities (m); None: any height.
            A rule box limits cannot express, so managers and the retarget environment read it here.
        dead_band: ``(vx, vy, vyaw)`` magnitudes the worker does not execute: a smaller non-zero command
            leaves the robot standing (a trained policy's property, measured by ``g1-calibrate-worker``).
            The retarget environment lifts smaller non-negligible commands to it; 0: none.
    """

    vx: tuple[float, float] = (0.0, 0.0)
    vy: tuple[float, float] = (0.0, 0.0)
    vyaw: tuple[float, float] = (0.0, 0.0)
    height: tuple[float, float] = (names.NOMINAL_PELVIS_HEIGHT, names.NOMINAL_PELVIS_HEIGHT)
    walk_height: float | None = None
    dead_band: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        for f in COMMAND_NAMES:
            lo, hi = getattr(self, f)
            if not lo <= hi:
                raise ValueError(f"CommandLimits.{f}: low {lo} > high {hi}")
        if len(self.dead_band) != 3 or min(self.dead_band) < 0:
            raise ValueError(f"CommandLimits.dead_band must be three magnitudes >= 0, got {self.dead_band}")
        if self.walk_height is not None and not self.height[0] <= self.walk_height <= self.height[1]:
            raise ValueError(f"CommandLimits.walk_height {self.walk_height} is outside the height range {self.height}")

    def as_array(self) -> np.ndarray:
        """``(4, 2)`` array of ``(low, high)`` in :data:`COMMAND_NAMES` order."""
        return np.array([getattr(self, f) for f in COMMAND_NAMES], dtype=float)

    def clip(self, command: np.ndarray) -> np.ndarray:
        """``(..., 4)`` command clipped into the limits."""
        lim = self.as_array()
        return np.clip(command, lim[:, 0], lim[:, 1])


@dataclass(frozen=True)
class WorkerNeeds:
    """What a worker needs from the rest of the hierarchical model (``g1_hierarchical`` applies it).

    Attributes:
        held_joints: Body joints the rest of the model must leave alone: locked when the policy was trained
            (HOMIE-style policies: waist roll and pitch) or driven by the worker itself. The arm IK does not
            solve them; an explicit arm IK setting that does is refused by ``validate``.
        control_dt: Control period the worker was made for (s); None: any. The simulation's control period
            takes it; an explicit different one is refused.
        height_offset: Achieved minus commanded pelvis height at rest (m), from a calibration: the environment
            sends ``meant - offset`` so that the pelvis stands where the manager meant.
        warnings: Mismatches between the worker and this robot that the worker cannot fix (e.g. a policy
            trained on a lighter, 12-DoF G1), logged when the worker is built and shown by ``validate``.
    """

    held_joints: tuple[str, ...] = ()
    control_dt: float | None = None
    height_offset: float = 0.0
    warnings: tuple[str, ...] = ()


class WorkerOutput(NamedTuple):
    """What a worker returns for one control step.

    Attributes:
        q_target: ``(N, 12)`` leg joint position targets (rad), :attr:`WorkerBase.joint_names` order.
        tau_ff: ``(N, 12)`` feed-forward torques (Nm) added to the PD law, or None.
    """

    q_target: np.ndarray
    tau_ff: np.ndarray | None = None


class WorkerBase(Component):
    """Base class of G1 lower-body workers (kind ``"g1.worker"``).

    Subclasses set :attr:`capabilities`, implement :attr:`command_limits`, :meth:`reset` and
    :meth:`_act`. Callers use :meth:`act`, which validates the command first.

    Attributes:
        joint_names: The joints a worker drives: the 12 legs in Unitree motor order.
        tolerance: Slack (command units) allowed outside the limits before :meth:`check_command` fails.
    """

    kind: ClassVar[str] = "g1.worker"
    joint_names: ClassVar[tuple[str, ...]] = names.LEG_JOINTS
    tolerance: ClassVar[float] = 1e-6

    @property
    @abstractmethod
    def command_limits(self) -> CommandLimits:
        """The command ranges this worker follows."""

    @classmethod
    def declared_needs(cls, config) -> WorkerNeeds:
        """What a worker with this config needs from the rest of the model, known before it is built (so that
        ``validate`` can check a run config against it). The default needs nothing."""
        return WorkerNeeds()

    @property
    def needs(self) -> WorkerNeeds:
        """:meth:`declared_needs` of this worker's config."""
        return type(self).declared_needs(self.config)

    @abstractmethod
    def reset(self, num_envs: int, env_ids: Sequence[int] | None = None,
              obs: Observation | None = None) -> None:
        """Clear per-environment state.

        Args:
            num_envs: Total number of environments the worker serves (allocates state when it changes).
            env_ids: Environments to reset; all when None.
            obs: The observation right after the simulator's reset, when available.
        """

    @abstractmethod
    def _act(self, obs: Observation, command: np.ndarray, dt: float) -> WorkerOutput:
        """Compute leg targets for a validated ``(N, 4)`` command (see :meth:`act`)."""

    def stepping(self, num_envs: int) -> np.ndarray:
        """``(N,)`` bool: environments whose feet are stepping now, including the last steps that bring the
        feet together after the command went to zero. Workers that do not know report none; callers then go
        by the command alone."""
        return np.zeros(num_envs, bool)

    def act(self, obs: Observation, command: np.ndarray, dt: float) -> WorkerOutput:
        """One control step for all environments.

        Args:
            obs: Batched observation of N environments.
            command: ``(N, 4)`` ``[vx, vy, vyaw, h]`` (m/s, m/s, rad/s, m).
            dt: Control period (s).

        Raises:
            CommandError: the command is outside :attr:`command_limits` or needs a missing capability.
        """
        command = self.check_command(command, obs.num_envs)
        out = self._act(obs, command, dt)
        n = obs.num_envs
        if out.q_target.shape != (n, len(self.joint_names)):
            raise RuntimeError(f"{type(self).__name__} returned q_target {out.q_target.shape}, "
                               f"expected {(n, len(self.joint_names))}")
        return out

    def check_command(self, command: np.ndarray, num_envs: int | None = None) -> np.ndarray:
        """Validate an ``(N, 4)`` command and return it as float64.

        Raises:
            CommandError: wrong shape, NaN, or a value outside the limits; the message names the field,
                the value, the environment and the capability the worker lacks (if that is the cause).
        """
        command = np.asarray(command, dtype=float)
        if command.ndim == 1:
            command = command[None]
        if command.ndim != 2 or command.shape[1] != 4 or (num_envs is not None and command.shape[0] != num_envs):
            raise CommandError(f"worker command must be (N={num_envs or 'N'}, 4) [vx, vy, vyaw, height], "
                               f"got {command.shape}")
        if not np.all(np.isfinite(command)):
            env = int(np.argwhere(~np.isfinite(command))[0, 0])
            raise CommandError(f"worker command of env {env} holds NaN or inf: {command[env].tolist()}")
        lim = self.command_limits.as_array()
        bad = (command < lim[:, 0] - self.tolerance) | (command > lim[:, 1] + self.tolerance)
        if bad.any():
            env, col = (int(v) for v in np.argwhere(bad)[0])
            field = COMMAND_NAMES[col]
            cap = _CAPABILITY_OF[field]
            why = (f"; this needs capability {cap!r}, which {type(self).__name__} does not declare "
                   f"(capabilities: {sorted(self.capabilities)})" if cap not in self.capabilities else "")
            raise CommandError(
                f"worker command {field}={command[env, col]:.4g} of env {env} is outside "
                f"[{lim[col, 0]:.4g}, {lim[col, 1]:.4g}]{why}")
        return command

    @classmethod
    def check_capabilities(cls, limits: CommandLimits, capabilities: frozenset[str]) -> None:
        """Raise ValueError when non-trivial limits are declared without the matching capability."""
        stand = names.NOMINAL_PELVIS_HEIGHT
        for f in ("vx", "vy", "vyaw"):
            lo, hi = getattr(limits, f)
            if (lo < 0 or hi > 0) and _CAPABILITY_OF[f] not in capabilities:
                raise ValueError(f"{cls.__name__}: {f} limits {(lo, hi)} need capability {_CAPABILITY_OF[f]!r}")
        if limits.height[0] < stand - 0.05 and "squat" not in capabilities:
            raise ValueError(f"{cls.__name__}: height limits {limits.height} need capability 'squat'")
