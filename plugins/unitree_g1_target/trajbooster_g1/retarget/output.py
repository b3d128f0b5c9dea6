"""From a 50 Hz control trace back to a :class:`~trajbooster.core.types.TargetEpisode` at the source rate."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from trajbooster.core.rotations import normalize, quat_angle_error, slerp
from trajbooster.core.types import Group, Layout, SourceEpisode, TargetEpisode
from trajbooster_g1.retarget.reference import Reference
from trajbooster_g1.robot import names

BASE_CHANNELS = ("vx", "vy", "vyaw", "height")
BASE_POSE_CHANNELS = ("x", "y", "z", "qw", "qx", "qy", "qz")

def layouts(waist: bool = False, action_waist: Sequence[str] | None = None) -> tuple[Layout, Layout]:
    """State and action layouts of retargeted G1 episodes.

    State: measured arm (14), hand (14) and leg (12) joints (rad), [waist (3),] pelvis pose (m, wxyz). Action (the
    GR00T whole-body layout): arm and hand joint targets (rad), [waist targets,] then the manager command
    ``vx, vy`` (m/s, heading frame), ``vyaw`` (rad/s), ``height`` (pelvis height, m). The waist groups are optional
    because the GR00T layout has none, while an arm IK that solves the waist moves it (see ``export_waist``).
    ``action_waist``: the waist joints the action holds (default all three; e.g. only the yaw an IK solves).
    """
    joints = (Group("left_arm", names.LEFT_ARM), Group("right_arm", names.RIGHT_ARM),
              Group("left_hand", names.LEFT_HAND), Group("right_hand", names.RIGHT_HAND))
    waist_act = (Group("waist", tuple(action_waist or names.WAIST_JOINTS)),) if waist else ()
    waist = (Group("waist", names.WAIST_JOINTS),) if waist else ()
    pose = Group("base_pose", BASE_POSE_CHANNELS, parts=(
        Group("base_position", BASE_POSE_CHANNELS[:3]),
        Group("base_orientation", BASE_POSE_CHANNELS[3:], rotation_type="quaternion")))
    # The base command is relative as a whole (a reader pads it with zeros: the robot stops), but its height is
    # a set-point: the parts say so channel by channel for readers that use them.
    base = Group("base", BASE_CHANNELS, absolute=False, parts=(
        Group("base_velocity", BASE_CHANNELS[:3], absolute=False), Group("base_height", BASE_CHANNELS[3:])))
    state = Layout(joints + (Group("legs", names.LEG_JOINTS),) + waist + (pose,))
    action = Layout(joints + waist_act + (base,))
    return state, action


STATE_LAYOUT, ACTION_LAYOUT = layouts()
"""The default (GR00T) layouts, without waist groups."""


@dataclass(frozen=True)
class Trace:
    """One environment's control trace. Observations at ``t_k = k dt`` for ``k = 0..S``, issued targets
    for ``k = 0..S-1``.

    Attributes:
        joint_pos: ``(S+1, 43)`` measured joints (:data:`names.ALL_JOINTS` order).
        base_pos: ``(S+1, 3)`` pelvis position (m). base_quat: ``(S+1, 4)`` pelvis orientation, wxyz.
        base_lin_vel: ``(S+1, 3)`` pelvis velocity, world (m/s).
        ee_pos: ``(S+1, 2, 3)``, ee_quat: ``(S+1, 2, 4)`` achieved wrist poses, world.
        arm_target: ``(S, 14)`` issued arm targets. hand_target: ``(S, 14)``. command: ``(S, 4)``.
        end_reason: Why the trace ended early (fall, wrist too far), or None.
        waist_target: ``(S, 3)`` issued waist targets (:data:`names.WAIST_JOINTS`), or None.
    """

    joint_pos: np.ndarray
    base_pos: np.ndarray
    base_quat: np.ndarray
    base_lin_vel: np.ndarray
    ee_pos: np.ndarray
    ee_quat: np.ndarray
    arm_target: np.ndarray
    hand_target: np.ndarray
    command: np.ndarray
    end_reason: str | None
    waist_target: np.ndarray | None = None


def _interp(times: np.ndarray, values: np.ndarray, t: np.ndarray) -> np.ndarray:
    flat = values.reshape(values.shape[0], -1)
    out = np.stack([np.interp(t, times, flat[:, j]) for j in range(flat.shape[1])], -1)
    return out.reshape((t.shape[0],) + values.shape[1:])


def _slerp_many(times: np.ndarray, quats: np.ndarray, t: np.ndarray) -> np.ndarray:
    if times.shape[0] == 1:
        return np.repeat(quats[:1], t.shape[0], 0)
    return slerp(times, quats, t)


def to_target_episode(episode: SourceEpisode, ref: Reference, trace: Trace, dt: float, *, z_offset: float,
                      max_pos_err: float, limit_tolerance: float, lower: np.ndarray, upper: np.ndarray,
                      waist: bool = False, action_waist: Sequence[str] | None = None) -> TargetEpisode:
    """Sample a trace at the source timestamps and judge every frame.

    Args:
        episode: The mapped source episode.
        ref: Its reference.
        trace: The environment's control trace.
        dt: Control period (s).
        z_offset: The reference's height offset (m); targets are the source frames plus it.
        max_pos_err: A wrist farther than this from its target makes the frame invalid (m).
        limit_tolerance: An arm joint target this close to a limit counts as "at the limit" (rad).
        lower: ``(14,)`` arm joint lower limits (rad). upper: ``(14,)`` upper limits.
        waist: Add the waist groups of :func:`layouts` (needs ``trace.waist_target``).
        action_waist: The waist joints the action holds (:func:`layouts`; default all three).
    """
    s = trace.arm_target.shape[0]
    t_obs = np.arange(s + 1) * dt
    t_src = ref.source_times
    t = np.clip(t_src, 0.0, t_obs[-1])
    col = {n: i for i, n in enumerate(names.ALL_JOINTS)}
    q = _interp(t_obs, trace.joint_pos, t)
    pick = [col[n] for n in names.ARM_JOINTS + names.HAND_JOINTS + names.LEG_JOINTS]
    base_pos = _interp(t_obs, trace.base_pos, t)
    base_quat = _slerp_many(t_obs, trace.base_quat, t)
    waist_q = q[:, [col[n] for n in names.WAIST_JOINTS]]
    state = np.concatenate([q[:, pick]] + ([waist_q] if waist else []) + [base_pos, base_quat], 1)
    t_act = np.arange(max(s, 1)) * dt
    def issued(a: np.ndarray) -> np.ndarray:
        return _interp(t_act, a if s else np.zeros((1, a.shape[1])), np.clip(t_src, 0, t_act[-1]))
    arm, hand, cmd = issued(trace.arm_target), issued(trace.hand_target), issued(trace.command)
    if waist and trace.waist_target is None:
        raise ValueError("waist groups requested but the trace has no waist targets")
    wcols = [names.WAIST_JOINTS.index(n) for n in (action_waist or names.WAIST_JOINTS)]
    action = np.concatenate([arm, hand] + ([issued(trace.waist_target)[:, wcols]] if waist else []) + [cmd], 1)
    ee_pos = _interp(t_obs, trace.ee_pos, t)
    ee_quat = np.stack([_slerp_many(t_obs, trace.ee_quat[:, h], t) for h in range(2)], 1)
    tgt_pos = np.asarray(episode.ee_pos, float) + [0.0, 0.0, z_offset]
    tgt_quat = normalize(np.asarray(episode.ee_quat, float))
    pos_err = np.linalg.norm(ee_pos - tgt_pos, axis=-1)
    rot_err = quat_angle_error(ee_quat, tgt_quat)
    reached = t_src <= t_obs[-1] + 1e-9
    ended = ~reached if trace.end_reason is not None else np.zeros_like(reached)
    far = pos_err > max_pos_err
    at_limit = np.stack([((arm[:, sl] - lower[sl] < limit_tolerance) | (upper[sl] - arm[:, sl] < limit_tolerance)
                          ).any(1) for sl in (slice(0, 7), slice(7, 14))], 1)
    limited = (far & at_limit).any(1)
    valid = ~(ended | far.any(1))
    reason = None
    if trace.end_reason is not None:
        reason = trace.end_reason
    elif not valid.all():
        i = int(np.argmax(~valid))
        h = int(np.argmax(pos_err[i]))
        what = "joint limits" if limited[i] else "target too far"
        clip_t = float(np.asarray(episode.timestamps)[i] - np.asarray(episode.timestamps)[0])
        reason = (f"{what}: {names.SIDES[h]} wrist {pos_err[i, h] * 100:.1f} cm from its target (limit max_pos_err "
                  f"{max_pos_err * 100:.1f} cm) at clip time {clip_t:.2f} s, frame {i} ({int((~valid).sum())} of "
                  f"{valid.size} frames invalid)")
    extras = {"command": cmd, "base_lin_vel": _interp(t_obs, trace.base_lin_vel, t), "waist": waist_q}
    state_layout, action_layout = layouts(waist, action_waist)
    return TargetEpisode(
        episode_id=episode.episode_id, task_id=episode.task_id, instruction=episode.instruction, fps=episode.fps,
        timestamps=np.asarray(episode.timestamps), state=state.astype(np.float32), action=action.astype(np.float32),
        state_layout=state_layout, action_layout=action_layout, ee_target_pos=tgt_pos, ee_target_quat=tgt_quat,
        ee_pos=ee_pos, ee_quat=ee_quat, pos_err=pos_err, rot_err=rot_err, valid=valid, reason=reason,
        cameras=episode.cameras, extras=extras)
