"""The five public interfaces. Plugins subclass these and register them (see :mod:`.hookspecs`).

Every component is built as ``cls(config)`` from its pydantic config (a :class:`ComponentConfig`
subclass whose ``type`` literal is the registered name). Components declare ``capabilities``, a set of
strings the contract kit uses to pick checks (e.g. ``"fittable"``, ``"trainable"``, ``"video"``).

Per-episode failures are :class:`~trajbooster.core.errors.EpisodeError`; every other exception is a
bug or an environment problem and stops the run.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from pathlib import Path
from typing import Any, ClassVar

import numpy as np

from trajbooster.core.config import ComponentConfig
from trajbooster.core.errors import EpisodeError
from trajbooster.core.types import (
    JointTrajectory,
    Layout,
    SourceEpisode,
    TargetEpisode,
    TaskOutcome,
    TrainReport,
)


class Component(ABC):  # noqa: B024 - abstract by convention; subclasses add abstract methods
    """Common base: holds the validated config.

    Attributes:
        kind: Registry kind this base class stands for (set on each interface).
        capabilities: Declared optional behaviours, used by the contract kit.
        config: The component's validated configuration.
    """

    kind: ClassVar[str] = ""
    capabilities: ClassVar[frozenset[str]] = frozenset()

    def __init__(self, config: ComponentConfig):
        self.config = config

    @classmethod
    def check_config(cls, config: ComponentConfig) -> list[tuple[str, str]]:
        """Semantic checks run by ``trajbooster validate`` before any work (files exist, names resolve).

        Returns:
            ``(field path relative to this component, message)`` for every problem; empty when fine.
        """
        return []


class SourceDataset(Component):
    """A dataset of source-robot episodes, read lazily one episode at a time.

    Capabilities: ``"video"`` when episodes carry camera streams.
    """

    kind: ClassVar[str] = "source"

    @classmethod
    def camera_names(cls, config: ComponentConfig) -> tuple[str, ...] | None:
        """Names of the camera streams episodes carry under ``config``, known before reading any data
        (``validate`` checks ``export.cameras`` against them), or None when the source cannot tell.

        The default reads a ``cameras`` field of the config when it holds a list of names; a source whose
        cameras are decided otherwise overrides this.
        """
        cams = getattr(config, "cameras", None)
        if isinstance(cams, list | tuple) and all(isinstance(c, str) for c in cams):
            return tuple(cams)
        return None

    @abstractmethod
    def episode_ids(self) -> list[str]:
        """Ids of the selected episodes, in a deterministic order. Must not load episode data."""

    @abstractmethod
    def load(self, episode_id: str) -> SourceEpisode:
        """Read one episode (cameras stay lazy).

        Raises:
            EpisodeError: the episode is unusable; the message names file, episode and field.
        """

    def episodes(self, on_error: Callable[[EpisodeError], None] | None = None) -> Iterator[SourceEpisode]:
        """Stream the selected episodes.

        Args:
            on_error: Called with each bad episode's error, which is then skipped. When None the
                error propagates.
        """
        for eid in self.episode_ids():
            try:
                yield self.load(eid)
            except EpisodeError as exc:
                if on_error is None:
                    raise
                on_error(exc)


class WorkspaceMapper(Component):
    """Maps source end-effector poses into the target robot's workspace.

    Capabilities: ``"fittable"`` when :meth:`fit` estimates statistics from data.

    Attributes:
        target_frame: Value of :attr:`SourceEpisode.frame` in mapped episodes.
    """

    kind: ClassVar[str] = "workspace_mapper"
    target_frame: ClassVar[str] = "target_workspace"

    def fit(self, episodes: Iterable[SourceEpisode]) -> None:
        """Estimate the mapping's statistics from source episodes (fittable mappers only)."""

    @property
    def fitted(self) -> bool:
        """Whether :meth:`map` can run."""
        return True

    @abstractmethod
    def map(self, episode: SourceEpisode) -> SourceEpisode:
        """Return the episode with ``ee_pos``/``ee_quat`` in :attr:`target_frame` and ``clipped`` set.

        Raises:
            EpisodeError: the episode cannot be mapped.
        """

    def state_dict(self) -> dict[str, Any]:
        """JSON-serialisable fitted state (statistics with provenance)."""
        return {}

    def load_state_dict(self, state: Mapping[str, Any]) -> None:
        """Restore what :meth:`state_dict` returned."""

    def fit_summary(self) -> dict[str, Any]:
        """A short JSON account of the fit for the run summary and report: the fitted statistics, how
        many frames were left out as outliers, and ``"flags"`` (a list of sentences) when the fit looks
        fragile. Empty for mappers without a fit."""
        return {}


