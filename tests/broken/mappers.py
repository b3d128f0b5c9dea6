"""A z-score / scale / clip workspace mapper (the paper's recipe) and broken variants of it."""

from __future__ import annotations

from typing import Literal

import numpy as np

from trajbooster.core.config import ComponentConfig
from trajbooster.core.errors import EpisodeError
from trajbooster.core.interfaces import WorkspaceMapper
from trajbooster.core.rotations import quat_multiply

from . import Broken


class ZScoreConfig(ComponentConfig):
    type: Literal["zscore"] = "zscore"
    target_mean_x: float = 0.30
    target_std_x: float = 0.06
    beta_y: float = 0.6667
    z_range: tuple[float, float] = (0.15, 1.25)


class ZScoreMapper(WorkspaceMapper):
    """x: z-score aligned to target statistics; y: scaled; z: clipped. Orientations kept."""

    capabilities = frozenset({"fittable"})

    def __init__(self, config):
        super().__init__(config)
        self.stats: dict | None = None

    def fit(self, episodes) -> None:
        xs = np.concatenate([np.asarray(e.ee_pos)[..., 0].ravel() for e in episodes])
        self.stats = {"mean_x": float(xs.mean()), "std_x": float(xs.std()), "frames": int(xs.size)}

    @property
    def fitted(self) -> bool:
        return self.stats is not None

    def map(self, episode):
        if self.stats is None:
            raise RuntimeError("ZScoreMapper.map called before fit()")
        pos = np.asarray(episode.ee_pos, dtype=np.float64)
        for name in ("ee_pos", "ee_quat", "closure"):
            arr = np.asarray(getattr(episode, name))
            if not np.all(np.isfinite(arr)):
                frame = int(np.argwhere(~np.isfinite(arr))[0][0])
                raise EpisodeError(f"non-finite value at frame {frame}", episode=episode.episode_id, field=name)
        c = self.config
        out = pos.copy()
        out[..., 0] = (pos[..., 0] - self.stats["mean_x"]) / self.stats["std_x"] * c.target_std_x + c.target_mean_x
        out[..., 1] = pos[..., 1] * c.beta_y
        out[..., 2] = np.clip(pos[..., 2], *c.z_range)
        clipped = np.any(out[..., 2] != pos[..., 2], axis=1)
        return episode.replace(ee_pos=out, frame=self.target_frame, clipped=clipped)

    def state_dict(self):
        return dict(self.stats or {})

    def load_state_dict(self, state) -> None:
        self.stats = {"mean_x": float(state["mean_x"]), "std_x": float(state["std_x"]),
                      "frames": int(state["frames"])}


class NeverFitted(ZScoreMapper):
    @property
    def fitted(self) -> bool:
        return False


class KeepsSourceFrame(ZScoreMapper):
    def map(self, episode):
        return super().map(episode).replace(frame=episode.frame)


class ClippedAsInt(ZScoreMapper):
    def map(self, episode):
        out = super().map(episode)
        return out.replace(clipped=out.clipped.astype(np.int64))


class DropsLastFrame(ZScoreMapper):
    def map(self, episode):
        out = super().map(episode)
        return out.replace(timestamps=out.timestamps[:-1], ee_pos=out.ee_pos[:-1], ee_quat=out.ee_quat[:-1],
                           closure=out.closure[:-1], clipped=out.clipped[:-1])


class Jitter(ZScoreMapper):
    def map(self, episode):
        out = super().map(episode)
        return out.replace(ee_pos=out.ee_pos + np.random.default_rng().normal(0, 1e-6, out.ee_pos.shape))


class NumpyState(ZScoreMapper):
    def state_dict(self):
        return {k: np.asarray(v) for k, v in self.stats.items()}


class ForgetsState(ZScoreMapper):
    def load_state_dict(self, state) -> None:
        self.stats = {"mean_x": 0.0, "std_x": 1.0, "frames": 0}


class NanPassesThrough(ZScoreMapper):
    def map(self, episode):
        return super().map(episode.replace(ee_pos=np.nan_to_num(episode.ee_pos, nan=0.45)))


class NanValueError(ZScoreMapper):
    def map(self, episode):
        if not np.all(np.isfinite(episode.ee_pos)):
            raise ValueError("positions contain NaN")
        return super().map(episode)


class XyzwOutput(ZScoreMapper):
    def map(self, episode):
        out = super().map(episode)
        return out.replace(ee_quat=np.concatenate([out.ee_quat[..., 1:], out.ee_quat[..., :1]], axis=-1))


class NanQuatPassesThrough(ZScoreMapper):
    """Checks positions only: a NaN quaternion reaches the retarget model."""

    def map(self, episode):
        return super().map(episode.replace(ee_quat=np.nan_to_num(episode.ee_quat, nan=0.5)))


