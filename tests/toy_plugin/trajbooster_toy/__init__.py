"""Test-only components: a synthetic source, an offset mapper, a linear hand map and a lagging tracker.

They exercise the pipeline (resume, skip, export, crash safety) in a second, without a simulator. They
are installed only by the tests, into a temporary folder.
"""

from __future__ import annotations

import os
import time
from pathlib import Path
from typing import Literal

import numpy as np

from trajbooster.core import (
    ComponentConfig,
    EndEffectorMapper,
    EpisodeError,
    Group,
    JointTrajectory,
    Layout,
    RetargetModel,
    SourceDataset,
    TargetEpisode,
    WorkspaceMapper,
    hookimpl,
)
from trajbooster.core.rotations import quat_angle_error
from trajbooster.testing.fixtures import synthetic_episode


class ToySourceConfig(ComponentConfig):
    type: Literal["toy_source"] = "toy_source"
    num_episodes: int = 6
    num_frames: int = 30
    bad: list[int] = []
    """Indices of episodes that fail to load (bad input)."""
    warn: list[int] = []
    """Indices of episodes that load with a warning in ``meta["warnings"]``."""


class ToySource(SourceDataset):
    """Synthetic episodes from the kit's generator."""

    capabilities = frozenset({"video"})

    def episode_ids(self):
        return [f"toy_{i:03d}" for i in range(self.config.num_episodes)]

    def load(self, episode_id):
        if episode_id not in self.episode_ids():
            raise EpisodeError("unknown episode", episode=episode_id)
        i = int(episode_id.split("_")[1])
        if i in self.config.bad:
            raise EpisodeError("quaternion not unit", episode=episode_id, file=f"/toy/{episode_id}.h5",
                               field="/state/end/orientation")
        ep = synthetic_episode(i, self.config.num_frames, episode_id=episode_id)
        if i in self.config.warn:
            ep = ep.replace(meta={**ep.meta, "warnings": ["gripper values clipped to [0, 1] in 3 frames"]})
        return ep


class ToyMapperConfig(ComponentConfig):
    type: Literal["toy_offset"] = "toy_offset"


class ToyMapper(WorkspaceMapper):
    """Subtracts the mean source position and adds a fixed target centre (fittable)."""

    capabilities = frozenset({"fittable"})

    def __init__(self, config):
        super().__init__(config)
        self.mean = None

    @property
    def fitted(self):
        return self.mean is not None

    def fit(self, episodes):
        pos = np.concatenate([e.ee_pos.reshape(-1, 3) for e in episodes])
        self.mean = pos.mean(0)

    def map(self, episode):
        for name in ("ee_pos", "ee_quat", "closure"):
            if not np.all(np.isfinite(getattr(episode, name))):
                raise EpisodeError("non-finite values", episode=episode.episode_id, field=name)
        pos = episode.ee_pos - self.mean + np.array([0.3, 0.0, 0.9])
        return episode.replace(ee_pos=pos, frame=self.target_frame, clipped=np.zeros(episode.num_frames, bool))

    def state_dict(self):
        return {"mean": self.mean.tolist()}

    def load_state_dict(self, state):
        self.mean = np.asarray(state["mean"])


class ToyHandsConfig(ComponentConfig):
    type: Literal["toy_hands"] = "toy_hands"


class ToyHands(EndEffectorMapper):
    """One joint per hand, closure times one radian."""

    @property
    def joint_names(self):
        return ("left_grip", "right_grip")

    def map(self, closure):
        closure = np.asarray(closure, float)
        if closure.ndim != 2 or closure.shape[1] != 2 or not np.all((closure >= 0) & (closure <= 1)):
            raise ValueError("closure must be (T, 2), finite, in [0, 1]")
        return JointTrajectory(self.joint_names, closure.copy())

    def inverse(self, joints):
        return joints.select(self.joint_names)


class ToyTrackerConfig(ComponentConfig):
    type: Literal["toy_tracker"] = "toy_tracker"
    lag: float = 0.3
    seconds_per_episode: float = 0.0
    """Artificial work per episode, so tests can interrupt a run mid-way."""
    crash_list: str | None = None
    """A file naming episode ids (one a line) that crash in retarget while listed: a stand-in for an
    environment failure (a lost device, a full disk) that a user fixes without changing the config."""
    exit_list: str | None = None
    """A file naming episode ids whose retarget ends the whole process at once (a stand-in for a segfault)."""


class ToyTracker(RetargetModel):
    """Wrists follow their targets through a first-order lag; action = target positions + base zeros."""

    capabilities = frozenset({"batched"})

    @property
    def state_layout(self):
        return Layout((Group("left_wrist", ("lx", "ly", "lz")), Group("right_wrist", ("rx", "ry", "rz")),
                       Group("hands", ("left_grip", "right_grip"))))

    @property
    def action_layout(self):
        return Layout(self.state_layout.groups + (Group("base", ("vx", "vy", "vyaw", "height")),))

    @property
    def hand_joint_names(self):
        return ("left_grip", "right_grip")

    @property
    def batch_size(self):
        return 2

    def retarget(self, episodes, hands, seeds):
        out = []
        for ep, h, seed in zip(episodes, hands, seeds, strict=True):
            time.sleep(self.config.seconds_per_episode)
            listed = self.config.crash_list
            if listed and Path(listed).is_file() and ep.episode_id in Path(listed).read_text().split():
                raise RuntimeError(f"simulated environment failure for {ep.episode_id}")
            gone = self.config.exit_list
            if gone and Path(gone).is_file() and ep.episode_id in Path(gone).read_text().split():
                os._exit(3)
            rng = np.random.default_rng(seed)
            achieved = np.empty_like(ep.ee_pos)
            achieved[0] = ep.ee_pos[0]
            for t in range(1, ep.num_frames):
                achieved[t] = achieved[t - 1] + (1 - self.config.lag) * (ep.ee_pos[t] - achieved[t - 1])
            achieved += rng.normal(0, 1e-4, achieved.shape)
            state = np.concatenate([achieved.reshape(ep.num_frames, 6), h.positions], 1).astype(np.float32)
            base = np.tile([0.0, 0.0, 0.0, 0.75], (ep.num_frames, 1))
            action = np.concatenate([ep.ee_pos.reshape(ep.num_frames, 6), h.positions, base], 1).astype(np.float32)
            valid = ep.ee_pos[:, :, 2].min(1) > 0.2
            out.append(TargetEpisode(
                episode_id=ep.episode_id, task_id=ep.task_id, instruction=ep.instruction, fps=ep.fps,
                timestamps=ep.timestamps, state=state, action=action, state_layout=self.state_layout,
                action_layout=self.action_layout, ee_target_pos=ep.ee_pos, ee_target_quat=ep.ee_quat,
                ee_pos=achieved, ee_quat=ep.ee_quat, pos_err=np.linalg.norm(achieved - ep.ee_pos, axis=-1),
                rot_err=quat_angle_error(ep.ee_quat, ep.ee_quat), valid=valid,
                reason=None if valid.all() else "target below 0.2 m", cameras=ep.cameras))
        return out


@hookimpl
def trajbooster_register(registry):
    registry.add_source("toy_source", ToySource, ToySourceConfig)
    registry.add_workspace_mapper("toy_offset", ToyMapper, ToyMapperConfig)
    registry.add_ee_mapper("toy_hands", ToyHands, ToyHandsConfig)
    registry.add_retarget("toy_tracker", ToyTracker, ToyTrackerConfig)
