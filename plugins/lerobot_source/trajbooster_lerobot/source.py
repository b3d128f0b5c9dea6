"""SourceDataset ``lerobot``: episodes of any local LeRobot v3 dataset.

Per episode and arm: the end-effector pose from pose columns or by forward kinematics of joint columns
(:mod:`.kinematics`), then ``p = R_base (p_ee + R_ee tool_offset) + t_base`` and
``R = R_base R_ee R(ee_rotation)`` in the configured output frame; the gripper channel through its stated
calibration to closure in [0, 1]; the language instruction from the episode's tasks (``meta/tasks.parquet``);
cameras as lazy :class:`~.video.LeRobotVideo` streams. Data are read with lerobot's ``LeRobotDataset``
(offline, PyAV video backend); quaternions leave this module as ``(w, x, y, z)``.
"""

from __future__ import annotations

import logging
import re
from pathlib import Path
from typing import Any, ClassVar

import numpy as np
from scipy.spatial.transform import Rotation

from trajbooster.core.errors import EpisodeError
from trajbooster.core.interfaces import SourceDataset
from trajbooster.core.types import SourceEpisode
from trajbooster_lerobot.channels import resolve
from trajbooster_lerobot.config import Arm, ColumnPose, LeRobotSourceConfig
from trajbooster_lerobot.kinematics import ArmKinematics, urdf_of
from trajbooster_lerobot.video import LeRobotVideo

log = logging.getLogger(__name__)
ID_FORMAT = "episode_{:06d}"
_ID = re.compile(r"^episode_(\d{6,})$")
QUAT_NORM_TOL = 1e-2
"""Stored quaternions whose norm is further than this from 1 are an error (others are renormalised)."""
CLOSURE_SLACK = 0.05
"""Gripper values beyond the calibration by more than this share of its range are recorded as a warning."""


def _wxyz(rot: np.ndarray) -> np.ndarray:
    q = Rotation.from_matrix(rot).as_quat()[..., [3, 0, 1, 2]]
    return q * np.where(q[..., :1] < 0, -1.0, 1.0)


def _matrix(quat_wxyz) -> np.ndarray:
    q = np.asarray(quat_wxyz, float)
    return Rotation.from_quat(q[..., [1, 2, 3, 0]]).as_matrix()


