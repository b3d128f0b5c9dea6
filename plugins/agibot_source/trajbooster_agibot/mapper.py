"""WorkspaceMapper ``agibot_to_target``: Agibot EE trajectories -> the target robot's workspace.

Following the paper (REFERENCE 1.1), per hand and per frame, with positions first expressed in the
target's axes by ``frame_rotation`` (default identity: both frames are x forward, y left, z up):

* ``x' = (x - mu_src) / sd_src * sd_tgt + mu_tgt`` (z-score against the target's statistics),
* ``y' = beta * y`` (arm-length ratio, default 0.6667),
* ``z' = clip(z, z_min, z_max)`` (default [0.15, 1.25] m); frames where a hand was clipped are flagged.

Orientations become ``frame_rotation * q * ee_axes_rotation`` (wxyz). The output frame is
:attr:`WorkspaceMapper.target_frame` (``"target_workspace"``: origin on the floor below the target's
pelvis, x forward, y left, z up); mapped positions are what the target's wrists must reach there.
"""

from __future__ import annotations

import json
import logging
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any, ClassVar

import numpy as np

from trajbooster.core.errors import EpisodeError
from trajbooster.core.interfaces import WorkspaceMapper
from trajbooster.core.rotations import quat_multiply, quat_to_matrix
from trajbooster.core.types import SourceEpisode
from trajbooster_agibot.config import AgibotMapperConfig
from trajbooster_agibot.source import SOURCE_FRAME
from trajbooster_agibot.stats import HandStats, load_target_stats, source_stats, target_stats_from_dataset

log = logging.getLogger(__name__)
STATS_FORMAT = "trajbooster_agibot.workspace_stats/1"


