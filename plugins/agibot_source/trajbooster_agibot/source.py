"""SourceDataset ``agibot``: episodes of the raw Agibot-World layout.

Per episode: timestamps from ``/timestamp`` (ns -> s from the first frame, rate checked against the
configured fps); left/right flange poses from ``/state/end/*`` (file quaternion order -> wxyz) composed
with the configured flange -> EE offset, in the frame ``"agibot_base"`` (Agibot robot base, z up, heights
above the floor); closure from the gripper opening (mm) or the dexterous-hand thumb-index flexion; the
instruction from ``task_info`` and its ``label_info.action_config`` as subtasks; camera streams opened
lazily; waist, head, base pose and arm joints kept in ``meta``.
"""

from __future__ import annotations

import logging
from collections.abc import Mapping
from pathlib import Path
from typing import Any, ClassVar

import numpy as np

from trajbooster.core.errors import EpisodeError
from trajbooster.core.interfaces import SourceDataset
from trajbooster.core.types import SourceEpisode, Subtask
from trajbooster.core.video import Mp4Video, VideoError
from trajbooster_agibot.closure import effector_closure, flange_to_ee
from trajbooster_agibot.config import CAMERA_FILES, AgibotSourceConfig
from trajbooster_agibot.layout import (
    TaskIndex,
    composite_id,
    proprio_path,
    safe_id,
    scan,
    task_info_path,
    video_path,
)
from trajbooster_agibot.plausibility import check_plausibility
from trajbooster_agibot.proprio import EFFECTOR, read_proprio
from trajbooster_agibot.selection import select

log = logging.getLogger(__name__)
SOURCE_FRAME = "agibot_base"


def sample_root() -> Path:
    """The bundled sample dataset shipped inside this package."""
    return Path(__file__).resolve().parent / "sample_data"


