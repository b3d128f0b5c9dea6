"""A point-follower retarget model (wrists track their targets through a seeded first-order lag) and
broken variants of it."""

from __future__ import annotations

from typing import Literal

import numpy as np

from trajbooster.core.config import ComponentConfig
from trajbooster.core.interfaces import RetargetModel
from trajbooster.core.rotations import normalize, quat_angle_error
from trajbooster.core.types import Group, Layout, TargetEpisode

from . import Broken

SIDES = ("left", "right")
HANDS = tuple(f"{s}_hand_0_joint" for s in SIDES)


class FollowerConfig(ComponentConfig):
    type: Literal["follower"] = "follower"
    gain: float = 0.5
    noise_std: float = 1e-3
    height: float = 0.74
    max_error: float = 0.2


class Follower(RetargetModel):
    """Each wrist moves a fraction ``gain`` of the way to its target per frame, plus seeded noise (m)."""

    capabilities = frozenset({"batched"})

    @property
    def state_layout(self):
        arms = [Group(f"{s}_arm", tuple(f"{s}_wrist_{a}" for a in "xyz")) for s in SIDES]
        return Layout(tuple(arms) + tuple(Group(f"{s}_hand", (h,)) for s, h in zip(SIDES, HANDS, strict=True)))

    @property
    def action_layout(self):
        return Layout(self.state_layout.groups + (Group("base", ("vx", "vy", "vyaw", "height")),))

    @property
    def hand_joint_names(self):
        return HANDS

    @property
    def batch_size(self):
        return 4

    def _rngs(self, seeds):
        return [np.random.default_rng(s) for s in seeds]

    def retarget(self, episodes, hands, seeds):
        if not len(episodes) == len(hands) == len(seeds):
            raise ValueError(f"got {len(episodes)} episodes, {len(hands)} hand tracks and {len(seeds)} seeds")
        return [self._one(e, h, r) for e, h, r in zip(episodes, hands, self._rngs(seeds), strict=True)]

    def _one(self, ep, hands, rng) -> TargetEpisode:
        c = self.config
        t = ep.num_frames
        target_p, target_q = np.asarray(ep.ee_pos, float), np.asarray(ep.ee_quat, float)
        pos, quat = np.empty_like(target_p), np.empty_like(target_q)
        p, q = target_p[0].copy(), target_q[0].copy()
        for i in range(t):
            p = p + c.gain * (target_p[i] - p) + rng.normal(0.0, c.noise_std, p.shape)
            sign = np.where(np.sum(q * target_q[i], axis=-1, keepdims=True) < 0, -1.0, 1.0)
            q = normalize(q + c.gain * (sign * target_q[i] - q))
            pos[i], quat[i] = p, q
        hand = hands.select(self.hand_joint_names)
        state = np.concatenate([pos.reshape(t, 6), hand], axis=1).astype(np.float32)
        nxt = np.concatenate([state[1:], state[-1:]], axis=0)
        base = np.tile([0.0, 0.0, 0.0, c.height], (t, 1))
        action = np.concatenate([nxt, base], axis=1).astype(np.float32)
        pos_err = np.linalg.norm(pos - target_p, axis=-1)
        valid = np.all(pos_err < c.max_error, axis=1)
        reason = None if valid.all() else f"wrist more than {c.max_error} m from its target at frame {int(np.argmin(valid))}"
        return TargetEpisode(
            episode_id=ep.episode_id, task_id=ep.task_id, instruction=ep.instruction, fps=ep.fps,
            timestamps=np.array(ep.timestamps, dtype=np.float64), state=state, action=action,
            state_layout=self.state_layout, action_layout=self.action_layout,
            ee_target_pos=target_p, ee_target_quat=target_q, ee_pos=pos, ee_quat=quat, pos_err=pos_err,
            rot_err=quat_angle_error(quat, target_q), valid=valid, reason=reason, cameras=ep.cameras)


class DuplicateHandNames(Follower):
    @property
    def hand_joint_names(self):
        return (HANDS[0], HANDS[0])


class NoRobotType(Follower):
    @property
    def robot_type(self):
        return None


class Float64State(Follower):
    def _one(self, ep, hands, rng):
        out = super()._one(ep, hands, rng)
        return _replace(out, state=out.state.astype(np.float64))


class DropsLastFrame(Follower):
    def _one(self, ep, hands, rng):
        out = super()._one(ep, hands, rng)
        return _replace(out, **{k: getattr(out, k)[:-1] for k in _PER_FRAME})