class EndEffectorMapper(Component):
    """Maps hand closure in ``[0, 1]`` to target hand joint positions, and back."""

    kind: ClassVar[str] = "ee_mapper"

    @property
    @abstractmethod
    def joint_names(self) -> tuple[str, ...]:
        """Target hand joint names produced by :meth:`map` (left hand first, then right)."""

    @abstractmethod
    def map(self, closure: np.ndarray) -> JointTrajectory:
        """``(T, 2)`` closure (left, right) -> ``(T, J)`` joint positions named :attr:`joint_names`."""

    @staticmethod
    def checked_closure(closure: np.ndarray) -> np.ndarray:
        """``closure`` as a float ``(T, 2)`` array in ``[0, 1]``, for :meth:`map` implementations.

        Raises:
            ValueError: not ``(T, 2)``, NaN or inf, or outside ``[0, 1]`` by more than rounding (1e-6; that
                much is clipped).
        """
        c = np.asarray(closure, float)
        if c.ndim != 2 or c.shape[1] != 2:
            raise ValueError(f"closure must be (T, 2) [left, right], got {c.shape}")
        if not np.all(np.isfinite(c)):
            raise ValueError("closure holds NaN or inf")
        if np.any(c < -1e-6) or np.any(c > 1 + 1e-6):
            raise ValueError(f"closure must lie in [0, 1], got range [{c.min():.4g}, {c.max():.4g}]")
        return np.clip(c, 0.0, 1.0)

    @abstractmethod
    def inverse(self, joints: JointTrajectory) -> np.ndarray:
        """Joint positions (any superset of :attr:`joint_names`, matched by name) -> ``(T, 2)`` closure."""


class RetargetModel(Component):
    """Turns mapped source episodes into target-robot episodes (in simulation).

    Capabilities: ``"batched"`` when :meth:`retarget` runs several episodes in parallel environments.
    """

    kind: ClassVar[str] = "retarget"

    @property
    @abstractmethod
    def state_layout(self) -> Layout:
        """Columns of :attr:`TargetEpisode.state`."""

    @property
    @abstractmethod
    def action_layout(self) -> Layout:
        """Columns of :attr:`TargetEpisode.action`."""

    @property
    @abstractmethod
    def hand_joint_names(self) -> tuple[str, ...]:
        """Hand joints the model expects from the end-effector mapper (matched by name)."""

    @property
    def batch_size(self) -> int:
        """How many episodes one :meth:`retarget` call should get."""
        return 1

    @property
    def robot_type(self) -> str:
        """The target robot's name, written as LeRobot's ``robot_type`` (e.g. ``unitree_g1``); datasets of
        the same robot merge only when it matches. Default: the component's registered name; override it."""
        return str(self.config.type)

    @abstractmethod
    def retarget(self, episodes: Sequence[SourceEpisode], hands: Sequence[JointTrajectory],
                 seeds: Sequence[int]) -> list[TargetEpisode]:
        """Retarget a batch of mapped episodes.

        Args:
            episodes: Episodes already in the target workspace frame.
            hands: Hand joint targets per episode, one row per source frame.
            seeds: One seed per episode; the same seed gives the same result regardless of batching.

        Returns:
            One :class:`TargetEpisode` per input, in order, at the source frame rate. A failure of one
            episode (fall, unreachable target) is reported in its ``valid``/``reason``, never raised.
        """

    def render(self, episode: TargetEpisode, height: int = 240, width: int = 320) -> np.ndarray:
        """Frames showing the retargeted motion, one per episode frame (capability ``"render"``).

        Returns:
            ``(T, height, width, 3)`` uint8 RGB.
        """
        raise NotImplementedError(f"{type(self).__name__} cannot render (no 'render' capability)")


