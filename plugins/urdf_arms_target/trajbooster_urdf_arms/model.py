"""RetargetModel ``urdf_arms``: mapped hand poses -> joint trajectories of a fixed-base two-arm robot.

Input: episodes in ``"target_workspace"`` (origin on the floor below the robot, x forward, z up; each arm's
URDF root placed there by its ``base``). Per frame and per arm the hand frame is driven to the target pose by
damped least-squares IK (:mod:`.ik`), warm-started at the previous frame's solution, within the URDF's joint
limits; the grippers take the hand mapper's joint targets. There is no dynamics: the robot is kinematic, so
the retarget is deterministic and the seed is not used.

State and action (LeRobot columns, joint names from the URDF with the arm's ``joint_prefix``): groups
``left_arm``, ``right_arm`` (rad, or m for prismatic joints), ``left_gripper``, ``right_gripper``. ``state[t]``
is the pose solved for frame ``t``; ``action[t]`` the pose of frame ``t + 1`` (the position target that takes
the arm there; the last frame repeats itself), the convention of teleoperation datasets.

A frame is invalid when a hand ends more than ``max_pos_err`` from its target (or turned more than
``max_rot_err_deg``), or, with ``self_collision`` (default on), when two collision bodies of the robot touch
(:mod:`.collision`); the reason names the cause (joints at their limits, by name, a target out of reach, or the
touching bodies), the hand, the error, the limit and the clip time.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import ClassVar

import numpy as np

from trajbooster.core.errors import EpisodeError
from trajbooster.core.interfaces import RetargetModel
from trajbooster.core.rotations import matrix_to_quat, normalize, quat_angle_error, quat_to_matrix
from trajbooster.core.types import HANDS, Group, JointTrajectory, Layout, SourceEpisode, TargetEpisode
from trajbooster_urdf_arms.arm import ArmModel, build_arm, urdf_of
from trajbooster_urdf_arms.config import UrdfArmsConfig
from trajbooster_urdf_arms.ik import solve_trajectory
from trajbooster_urdf_arms.presets import arms_of

FRAME = "target_workspace"


def build_arms(config: UrdfArmsConfig) -> tuple[ArmModel, ArmModel]:
    """Both arms of a config, left first.

    Raises:
        ValueError: a preset, URDF, frame or joint that does not resolve, or a joint name used by both arms.
    """
    left, right = arms_of(config.robot, config.left, config.right)
    arms = (build_arm("left", left, right), build_arm("right", right, left))
    names = [n for a in arms for n in a.names + tuple(a.gripper)]
    dups = sorted({n for n in names if names.count(n) > 1})
    if dups:
        raise ValueError(f"joint names {dups} belong to both arms; give the arms different joint_prefix values")
    return arms


class UrdfArmsRetarget(RetargetModel):
    """Kinematic retargeting onto a fixed-base two-arm URDF robot (see the module docstring)."""

    capabilities: ClassVar[frozenset[str]] = frozenset()

    def __init__(self, config: UrdfArmsConfig):
        super().__init__(config)
        self.config: UrdfArmsConfig = config
        self.arms = build_arms(config)
        self._grippers = tuple(tuple(a.gripper) for a in self.arms)
        groups = [Group(f"{a.name}_arm", a.names) for a in self.arms]
        groups += [Group(f"{a.name}_gripper", g) for a, g in zip(self.arms, self._grippers, strict=True) if g]
        self._layout = Layout(tuple(groups))
        self._collision = None
        if config.self_collision:
            from trajbooster_urdf_arms.collision import SelfCollision

            cfgs = arms_of(config.robot, config.left, config.right)
            self._collision = SelfCollision(self.arms, [urdf_of(a) for a in cfgs], [a.joint_prefix for a in cfgs])

    @classmethod
    def check_config(cls, config: UrdfArmsConfig) -> list[tuple[str, str]]:
        try:
            build_arms(config)
        except (ValueError, FileNotFoundError) as exc:
            return [("robot" if config.left is None and config.right is None else "left/right", str(exc))]
        return []

    @property
    def state_layout(self) -> Layout:
        return self._layout

    @property
    def action_layout(self) -> Layout:
        return self._layout

    @property
    def hand_joint_names(self) -> tuple[str, ...]:
        return self._grippers[0] + self._grippers[1]

    @property
    def robot_type(self) -> str:
        return self.config.robot_type or self.config.robot or "urdf_arms"

    def retarget(self, episodes: Sequence[SourceEpisode], hands: Sequence[JointTrajectory],
                 seeds: Sequence[int]) -> list[TargetEpisode]:
        return [self._one(ep, h) for ep, h in zip(episodes, hands, strict=True)]

    def _one(self, ep: SourceEpisode, hands: JointTrajectory) -> TargetEpisode:
        if ep.frame != FRAME:
            raise EpisodeError(f"urdf_arms retargets episodes in {FRAME!r}, got {ep.frame!r}",
                               episode=ep.episode_id, field="frame")
        tgt_pos = np.asarray(ep.ee_pos, float)
        tgt_quat = normalize(np.asarray(ep.ee_quat, float))
        tgt_rot = quat_to_matrix(tgt_quat)
        sols = [solve_trajectory(a, tgt_pos[:, h], tgt_rot[:, h], self.config.ik) for h, a in enumerate(self.arms)]
        ee_pos = np.stack([s.pos for s in sols], 1)
        ee_quat = np.stack([matrix_to_quat(s.rot) for s in sols], 1)
        grip = [self._gripper(hands, h) for h in range(2)]
        state = np.concatenate([sols[0].q, sols[1].q, grip[0], grip[1]], 1)
        action = np.concatenate([state[1:], state[-1:]], 0)
        pos_err = np.linalg.norm(ee_pos - tgt_pos, axis=-1)
        rot_err = quat_angle_error(ee_quat, tgt_quat)
        bad = pos_err > self.config.max_pos_err
        if self.config.max_rot_err_deg is not None:
            bad |= np.degrees(rot_err) > self.config.max_rot_err_deg
        contacts: list[str | None] = [None] * ep.num_frames
        if self._collision is not None:
            contacts = [self._collision.first_contact([s.q[t] for s in sols]) for t in range(ep.num_frames)]
        collide = np.array([c is not None for c in contacts], dtype=bool)
        valid = ~(bad.any(1) | collide)
        reason = None if valid.all() else self._reason(ep, sols, pos_err, rot_err, bad, contacts, valid)
        return TargetEpisode(
            episode_id=ep.episode_id, task_id=ep.task_id, instruction=ep.instruction, fps=ep.fps,
            timestamps=np.asarray(ep.timestamps), state=state.astype(np.float32), action=action.astype(np.float32),
            state_layout=self._layout, action_layout=self._layout, ee_target_pos=tgt_pos, ee_target_quat=tgt_quat,
            ee_pos=ee_pos, ee_quat=ee_quat, pos_err=pos_err, rot_err=rot_err, valid=valid, reason=reason,
            cameras=ep.cameras, extras={"ik_iterations": np.stack([s.iterations for s in sols], 1)})

    def _gripper(self, hands: JointTrajectory, h: int) -> np.ndarray:
        names = self._grippers[h]
        if not names:
            return np.zeros((hands.positions.shape[0], 0))
        return hands.select(names)

    def _reason(self, ep, sols, pos_err, rot_err, bad, contacts, valid) -> str:
        i = int(np.argmax(~valid))
        clip_t = float(np.asarray(ep.timestamps)[i] - np.asarray(ep.timestamps)[0])
        where = f"at clip time {clip_t:.2f} s, frame {i} ({int((~valid).sum())} of {valid.size} frames invalid)"
        if not bad[i].any():
            return f"self-collision: {contacts[i]} {where}"
        h = int(np.argmax(np.where(bad[i], pos_err[i], -1.0)))
        arm, q = self.arms[h], sols[h].q[i]
        tol = self.config.limit_tolerance
        at = [n for n, v, lo, hi in zip(arm.names, q, arm.lower, arm.upper, strict=True)
              if v - lo < tol or hi - v < tol]
        what = f"joint limits ({', '.join(at)})" if at else "target out of reach"
        limit = (f"limit max_pos_err {self.config.max_pos_err * 100:.1f} cm" if pos_err[i, h] >
                 self.config.max_pos_err else f"limit max_rot_err_deg {self.config.max_rot_err_deg:g}")
        return (f"{what}: {HANDS[h]} hand {pos_err[i, h] * 100:.1f} cm / {np.degrees(rot_err[i, h]):.1f} deg from "
                f"its target ({limit}) {where}")

    def contract_episode(self) -> SourceEpisode:
        """The contract kit's input: the synthetic episode's hand motion (relative to its first frame) around
        the hands' poses at the start posture, so it lies within reach."""
        from trajbooster.testing.fixtures import synthetic_episode

        ep = synthetic_episode(0, num_frames=30, frame=FRAME, with_video=False)
        pos = np.asarray(ep.ee_pos, float)
        rot = quat_to_matrix(np.asarray(ep.ee_quat, float))
        out_pos, out_rot = np.empty_like(pos), np.empty_like(rot)
        for h, arm in enumerate(self.arms):
            p0, r0 = arm.fk(arm.q0, arm.model.createData())
            out_pos[:, h] = p0 + (pos[:, h] - pos[:1, h]) * 0.5
            out_rot[:, h] = rot[:, h] @ np.swapaxes(rot[:1, h], -1, -2) @ r0
        return ep.replace(ee_pos=out_pos, ee_quat=matrix_to_quat(out_rot))