class ResampledTime(Follower):
    def _one(self, ep, hands, rng):
        out = super()._one(ep, hands, rng)
        return _replace(out, timestamps=np.arange(out.num_frames) / 30.0 + 0.01)


class XyzwAchieved(Follower):
    def _one(self, ep, hands, rng):
        out = super()._one(ep, hands, rng)
        return _replace(out, ee_quat=np.concatenate([out.ee_quat[..., 1:], out.ee_quat[..., :1]], axis=-1))


class SignedError(Follower):
    def _one(self, ep, hands, rng):
        out = super()._one(ep, hands, rng)
        return _replace(out, pos_err=(out.ee_pos - out.ee_target_pos)[..., 0])


class ErrorsInMmAndDegrees(Follower):
    def _one(self, ep, hands, rng):
        out = super()._one(ep, hands, rng)
        return _replace(out, pos_err=out.pos_err * 1000.0, rot_err=np.degrees(out.rot_err))


class InvalidWithoutReason(Follower):
    def _one(self, ep, hands, rng):
        out = super()._one(ep, hands, rng)
        valid = out.valid.copy()
        valid[0] = False
        return _replace(out, valid=valid, reason=None)


class OwnLayoutPerEpisode(Follower):
    def _one(self, ep, hands, rng):
        out = super()._one(ep, hands, rng)
        flat = Layout.flat("state", out.state_layout.names)
        return _replace(out, state_layout=flat)


class Unseeded(Follower):
    capabilities = frozenset()

    def _rngs(self, seeds):
        return [np.random.default_rng() for _ in seeds]


class SharedBatchRng(Follower):
    def _rngs(self, seeds):
        rng = np.random.default_rng(seeds[0])
        return [rng for _ in seeds]


class SwappedHandColumns(Follower):
    """The left hand's target written to the right hand's action column and the other way round."""

    def _one(self, ep, hands, rng):
        out = super()._one(ep, hands, rng)
        act = out.action.copy()
        i, j = out.action_layout.indices(HANDS)
        act[:, [i, j]] = act[:, [j, i]]
        return _replace(out, action=act)


class SwappedArmColumns(Follower):
    """The action's left and right wrist columns swapped (hands right)."""

    def _one(self, ep, hands, rng):
        out = super()._one(ep, hands, rng)
        act = out.action.copy()
        act[:, 0:6] = np.concatenate([out.action[:, 3:6], out.action[:, 0:3]], axis=1)
        return _replace(out, action=act)


_PER_FRAME = ("timestamps", "state", "action", "ee_target_pos", "ee_target_quat", "ee_pos", "ee_quat",
              "pos_err", "rot_err", "valid")


def _replace(ep: TargetEpisode, **changes) -> TargetEpisode:
    from dataclasses import replace

    return replace(ep, **changes)


def _cfg() -> FollowerConfig:
    return FollowerConfig()


def REFERENCE() -> Follower:
    return Follower(_cfg())


BROKEN = [
    Broken("check_retarget_layouts", "duplicate hand joint names", lambda: DuplicateHandNames(_cfg())),
    Broken("check_retarget_layouts", "no robot_type", lambda: NoRobotType(_cfg())),
    Broken("check_retarget_output", "float64 state", lambda: Float64State(_cfg())),
    Broken("check_retarget_output", "one frame short", lambda: DropsLastFrame(_cfg())),
    Broken("check_retarget_output", "timestamps not the source's", lambda: ResampledTime(_cfg())),
    Broken("check_retarget_output", "xyzw achieved quaternions", lambda: XyzwAchieved(_cfg())),
    Broken("check_retarget_output", "signed position error", lambda: SignedError(_cfg())),
    Broken("check_retarget_output", "errors in mm and degrees", lambda: ErrorsInMmAndDegrees(_cfg())),
    Broken("check_retarget_output", "invalid frame without a reason", lambda: InvalidWithoutReason(_cfg())),
    Broken("check_retarget_output", "episode layout differs from the model's", lambda: OwnLayoutPerEpisode(_cfg())),
    Broken("check_retarget_deterministic", "unseeded noise", lambda: Unseeded(_cfg())),
    Broken("check_retarget_batched", "one generator shared by the batch", lambda: SharedBatchRng(_cfg())),
    Broken("check_retarget_hand_identity", "hand action columns swapped", lambda: SwappedHandColumns(_cfg())),
    Broken("check_retarget_hand_identity", "arm action columns swapped", lambda: SwappedArmColumns(_cfg())),
]