class AgibotToTarget(WorkspaceMapper):
    """Agibot -> target workspace mapping: x z-scored, y scaled by beta, z clipped."""

    capabilities: ClassVar[frozenset[str]] = frozenset({"fittable"})

    def __init__(self, config: AgibotMapperConfig):
        super().__init__(config)
        self.config: AgibotMapperConfig = config
        self.source: HandStats | None = None
        self.target: HandStats | None = None
        self._rot = quat_to_matrix(np.asarray(config.frame_rotation, float))
        if config.stats is not None:
            self.load_state_dict(json.loads(Path(config.stats).read_text()))
        elif config.target_stats is not None:
            self.target = load_target_stats(config.target_stats)

    @classmethod
    def check_config(cls, config: AgibotMapperConfig) -> list[tuple[str, str]]:
        problems = []
        for name in ("stats", "target_stats"):
            path = getattr(config, name)
            if path is not None and not Path(path).is_file():
                problems.append((name, f"{path} does not exist"))
        if config.target_dataset is not None and not (Path(config.target_dataset.root) / "meta" / "info.json").is_file():
            problems.append(("target_dataset.root", f"{config.target_dataset.root} is not a LeRobot dataset"))
        if config.stats is None and config.target_stats is None and config.target_dataset is None:
            problems.append(("target_stats", "give target_stats, target_dataset or stats"))
        return problems

    # fitting --------------------------------------------------------------------------------------
    def _positions(self, ep: SourceEpisode) -> np.ndarray:
        return np.einsum("ij,thj->thi", self._rot, np.asarray(ep.ee_pos, float))

    def fit(self, episodes: Iterable[SourceEpisode]) -> None:
        """Source statistics from the episodes (the first ``fit_max_episodes`` when set; select a seeded
        sample with the source's ``episodes_per_task`` to fit on fewer without bias); target statistics from the
        configured dataset (forward kinematics) when not loaded from a file already.

        Raises:
            ValueError: no episodes, an episode outside the source frame, or no target statistics configured.
        """
        def rotated() -> Iterable[SourceEpisode]:
            for ep in episodes:
                if ep.frame != SOURCE_FRAME:
                    raise ValueError(f"episode {ep.episode_id} is in frame {ep.frame!r}, fit needs {SOURCE_FRAME!r}")
                yield ep.replace(ee_pos=self._positions(ep))

        self.source = source_stats(rotated(), self.config.fit_max_episodes, self.config.robust)
        if self.target is None:
            td = self.config.target_dataset
            if td is None:
                raise ValueError("no target statistics: configure target_stats, target_dataset or stats")
            from trajbooster.core.plugins import get_registry

            kin = get_registry().create("kinematics", td.kinematics)
            self.target = target_stats_from_dataset(Path(td.root), kin, td.state_key, td.max_frames,
                                                    self.config.robust)
        log.info("fitted workspace statistics on %d source episodes (%d frames, %d outlier frames left out)",
                 self.source.episodes, self.source.frames, self.source.excluded_frames)
        for flag in self.fit_summary()["flags"]:
            log.warning("workspace fit: %s", flag)

    @property
    def fitted(self) -> bool:
        return self.source is not None and self.target is not None

    # mapping --------------------------------------------------------------------------------------
    def map(self, episode: SourceEpisode) -> SourceEpisode:
        """Map one episode into ``"target_workspace"`` (see the module docstring).

        Raises:
            RuntimeError: the mapper has no statistics yet.
            EpisodeError: the episode is not in the source frame or holds non-finite poses or closures.
        """
        if not self.fitted:
            raise RuntimeError("agibot_to_target has no statistics: call fit() or configure stats")
        eid = episode.episode_id
        if episode.frame != SOURCE_FRAME:
            raise EpisodeError(f"expected frame {SOURCE_FRAME!r}, got {episode.frame!r}", episode=eid, field="frame")
        for name in ("ee_pos", "ee_quat", "closure"):
            arr = np.asarray(getattr(episode, name))
            if not np.isfinite(arr).all():
                raise EpisodeError("non-finite values", episode=eid, field=name)
        c = self.config
        pos = self._positions(episode)
        src_sd = np.maximum(self.source.std, c.min_std)
        out = np.empty_like(pos)
        out[..., 0] = (pos[..., 0] - self.source.mean[:, 0]) / src_sd[:, 0] * self.target.std[:, 0] + \
            self.target.mean[:, 0]
        out[..., 1] = c.beta * pos[..., 1]
        out[..., 2] = np.clip(pos[..., 2], c.z_min, c.z_max)
        clipped = ((pos[..., 2] < c.z_min) | (pos[..., 2] > c.z_max)).any(axis=1)
        q = quat_multiply(np.asarray(c.frame_rotation, float), np.asarray(episode.ee_quat, float))
        q = quat_multiply(q, np.asarray(c.ee_axes_rotation, float))
        q = q / np.linalg.norm(q, axis=-1, keepdims=True)
        q = q * np.where(q[..., :1] < 0, -1.0, 1.0)
        meta = dict(episode.meta)
        meta["workspace_mapping"] = {"mapper": "agibot_to_target", "clipped_frames": int(clipped.sum()),
                                     "source_frame": episode.frame}
        return episode.replace(ee_pos=out, ee_quat=q, clipped=clipped, frame=self.target_frame, meta=meta)

    # state ------------------------------------------------------------------------------------------
    def state_dict(self) -> dict[str, Any]:
        """``{"format", "source", "target", "mapping"}``: per-hand statistics with provenance."""
        c = self.config
        return {"format": STATS_FORMAT,
                "source": self.source.to_dict() if self.source is not None else None,
                "target": self.target.to_dict() if self.target is not None else None,
                "mapping": {"beta": c.beta, "z_min": c.z_min, "z_max": c.z_max,
                            "frame_rotation": list(c.frame_rotation), "ee_axes_rotation": list(c.ee_axes_rotation)}}

    def load_state_dict(self, state: Mapping[str, Any]) -> None:
        """Restore :meth:`state_dict` output (mapping parameters stay those of the config).

        Raises:
            ValueError: wrong format or malformed statistics.
        """
        if state.get("format") != STATS_FORMAT:
            raise ValueError(f"statistics format {state.get('format')!r}, expected {STATS_FORMAT!r}")
        self.source = HandStats.from_dict(state["source"], "source") if state.get("source") else None
        self.target = HandStats.from_dict(state["target"], "target") if state.get("target") else None
        saved = state.get("mapping") or {}
        mine = self.state_dict()["mapping"]
        if saved and saved != mine:
            log.warning("statistics were saved with mapping %s; this mapper uses %s", saved, mine)

    def fit_summary(self) -> dict[str, Any]:
        """Statistics used by the mapping (x mean / std per hand), outlier frames left out, and a flag
        when removing one source episode moves an x mean or std by more than ``robust.influence_limit``."""
        if not self.fitted:
            return {}
        limit = self.config.robust.influence_limit
        out: dict[str, Any] = {"flags": []}
        for name, st in (("source", self.source), ("target", self.target)):
            out[name] = {"x_mean_m": st.mean[:, 0].tolist(), "x_std_m": st.std[:, 0].tolist(), "frames": st.frames,
                         "episodes": st.episodes, "excluded_frames": st.excluded_frames,
                         "max_one_episode_change_x_m": None if st.influence is None else st.influence[:, 0].tolist()}
            if st.influence is not None and (st.influence[:, 0] > limit).any():
                h = int(np.argmax(st.influence[:, 0]))
                out["flags"].append(f"{name} statistics: removing episode {st.influence_episode} moves the "
                                    f"{('left', 'right')[h]} hand's x statistics by {st.influence[h, 0]:.4g} m "
                                    f"(> influence_limit {limit:g} m)")
        return out

    def save(self, path: str | Path) -> Path:
        """Write :meth:`state_dict` as JSON."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(self.state_dict(), indent=2) + "\n")
        return path