class PolicyBackend(Component):
    """A trainable visuomotor policy predicting action chunks.

    Observations follow LeRobot's keys: ``"observation.state"`` ``(B, S)`` float32,
    ``"observation.images.<camera>"`` ``(B, H, W, 3)`` uint8, ``"task"`` a list of B strings.

    Capabilities: ``"trainable"``.
    """

    kind: ClassVar[str] = "policy"

    @property
    @abstractmethod
    def action_horizon(self) -> int:
        """Number of steps in a predicted chunk."""

    @classmethod
    def check_layouts(cls, config: ComponentConfig, state: Layout, action: Layout) -> list[str]:
        """Why a dataset with these state / action layouts could not be trained on (empty: it can).

        The pipeline asks before it retargets anything, so a policy that cannot take the target's action
        (say, wider than its head) stops the run at once instead of after hours of retargeting.
        """
        return []

    @abstractmethod
    def train(self, dataset_root: Path, *, stage: str, output_dir: Path,
              init_from: Path | None = None) -> TrainReport:
        """Train on a LeRobot v3 dataset.

        Args:
            dataset_root: Folder of the dataset.
            stage: ``"ppt"`` (post-pre-training) or ``"post_train"``.
            output_dir: Checkpoints, curves and logs go here; an existing checkpoint there is resumed.
            init_from: Checkpoint to start from (e.g. the PPT result for post-training).
        """

    @abstractmethod
    def predict(self, observation: Mapping[str, Any], seed: int | None = None) -> np.ndarray:
        """``(B, horizon, A)`` float32 action chunks in physical units."""

    @abstractmethod
    def save(self, path: Path) -> None:
        """Write weights, normalisation statistics and config to folder ``path``."""

    @abstractmethod
    def load(self, path: Path) -> None:
        """Restore what :meth:`save` wrote (weights-only, no pickles)."""

    def evaluate(self, dataset_root: Path, episodes: Sequence[int] | None = None) -> dict[str, float]:
        """Offline metrics on held-out episodes of a dataset."""
        raise NotImplementedError(f"{type(self).__name__} does not implement evaluate()")


class Kinematics(Component):
    """Forward kinematics of a target robot's end effectors (used to take workspace statistics of
    target-domain datasets, e.g. a teleoperation LeRobot dataset given as joint states)."""

    kind: ClassVar[str] = "kinematics"

    @property
    @abstractmethod
    def joint_names(self) -> tuple[str, ...]:
        """Joints :meth:`ee_poses` needs (matched by name; others are held at their defaults)."""

    @abstractmethod
    def ee_poses(self, joints: JointTrajectory) -> tuple[np.ndarray, np.ndarray]:
        """Wrist poses of the robot standing at its nominal height.

        Returns:
            ``(T, 2, 3)`` positions and ``(T, 2, 4)`` wxyz quaternions in the target workspace frame
            (origin on the floor below the pelvis, x forward, z up).
        """


class TaskSuite(Component):
    """Physics tasks on which a trained policy is scored in closed loop (provided by a target plugin).

    An *actor* is a callable taking a batch observation (the :class:`PolicyBackend` keys, plus
    ``"frame_index"`` ``(B,)`` int, the frame number since the episode's start) and returning ``(B, H, A)``
    action chunks in the layout of the suite's demonstration dataset; the suite executes each chunk through
    the robot's own low-level control (no inverse kinematics in the loop) and judges success from the physics
    state. Besides actors, :meth:`rollout` accepts the names in :attr:`reference_actors` (e.g. the scripted
    demonstrator the demonstrations came from).

    An actor may declare ``state_names`` and ``action_names`` (sequences of channel names, or None): the suite
    then builds ``observation.state`` in that order and reads each action column by its name, so a policy
    trained on a dataset with fewer channels (say, without the waist) still runs; joints its action lacks hold
    their start pose. A name the suite does not know is an error before the first step.

    Capabilities: ``"video"`` (rollouts can return camera frames).
    """

    kind: ClassVar[str] = "task_suite"
    reference_actors: ClassVar[tuple[str, ...]] = ()

    @abstractmethod
    def tasks(self) -> dict[str, str]:
        """Task name -> language instruction."""

    @abstractmethod
    def buckets(self) -> tuple[str, ...]:
        """Condition labels results are split by (e.g. support height ranges), in report order."""

    @abstractmethod
    def layouts(self, task: str, count: int, seed: int) -> list[Any]:
        """``count`` evaluation layouts of ``task``, never used for demonstrations, spread over :meth:`buckets`.
        Each has ``bucket`` (a label of :meth:`buckets`) and ``seed`` attributes."""

    @abstractmethod
    def rollout(self, actor: Any, task: str, layouts: Sequence[Any], video: int = 0) -> list[TaskOutcome]:
        """Run ``actor`` (a callable or a name in :attr:`reference_actors`) on ``layouts``; the first ``video``
        outcomes carry head-camera frames."""


INTERFACES: dict[str, type[Component]] = {
    c.kind: c
    for c in (SourceDataset, WorkspaceMapper, EndEffectorMapper, RetargetModel, PolicyBackend, Kinematics,
              TaskSuite)
}
"""The core kinds and their base classes."""