class NanClosurePassesThrough(ZScoreMapper):
    def map(self, episode):
        out = super().map(episode.replace(closure=np.nan_to_num(episode.closure, nan=0.0)))
        return out.replace(closure=episode.closure)


class SwappedPositions(ZScoreMapper):
    """Left and right positions swapped (orientations and closures kept)."""

    def map(self, episode):
        out = super().map(episode)
        return out.replace(ee_pos=out.ee_pos[:, ::-1].copy())


class UnmappedPositions(ZScoreMapper):
    """Positions passed through unmapped (never clipped, so never flagged)."""

    def map(self, episode):
        out = super().map(episode)
        return out.replace(ee_pos=np.array(episode.ee_pos, dtype=np.float64),
                           clipped=np.zeros(episode.num_frames, bool))


class DeclaredIdentity(UnmappedPositions):
    """Not broken: passes positions through and says so."""

    capabilities = frozenset({"fittable", "identity"})


class NeverFlagsClipped(ZScoreMapper):
    def map(self, episode):
        out = super().map(episode)
        return out.replace(clipped=np.zeros(episode.num_frames, bool))


class FlagsEveryFrame(ZScoreMapper):
    """Flags every frame of an episode once one frame is clipped."""

    def map(self, episode):
        out = super().map(episode)
        return out.replace(clipped=np.full(episode.num_frames, bool(out.clipped.any())))


class FlagsWithoutClipping(ZScoreMapper):
    """Flags the out-of-range frames but lets the positions through unclipped."""

    def map(self, episode):
        out = super().map(episode)
        c = self.config
        pos = np.array(out.ee_pos, copy=True)
        pos[..., 2] = np.asarray(episode.ee_pos)[..., 2]
        return out.replace(ee_pos=pos, clipped=np.any((pos[..., 2] < c.z_range[0]) | (pos[..., 2] > c.z_range[1]),
                                                      axis=1))


class ConstantFrameRotation(ZScoreMapper):
    """Not broken: a constant rotation of the frame keeps frame-to-frame angles (shows the check is fair)."""

    def map(self, episode):
        out = super().map(episode)
        yaw = np.array([np.cos(0.3), 0.0, 0.0, np.sin(0.3)])
        return out.replace(ee_quat=quat_multiply(yaw[None, None], out.ee_quat))


def _cfg() -> ZScoreConfig:
    return ZScoreConfig()


def REFERENCE() -> ZScoreMapper:
    return ZScoreMapper(_cfg())


ALSO_CORRECT = [lambda: ConstantFrameRotation(_cfg()), lambda: DeclaredIdentity(_cfg())]

BROKEN = [
    Broken("check_mapper_fit", "fitted stays False", lambda: NeverFitted(_cfg())),
    Broken("check_mapper_map_valid", "frame not the target frame", lambda: KeepsSourceFrame(_cfg())),
    Broken("check_mapper_map_valid", "clipped as int", lambda: ClippedAsInt(_cfg())),
    Broken("check_mapper_map_valid", "drops the last frame", lambda: DropsLastFrame(_cfg())),
    Broken("check_mapper_deterministic", "jitter on every map", lambda: Jitter(_cfg())),
    Broken("check_mapper_state_dict_round_trip", "numpy values in state_dict", lambda: NumpyState(_cfg())),
    Broken("check_mapper_state_dict_round_trip", "load_state_dict ignores the state", lambda: ForgetsState(_cfg())),
    Broken("check_mapper_nan_input", "NaN silently replaced", lambda: NanPassesThrough(_cfg())),
    Broken("check_mapper_nan_input", "ValueError instead of EpisodeError", lambda: NanValueError(_cfg())),
    Broken("check_mapper_nan_input", "NaN quaternion passes through", lambda: NanQuatPassesThrough(_cfg())),
    Broken("check_mapper_nan_input", "NaN closure passes through", lambda: NanClosurePassesThrough(_cfg())),
    Broken("check_mapper_keeps_rotation_rates", "xyzw quaternions out", lambda: XyzwOutput(_cfg())),
    Broken("check_mapper_hand_identity", "left and right positions swapped", lambda: SwappedPositions(_cfg())),
    Broken("check_mapper_changes_positions", "positions unmapped", lambda: UnmappedPositions(_cfg())),
    Broken("check_mapper_clipped_exact", "clipped never flagged", lambda: NeverFlagsClipped(_cfg())),
    Broken("check_mapper_clipped_exact", "every frame flagged", lambda: FlagsEveryFrame(_cfg())),
    Broken("check_mapper_clipped_exact", "flagged but not clipped", lambda: FlagsWithoutClipping(_cfg())),
]