class AgibotSource(SourceDataset):
    """Agibot-World raw-format reader (``task_info/``, ``proprio_stats/``, ``observations/``)."""

    capabilities: ClassVar[frozenset[str]] = frozenset({"video"})

    def __init__(self, config: AgibotSourceConfig):
        super().__init__(config)
        self.config: AgibotSourceConfig = config
        if not config.cameras:  # no streams attached: do not claim the "video" capability
            self.capabilities = frozenset()
        self.root = Path(config.root) if config.root is not None else sample_root()
        self._tasks: dict[str, TaskIndex] | None = None
        self._selected: list[tuple[str, str]] | None = None

    @classmethod
    def check_config(cls, config: AgibotSourceConfig) -> list[tuple[str, str]]:
        root = Path(config.root) if config.root is not None else sample_root()
        if not (root / "task_info").is_dir() and not (root / "proprio_stats").is_dir():
            return [("root", f"{root} is not an Agibot-World root (no task_info/ or proprio_stats/)")]
        return []

    # selection --------------------------------------------------------------------------------
    @property
    def tasks(self) -> dict[str, TaskIndex]:
        """The scanned task index (task_info entries and proprio folders)."""
        if self._tasks is None:
            self._tasks = scan(self.root)
        return self._tasks

    def _selection(self) -> list[tuple[str, str]]:
        if self._selected is None:
            c = self.config
            self._selected = select(self.root, self.tasks, task_ids=c.task_ids, episode_ids=c.episode_ids,
                                    episodes_per_task=c.episodes_per_task, seed=c.seed,
                                    max_episodes=c.max_episodes, joints_per_hand=c.dexterous.joints_per_hand)
        return self._selected

    def episode_ids(self) -> list[str]:
        """Selected ids ``<task>-<episode>``, tasks and episodes in numeric order."""
        return [composite_id(t, e) for t, e in self._selection()]

    def _split(self, episode_id: str) -> tuple[str, str]:
        for t, e in self._selection():
            if composite_id(t, e) == episode_id:
                return t, e
        task, sep, ep = episode_id.partition("-")
        if sep and task in self.tasks and ep in self.tasks[task].episode_ids():
            return task, ep
        raise EpisodeError(f"unknown episode {episode_id!r}; ids look like '<task>-<episode>', "
                           f"e.g. {self.episode_ids()[:3]}", episode=episode_id, file=str(self.root),
                           field="episode_id")

    # loading ------------------------------------------------------------------------------------
    def _entry(self, task: str, ep: str, eid: str) -> dict[str, Any]:
        index = self.tasks[task]
        info = task_info_path(self.root, task)
        if index.problem is not None:
            p = index.problem
            raise EpisodeError(p.message, episode=eid, file=p.file, field=p.field)
        if ep in index.duplicates:
            raise EpisodeError("episode listed more than once in task_info", episode=eid, file=str(info),
                               field="episode_id")
        if ep not in index.entries:
            raise EpisodeError("episode absent from task_info (it has proprio data but no entry)", episode=eid,
                               file=str(info), field="episode_id")
        return index.entries[ep]

    def _subtasks(self, entry: Mapping[str, Any], n: int, eid: str, info: Path) -> tuple[Subtask, ...]:
        label = entry.get("label_info", {})
        steps = label.get("action_config", []) if isinstance(label, Mapping) else None
        if not isinstance(steps, list):
            raise EpisodeError("must be a list", episode=eid, file=str(info), field="label_info.action_config")
        out = []
        for i, step in enumerate(steps):
            key = f"label_info.action_config[{i}]"
            try:
                start, end = int(step["start_frame"]), int(step["end_frame"])
                text, skill = str(step.get("action_text", "")), str(step.get("skill", ""))
            except (KeyError, TypeError, ValueError) as exc:
                raise EpisodeError(f"malformed action segment ({exc!r})", episode=eid, file=str(info),
                                   field=key) from None
            if self.config.clip_subtasks:
                start, end = max(start, 0), min(end, n - 1)
            if not 0 <= start <= end < n:
                raise EpisodeError(f"frames [{start}, {end}] outside the episode's [0, {n - 1}]", episode=eid,
                                   file=str(info), field=key)
            out.append(Subtask(start, end, text, skill))
        return tuple(out)

    def _cameras(self, task: str, ep: str, eid: str, n: int) -> dict[str, Mp4Video]:
        cams = {}
        for name in self.config.cameras:
            path = video_path(self.root, task, ep, CAMERA_FILES[name])
            field = f"videos/{CAMERA_FILES[name]}.mp4"
            video = Mp4Video(path)
            if self.config.check_video != "none":
                try:
                    frames, _, _ = video.probe()
                    if self.config.check_video == "decode":
                        frames = sum(1 for _ in video.iter_frames())  # decodes every frame
                except VideoError as exc:
                    raise EpisodeError(f"camera {name!r}: {exc}", episode=eid, file=str(path), field=field) from None
                if frames and abs(frames - n) > self.config.video_frame_tolerance:
                    raise EpisodeError(f"camera {name!r} has {frames} frames but the state has {n}", episode=eid,
                                       file=str(path), field=field)
            cams[name] = video
        return cams

    def load(self, episode_id: str) -> SourceEpisode:
        """Read one episode (cameras stay lazy; their headers are probed when ``check_video`` asks).

        Raises:
            EpisodeError: naming the file, the episode and the key that is wrong (also for an id that is
                not an episode of this dataset).
        """
        c = self.config
        task, ep = self._split(episode_id)
        if not (safe_id(task) and safe_id(ep)):
            raise EpisodeError("unsafe task or episode id (path components only)", episode=episode_id,
                               file=str(task_info_path(self.root, task)), field="episode_id")
        entry = self._entry(task, ep, episode_id)
        h5 = proprio_path(self.root, task, ep)
        pro = read_proprio(h5, episode_id, fps=c.fps, fps_tolerance=c.fps_tolerance, max_gap_s=c.max_gap_s,
                           quaternion_order=c.quaternion_order, quat_norm_tolerance=c.quat_norm_tolerance,
                           check_actions=c.check_actions)
        n = pro.timestamps_ns.shape[0]
        closure, kind = effector_closure(pro.effector, c.gripper_full_opening_mm, c.dexterous, episode=episode_id,
                                         file=str(h5), key=EFFECTOR)
        ee_pos, ee_quat = flange_to_ee(pro.flange_pos, pro.flange_quat, np.asarray(c.flange_to_ee_pos, float),
                                       np.asarray(c.flange_to_ee_quat, float))
        check_plausibility(ee_pos, pro.timestamps_ns, c.plausibility, episode=episode_id, file=str(h5))
        info = task_info_path(self.root, task)
        task_name = str(entry.get("task_name", ""))
        scene = str(entry.get("init_scene_text", ""))
        if not task_name:
            raise EpisodeError("missing or empty task_name", episode=episode_id, file=str(info), field="task_name")
        subtasks = self._subtasks(entry, n, episode_id, info)
        cameras = self._cameras(task, ep, episode_id, n)
        meta = dict(pro.meta)
        meta.update(task_name=task_name, scene_text=scene, agibot_episode_id=ep, timestamp_ns0=int(pro.timestamps_ns[0]),
                    flange_pos=pro.flange_pos, flange_quat=pro.flange_quat, effector_state=pro.effector,
                    action_index=pro.action_index, files={"proprio": str(h5), "task_info": str(info)})
        return SourceEpisode(
            episode_id=episode_id, task_id=task,
            timestamps=(pro.timestamps_ns - pro.timestamps_ns[0]).astype(np.float64) * 1e-9,
            ee_pos=ee_pos, ee_quat=ee_quat, closure=closure,
            instruction=c.instruction_template.format(task_name=task_name, scene_text=scene),
            frame=SOURCE_FRAME, fps=c.fps, end_effector=kind, subtasks=subtasks, cameras=cameras, meta=meta)