class LeRobotSource(SourceDataset):
    """Any LeRobot v3 dataset as source episodes (see the module docstring and the plugin README)."""

    capabilities: ClassVar[frozenset[str]] = frozenset({"video"})

    def __init__(self, config: LeRobotSourceConfig):
        super().__init__(config)
        self.config: LeRobotSourceConfig = config
        if not config.cameras:
            self.capabilities = frozenset()
        self._meta = None
        self._data = None
        self._kin: dict[str, ArmKinematics] = {}

    # metadata ------------------------------------------------------------------------------------------
    @property
    def repo_id(self) -> str:
        return self.config.repo_id or f"local/{Path(self.config.root).name}"

    @property
    def meta(self):
        """LeRobot's ``LeRobotDatasetMetadata`` of the dataset (read once)."""
        if self._meta is None:
            from lerobot.datasets.lerobot_dataset import LeRobotDatasetMetadata

            self._meta = LeRobotDatasetMetadata(self.repo_id, root=self.config.root)
        return self._meta

    @classmethod
    def camera_names(cls, config: LeRobotSourceConfig) -> tuple[str, ...]:
        return tuple(config.cameras)

    @classmethod
    def check_config(cls, config: LeRobotSourceConfig) -> list[tuple[str, str]]:
        """The dataset exists, every column and channel resolves, URDFs, frames and joints exist."""
        import json

        info_file = Path(config.root) / "meta" / "info.json"
        if not info_file.is_file():
            return [("root", f"{config.root} is not a LeRobot dataset (no meta/info.json)")]
        info = json.loads(info_file.read_text())
        if not str(info.get("codebase_version", "")).startswith("v3"):
            return [("root", f"{config.root} is LeRobot {info.get('codebase_version')}; convert it to v3.0 with "
                             "python -m lerobot.datasets.v30.convert_dataset_v21_to_v30")]
        features = info.get("features", {})
        problems = []
        total = int(info.get("total_episodes", 0))
        missing = [i for i in config.episodes or [] if not 0 <= i < total]
        if missing:
            problems.append(("episodes", f"episode indices {missing[:5]} not in the dataset (0..{total - 1})"))
        for side in ("left", "right"):
            arm = getattr(config, side)
            if arm is None:
                continue
            try:
                _ArmReader(arm, features)
            except ValueError as exc:
                problems.append((side, str(exc)))
        videos = sorted(k for k, f in features.items() if f.get("dtype") == "video")
        for name, key in config.cameras.items():
            if key not in videos:
                problems.append((f"cameras.{name}", f"no video feature {key!r}; video features are {videos}"))
        return problems

    def episode_ids(self) -> list[str]:
        total = self.meta.total_episodes
        chosen = range(total) if self.config.episodes is None else self.config.episodes
        return [ID_FORMAT.format(i) for i in chosen if 0 <= i < total]  # others: check_config names them

    # data -------------------------------------------------------------------------------------------------
    def _dataset(self, episode_id: str):
        if self._data is None:
            from lerobot.datasets.lerobot_dataset import LeRobotDataset

            try:
                ds = LeRobotDataset(self.repo_id, root=self.config.root, video_backend=self.config.video_backend)
            except Exception as exc:  # a truncated or foreign parquet file: bad input, not a bug here
                raise EpisodeError(f"LeRobot cannot open the dataset's data files ({type(exc).__name__}: {exc})",
                                   episode=episode_id, file=str(Path(self.config.root) / "data"),
                                   field="data") from exc
            self._data = ds.hf_dataset.with_format("numpy")
        return self._data

    def _inside(self, rel: Path, episode_id: str, what: str) -> Path:
        """``root / rel``, refused when the dataset's path template leads outside the dataset folder."""
        root = Path(self.config.root).resolve()
        path = (root / rel).resolve()
        if not path.is_relative_to(root):
            raise EpisodeError(f"{what} path {rel} leads outside the dataset folder {root}", episode=episode_id,
                               file=str(root / "meta" / "info.json"), field=what)
        return path

    def _readers(self) -> dict[str, _ArmReader]:
        return {side: _ArmReader(getattr(self.config, side), self.meta.features, self._kin)
                for side in ("left", "right") if getattr(self.config, side) is not None}

    def load(self, episode_id: str) -> SourceEpisode:
        """Read one episode; a bad one raises :class:`EpisodeError` naming the file and field."""
        m = _ID.match(episode_id)
        if m is None or episode_id not in self.episode_ids():
            raise EpisodeError(f"no episode {episode_id!r} in {self.config.root} (ids are episode_NNNNNN)",
                               episode=episode_id, file=str(self.config.root))
        index = int(m.group(1))
        meta = self.meta
        ep = meta.episodes[index]
        data_file = str(self._inside(meta.get_data_file_path(index), episode_id, "data_path"))
        try:
            readers = self._readers()
        except ValueError as exc:
            raise EpisodeError(str(exc), episode=episode_id, file=str(Path(self.config.root) / "meta/info.json"),
                               field="features") from exc
        video_files = {}  # checked before LeRobot opens the dataset (it would look for missing videos on the hub)
        for name, key in self.config.cameras.items():
            if key not in meta.video_keys:
                raise EpisodeError(f"no video feature {key!r}; video features are {meta.video_keys}",
                                   episode=episode_id, file=str(self.config.root), field=f"cameras.{name}")
            video_files[name] = self._inside(meta.get_video_file_path(index, key), episode_id, "video_path")
        start, stop = int(ep["dataset_from_index"]), int(ep["dataset_to_index"])
        rows = self._dataset(episode_id)[start:stop]
        if not np.array_equal(np.asarray(rows["episode_index"]).reshape(-1), np.full(stop - start, index)):
            raise EpisodeError(f"rows {start}..{stop} of the data do not all belong to episode {index}",
                               episode=episode_id, file=data_file, field="episode_index")

        def column(name: str) -> np.ndarray:
            try:
                arr = np.asarray(rows[name], dtype=np.float64)
            except (KeyError, ValueError, TypeError) as exc:
                raise EpisodeError(f"cannot read column ({exc})", episode=episode_id, file=data_file,
                                   field=name) from exc
            return arr.reshape(arr.shape[0], -1)

        ts = column("timestamp")[:, 0]
        if ts.size < 2:
            raise EpisodeError(f"{ts.size} frames; need at least 2", episode=episode_id, file=data_file,
                               field="timestamp")
        steps = np.diff(ts)
        if not np.isfinite(ts).all() or (steps <= 0).any():
            bad = int(np.argmax(~np.isfinite(ts[1:]) | (steps <= 0))) + 1
            raise EpisodeError(f"timestamps not strictly increasing at frame {bad}", episode=episode_id,
                               file=data_file, field="timestamp")
        T = ts.size
        pos = np.empty((T, 2, 3))
        quat = np.empty((T, 2, 4))
        closure = np.zeros((T, 2))
        warnings: list[str] = []
        for h, side in enumerate(("left", "right")):
            if side not in readers:
                idle = self.config.idle_hand
                pos[:, h] = idle.position
                quat[:, h] = np.asarray(idle.quat_wxyz) / np.linalg.norm(idle.quat_wxyz)
                continue
            p, q, c, warn = readers[side].read(column, episode_id, data_file, side)
            pos[:, h], quat[:, h], closure[:, h] = p, q, c
            warnings += warn
        cameras = {name: LeRobotVideo(video_files[name], float(ep[f"videos/{key}/from_timestamp"]), T, meta.fps,
                                      backend=self.config.video_backend)
                   for name, key in self.config.cameras.items()}
        tasks = list(ep["tasks"]) if ep.get("tasks") is not None else []
        if not tasks:
            raise EpisodeError("episode has no task (language instruction)", episode=episode_id,
                               file=str(Path(self.config.root) / "meta/episodes"), field="tasks")
        task_index = int(meta.tasks.loc[tasks[0]]["task_index"]) if tasks[0] in meta.tasks.index else -1
        return SourceEpisode(
            episode_id=episode_id, task_id=f"task_{task_index}", timestamps=ts - ts[0], ee_pos=pos, ee_quat=quat,
            closure=closure, instruction="; ".join(tasks), frame=self.config.frame, fps=float(meta.fps),
            end_effector=self.config.end_effector, cameras=cameras,
            meta={"dataset": str(self.config.root), "episode_index": index, "data_file": data_file,
                  "robot_type": meta.robot_type, "warnings": warnings})


