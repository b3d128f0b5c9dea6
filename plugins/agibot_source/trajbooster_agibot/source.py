"""SourceDataset ``agibot``: episodes of the raw Agibot-World layout.

Per episode: timestamps from ``/timestamp`` (ns -> s from the first frame, rate checked against the
configured fps); left/right flange poses from ``/state/end/*`` (file quaternion order -> wxyz) composed
with the configured flange -> EE offset (default: the gripper's grasp centre, 0.143 m along the flange z
axis), in the frame ``"agibot_base"`` (Agibot robot base, z up); closure from the commanded gripper
closure, the measured gripper opening (mm) or the dexterous-hand thumb-index flexion; the instruction from
``task_info`` and its ``label_info.action_config`` (exclusive ends) as subtasks; camera streams opened
lazily; waist, head, base pose, arm joints, camera parameters and what was accepted with doubt
(``meta["warnings"]``) kept in ``meta``.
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
from trajbooster_agibot.camera_params import read_camera_parameters
from trajbooster_agibot.closure import effector_closure, flange_to_ee
from trajbooster_agibot.config import CAMERA_FILES, AgibotSourceConfig
from trajbooster_agibot.layout import (
    TaskIndex,
    composite_id,
    proprio_parts,
    safe_id,
    scan,
    task_info_path,
    video_parts,
)
from trajbooster_agibot.plausibility import check_plausibility
from trajbooster_agibot.proprio import EFFECTOR, read_proprio
from trajbooster_agibot.selection import select
from trajbooster_agibot.storage import DatasetFiles

log = logging.getLogger(__name__)
SOURCE_FRAME = "agibot_base"


def _is_file(ref) -> bool:
    try:
        return ref.is_file()
    except OSError:  # unreadable: the video check then reports why, for this episode
        return False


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
        self.files = DatasetFiles(self.root)
        self._tasks: dict[str, TaskIndex] | None = None
        self._selected: list[tuple[str, str]] | None = None

    @classmethod
    def check_config(cls, config: AgibotSourceConfig) -> list[tuple[str, str]]:
        root = Path(config.root) if config.root is not None else sample_root()
        if not DatasetFiles(root).has_layout():
            return [("root", f"{root} is not an Agibot-World root (no task_info/ or proprio_stats/, as folders "
                             f"or inside .tar archives)")]
        return []

    # selection --------------------------------------------------------------------------------
    @property
    def tasks(self) -> dict[str, TaskIndex]:
        """The scanned task index (task_info entries and proprio folders)."""
        if self._tasks is None:
            self._tasks = scan(self.files)
        return self._tasks

    def _selection(self) -> list[tuple[str, str]]:
        if self._selected is None:
            c = self.config
            self._selected = select(self.files, self.tasks, task_ids=c.task_ids, episode_ids=c.episode_ids,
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

    def _subtasks(self, entry: Mapping[str, Any], n: int, eid: str, info: Path,
                  warnings: list[str]) -> tuple[Subtask, ...]:
        """``label_info.action_config`` -> subtasks. AgiBot-World's ``end_frame`` is exclusive (consecutive
        segments share their boundary frame, e.g. 8-218 and 218-436; the last may end at N), so a segment
        covers frames ``start_frame .. end_frame - 1`` (the core's :class:`Subtask` is inclusive)."""
        label = entry.get("label_info", {})
        steps = label.get("action_config", []) if isinstance(label, Mapping) else None
        if not isinstance(steps, list):
            raise EpisodeError("must be a list", episode=eid, file=str(info), field="label_info.action_config")
        out: list[Subtask] = []
        for i, step in enumerate(steps):
            key = f"label_info.action_config[{i}]"
            if not isinstance(step, Mapping):
                raise EpisodeError(f"must be an object, got {type(step).__name__}", episode=eid, file=str(info),
                                   field=key)
            frames = []
            for name in ("start_frame", "end_frame"):
                value = step.get(name)
                # bool is an int subclass, and int("8") or int(8.7) would hide a malformed file
                if isinstance(value, bool) or not isinstance(value, int):
                    raise EpisodeError(f"must be an integer frame number, got {value!r}", episode=eid,
                                       file=str(info), field=f"{key}.{name}")
                frames.append(value)
            start, end = frames
            text, skill = step.get("action_text", ""), step.get("skill", "")
            for name, value in (("action_text", text), ("skill", skill)):
                if not isinstance(value, str):
                    raise EpisodeError(f"must be a string, got {type(value).__name__}", episode=eid,
                                       file=str(info), field=f"{key}.{name}")
            if self.config.clip_subtasks:
                start, end = max(start, 0), min(end, n)
            if not 0 <= start < end <= n:
                raise EpisodeError(f"frames [{start}, {end}) outside the episode's [0, {n}) or empty", episode=eid,
                                   file=str(info), field=key)
            if out and start < out[-1].end_frame + 1:
                warnings.append(f"{info.name} {key}: frames [{start}, {end}) overlap the previous segment, "
                                f"which ends at {out[-1].end_frame + 1}")
            out.append(Subtask(start, end - 1, text, skill))
        return tuple(out)

    def _cameras(self, task: str, ep: str, eid: str, n: int) -> tuple[dict[str, Mp4Video], dict[str, str]]:
        cams, files = {}, {}
        for name in self.config.cameras:
            stems = CAMERA_FILES[name]
            refs = [self.files.file(*video_parts(task, ep, s)) for s in stems]
            path = next((p for p in refs if _is_file(p)), refs[0])
            field = "videos/" + video_parts(task, ep, stems[refs.index(path)])[-1]
            video = Mp4Video(path)
            if self.config.check_video != "none":
                try:
                    frames, fps, _ = video.probe()
                    if self.config.check_video == "decode":
                        frames = sum(1 for _ in video.iter_frames())  # decodes every frame
                except VideoError as exc:
                    missing = "" if _is_file(path) else f" (looked for {', '.join(s + '.mp4' for s in stems)})"
                    raise EpisodeError(f"camera {name!r}: {exc}{missing}", episode=eid, file=str(path),
                                       field=field) from None
                if fps and abs(fps - self.config.fps) > self.config.fps_tolerance * self.config.fps:
                    raise EpisodeError(f"camera {name!r} runs at {fps:g} fps but the state at {self.config.fps:g}",
                                       episode=eid, file=str(path), field=field)
                if frames and abs(frames - n) > self.config.video_frame_tolerance:
                    raise EpisodeError(f"camera {name!r} has {frames} frames but the state has {n}", episode=eid,
                                       file=str(path), field=field)
            cams[name] = video
            files[name] = str(path)
        return cams, files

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
        h5 = self.files.file(*proprio_parts(task, ep))
        pro = read_proprio(h5, episode_id, fps=c.fps, fps_tolerance=c.fps_tolerance, max_gap_s=c.max_gap_s,
                           quaternion_order=c.quaternion_order, quat_norm_tolerance=c.quat_norm_tolerance,
                           check_actions=c.check_actions)
        warnings = list(pro.warnings)
        n = pro.timestamps_ns.shape[0]
        closure, kind, closure_note = effector_closure(pro.effector, pro.action_effector, c.gripper, c.dexterous,
                                                       episode=episode_id, file=str(h5), key=EFFECTOR)
        if closure_note.get("clipped_values"):
            warnings.append(f"closure from {closure_note['from']}: {closure_note['clipped_values']} values outside "
                            f"[0, 1] clipped")
        ee_pos, ee_quat = flange_to_ee(pro.flange_pos, pro.flange_quat, np.asarray(c.flange_to_ee_pos, float),
                                       np.asarray(c.flange_to_ee_quat, float))
        check_plausibility(ee_pos, pro.timestamps_ns, c.plausibility, episode=episode_id, file=str(h5))
        info = task_info_path(self.root, task)
        task_name, scene = entry.get("task_name"), entry.get("init_scene_text", "")
        if not isinstance(task_name, str) or not task_name.strip():
            raise EpisodeError(f"must be a non-empty string, got {task_name!r}", episode=episode_id, file=str(info),
                               field="task_name")
        if not isinstance(scene, str):
            raise EpisodeError(f"must be a string, got {type(scene).__name__}", episode=episode_id, file=str(info),
                               field="init_scene_text")
        subtasks = self._subtasks(entry, n, episode_id, info, warnings)
        cameras, video_files = self._cameras(task, ep, episode_id, n)
        cam_params, param_warnings = read_camera_parameters(self.files, task, ep)
        warnings.extend(param_warnings)
        for w in warnings:
            log.warning("episode %s: %s", episode_id, w)
        meta = dict(pro.meta)
        meta.update(task_name=task_name, scene_text=scene, agibot_episode_id=ep, timestamp_ns0=int(pro.timestamps_ns[0]),
                    flange_pos=pro.flange_pos, flange_quat=pro.flange_quat, effector_state=pro.effector,
                    action_index=pro.action_index, closure=closure_note, empty_datasets=list(pro.empty),
                    camera_parameters=cam_params, warnings=warnings,
                    files={"proprio": str(h5), "task_info": str(info), "videos": video_files})
        return SourceEpisode(
            episode_id=episode_id, task_id=task,
            timestamps=(pro.timestamps_ns - pro.timestamps_ns[0]).astype(np.float64) * 1e-9,
            ee_pos=ee_pos, ee_quat=ee_quat, closure=closure,
            instruction=c.instruction_template.format(task_name=task_name, scene_text=scene),
            frame=SOURCE_FRAME, fps=c.fps, end_effector=kind, subtasks=subtasks, cameras=cameras, meta=meta)