class _ArmReader:
    """Resolves one arm's channels against the dataset's features once; reads its poses per episode."""

    def __init__(self, arm: Arm, features: dict[str, Any], kin_cache: dict | None = None):
        self.arm = arm
        pose = arm.pose
        if isinstance(pose, ColumnPose):
            self.pos_idx = resolve(features, pose.position.column, pose.position.channels)
            self.rot_idx = resolve(features, pose.rotation.column, pose.rotation.channels)
        else:
            self.joint_idx = resolve(features, pose.column, list(pose.joints.values()))
            urdf = urdf_of(pose)
            key = f"{urdf}|{pose.ee_frame}|{','.join(pose.joints)}"
            cache = kin_cache if kin_cache is not None else {}
            if key not in cache:
                cache[key] = ArmKinematics(urdf, pose.ee_frame, tuple(pose.joints))
            self.kin = cache[key]
        if arm.gripper is not None:
            self.grip_idx = resolve(features, arm.gripper.column, [arm.gripper.channel])[0]
        self.base_rot = _matrix(arm.base.quat_wxyz)
        self.base_pos = np.asarray(arm.base.position, float)
        self.ee_rot = _matrix(arm.ee_rotation)

    @staticmethod
    def _finite(arr: np.ndarray, column: str, episode: str, file: str) -> np.ndarray:
        bad = ~np.isfinite(arr)
        if bad.any():
            frame, ch = np.argwhere(bad)[0]
            raise EpisodeError(f"non-finite value at frame {frame}, channel {ch} of the selected channels",
                               episode=episode, file=file, field=column)
        return arr

    def read(self, column, episode: str, file: str, side: str):
        arm, pose = self.arm, self.arm.pose
        warnings = []
        if isinstance(pose, ColumnPose):
            p = self._finite(column(pose.position.column)[:, self.pos_idx], pose.position.column, episode, file)
            p = p * pose.position_scale
            r = self._finite(column(pose.rotation.column)[:, self.rot_idx], pose.rotation.column, episode, file)
            if pose.rotation_format == "rotvec":
                rot = Rotation.from_rotvec(r).as_matrix()
            else:
                norm = np.linalg.norm(r, axis=1)
                if (np.abs(norm - 1.0) > QUAT_NORM_TOL).any():
                    f = int(np.argmax(np.abs(norm - 1.0)))
                    raise EpisodeError(f"{side} quaternion at frame {f} has norm {norm[f]:.4g}, not 1",
                                       episode=episode, file=file, field=pose.rotation.column)
                xyzw = r if pose.rotation_format == "quat_xyzw" else r[:, [1, 2, 3, 0]]
                rot = Rotation.from_quat(xyzw).as_matrix()
        else:
            q = self._finite(column(pose.column)[:, self.joint_idx], pose.column, episode, file)
            if pose.joint_unit == "deg":
                q = np.radians(q)
            q = q + np.asarray([pose.joint_offsets.get(j, 0.0) for j in pose.joints])
            p, rot = self.kin.poses(q)
        p = p + rot @ np.asarray(arm.tool_offset, float)
        pos = p @ self.base_rot.T + self.base_pos
        rot = self.base_rot @ rot @ self.ee_rot
        closure = np.zeros(p.shape[0])
        if arm.gripper is not None:
            g = arm.gripper
            v = self._finite(column(g.column)[:, [self.grip_idx]], g.column, episode, file)[:, 0]
            raw = (v - g.open) / (g.closed - g.open)
            out = (raw < -CLOSURE_SLACK) | (raw > 1 + CLOSURE_SLACK)
            if out.any():
                warnings.append(f"{side} gripper ({g.column} channel {g.channel}) leaves its calibration "
                                f"[open {g.open:g}, closed {g.closed:g}] in {int(out.sum())} frames "
                                f"(range {v.min():.4g}..{v.max():.4g}); clipped to [0, 1]")
            closure = np.clip(raw, 0.0, 1.0)
        return pos, _wxyz(rot), closure, warnings
