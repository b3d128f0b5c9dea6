"""Training and benchmark references: G1 arm motions, augmented in height (and base path) with PCHIP.

Seed motions (Algorithm 1, stage 1) are G1-domain upper-body motions: smooth random arm joint trajectories
(PCHIP through random waypoints around a manipulation posture, starting at the default pose) turned into
wrist poses relative to a standing pelvis by Pinocchio forward kinematics. Augmentation puts them on a base
path ``[x, y, yaw, h]``: the pelvis height follows a PCHIP curve through random waypoints in
``[min_height, stand_height]`` (the wrists get the same offset, their heights clipped to
``[0.15, 1.25]`` m), and for mobile references the base also walks and turns along a PCHIP velocity
profile, so the wrists end up beyond arm's reach of the start. The base path is kept in
:attr:`Reference.base`: it is what the heuristic labels are computed from (:mod:`.labels`), never shown
to the manager.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from pydantic import BaseModel, ConfigDict, Field
from scipy.interpolate import PchipInterpolator

from trajbooster.core.rotations import matrix_to_quat, quat_multiply, slerp
from trajbooster_g1.retarget.reference import Reference, yaw_quat
from trajbooster_g1.robot import names
from trajbooster_g1.robot.pin_model import G1Pinocchio

_PITCH, _ROLL, _YAW, _ELBOW = 0, 1, 2, 3
ARM_CENTER = np.array([-0.5, 0.15, 0.0, 0.5, 0.0, 0.0, 0.0])
"""Left-arm waypoint centre (rad), motor order; the right arm mirrors roll and yaw joints."""
ARM_SPREAD = np.array([0.6, 0.25, 0.4, 0.5, 0.6, 0.5, 0.5])
"""Half-width of the uniform waypoint distribution per joint (rad)."""
_MIRROR = np.array([1, -1, -1, 1, -1, 1, -1])


class TrajectoryConfig(BaseModel):
    """How references are generated (times in s, lengths in m, angles in rad)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    duration_s: float = Field(6.0, gt=0, description="length of the augmented motion")
    blend_s: float = Field(0.5, ge=0, description="blend from the robot's start pose to the motion")
    waypoint_s: tuple[float, float] = Field((0.8, 1.6), description="range of time between arm waypoints")
    height_waypoint_s: float = Field(1.5, gt=0, description="time between height waypoints")
    min_height: float = Field(0.34, description="lowest pelvis height of the augmentation")
    mobile_min_height: float | None = Field(
        0.70, description="lowest pelvis height of mobile paths (None: min_height); the model-based worker "
                          "walks from 0.74 m up (a trained HOMIE worker from ~0.58 m): lower walking paths "
                          "cannot be tracked")
    stand_height: float = Field(0.76, description="standing pelvis height")
    stand_prob: float = Field(0.3, ge=0, le=1, description="probability that a height waypoint is standing")
    hand_z: tuple[float, float] = Field((0.15, 1.25), description="wrist heights are clipped to this range")
    mobile: bool = Field(False, description="also walk and turn the base")
    mobile_still_s: float = Field(
        0.5, ge=0, description="the base of a mobile path stands this long after the blend before it moves, so a "
                               "worker that waits after a reset (model_based: settle_time 0.8 s) follows it from "
                               "its start")
    max_speed: tuple[float, float, float] = Field(
        (0.25, 0.1, 0.3), description="largest |vx|, |vy|, |vyaw| of mobile paths (inside the walking model_based "
                                      "worker's 0.3 / 0.15 / 0.4, so the base path can be followed)")
    seed_dataset: Path | None = Field(None, description="G1 LeRobot dataset whose arm motions seed the references; "
                                                        "None: generated arm motions")


def arm_motion(rng: np.random.Generator, times: np.ndarray, cfg: TrajectoryConfig, robot: G1Pinocchio
               ) -> tuple[np.ndarray, np.ndarray]:
    """Random smooth arm motion, wrist poses relative to the standing pelvis frame (pelvis at the origin).

    Returns:
        ``(K, 2, 3)`` positions (m) and ``(K, 2, 4)`` wxyz orientations, starting at the default arm pose.
    """
    t_end = times[-1]
    knots = [0.0]
    while knots[-1] < t_end:
        knots.append(knots[-1] + rng.uniform(*cfg.waypoint_s))
    lo, hi = robot.model.lowerPositionLimit, robot.model.upperPositionLimit
    iq_l, iq_r = robot.q_index(names.LEFT_ARM), robot.q_index(names.RIGHT_ARM)
    wl = ARM_CENTER + rng.uniform(-1, 1, (len(knots), 7)) * ARM_SPREAD
    wr = (ARM_CENTER + rng.uniform(-1, 1, (len(knots), 7)) * ARM_SPREAD) * _MIRROR
    wl[0], wr[0] = 0.0, 0.0
    wl, wr = np.clip(wl, lo[iq_l], hi[iq_l]), np.clip(wr, lo[iq_r], hi[iq_r])
    ql, qr = PchipInterpolator(knots, wl)(times), PchipInterpolator(knots, wr)(times)
    return _fk(robot, np.concatenate([ql, qr], 1))


def data_arm_motion(rng: np.random.Generator, times: np.ndarray, motions: list[np.ndarray], fps: float,
                    robot: G1Pinocchio) -> tuple[np.ndarray, np.ndarray]:
    """A random window of a recorded arm motion (``(T, 14)`` at ``fps``), resampled to ``times`` and put
    through forward kinematics (standing pelvis at the origin); shorter episodes hold their last frame."""
    q = motions[int(rng.integers(len(motions)))]
    span = times[-1] - times[0]
    t_data = np.arange(len(q)) / fps
    start = rng.uniform(0.0, max(t_data[-1] - span, 0.0))
    tq = np.clip(start + times - times[0], 0.0, t_data[-1])
    arm = np.stack([np.interp(tq, t_data, q[:, j]) for j in range(14)], -1)
    return _fk(robot, arm)


def _fk(robot: G1Pinocchio, arm: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(K, 14)`` arm joints (:data:`names.ARM_JOINTS`) -> wrist poses relative to the standing pelvis."""
    iq = robot.q_index(names.ARM_JOINTS)
    q = robot.make_q()
    pos, rot = np.empty((len(arm), 2, 3)), np.empty((len(arm), 2, 3, 3))
    for k in range(len(arm)):
        q[iq] = arm[k]
        pos[k], rot[k] = robot.ee_poses(q)
    return pos, matrix_to_quat(rot)


def base_path(rng: np.random.Generator, times: np.ndarray, cfg: TrajectoryConfig) -> np.ndarray:
    """``(K, 4)`` base path ``[x, y, yaw, h]`` starting standing at the origin facing +x."""
    t_end = times[-1]
    hk = np.arange(0.0, t_end + cfg.height_waypoint_s, cfg.height_waypoint_s)
    low = cfg.mobile_min_height if cfg.mobile and cfg.mobile_min_height is not None else cfg.min_height
    hv = rng.uniform(low, cfg.stand_height, hk.size)
    hv[rng.uniform(size=hk.size) < cfg.stand_prob] = cfg.stand_height
    hv[0] = cfg.stand_height
    out = np.zeros((times.size, 4))
    out[:, 3] = PchipInterpolator(hk, hv)(times)
    if cfg.mobile:
        vk = np.arange(0.0, t_end - cfg.mobile_still_s + 2.0, 2.0)
        vel = rng.uniform(-1, 1, (vk.size, 3)) * cfg.max_speed
        vel[:, 0] = np.abs(vel[:, 0]) * np.where(rng.uniform(size=vk.size) < 0.8, 1, -0.5)
        vel[0] = 0.0
        # the velocity profile starts after the still lead-in (zero velocity at its first knot, so v is smooth)
        moving = (times >= cfg.mobile_still_s)[:, None]
        v = np.where(moving, PchipInterpolator(vk, vel)(times - cfg.mobile_still_s), 0.0)
        dt = np.diff(times, prepend=times[0])
        yaw = np.cumsum(v[:, 2] * dt)
        c, s = np.cos(yaw), np.sin(yaw)
        out[:, 0] = np.cumsum((c * v[:, 0] - s * v[:, 1]) * dt)
        out[:, 1] = np.cumsum((s * v[:, 0] + c * v[:, 1]) * dt)
        out[:, 2] = yaw
    return out


def make_reference(rng: np.random.Generator, cfg: TrajectoryConfig, start_pos: np.ndarray, start_quat: np.ndarray,
                   dt: float, robot: G1Pinocchio, motions: tuple[list[np.ndarray], float] | None = None
                   ) -> Reference:
    """One augmented reference: a blend from the robot's start wrist poses, then the motion on its base path.

    Args:
        rng: Random generator of this reference.
        cfg: Generation settings.
        start_pos: ``(2, 3)`` wrist positions at reset (world). start_quat: ``(2, 4)`` orientations.
        dt: Control period (s).
        robot: Pinocchio model used for forward kinematics.
        motions: Recorded arm motions and their frame rate (:func:`~.seed_data.load_arm_motions`); None
            generates arm motions.
    """
    times = np.arange(int(round(cfg.duration_s / dt)) + 1) * dt
    if motions is None:
        rel_pos, rel_quat = arm_motion(rng, times, cfg, robot)
    else:
        rel_pos, rel_quat = data_arm_motion(rng, times, motions[0], motions[1], robot)
    base = base_path(rng, times, cfg)
    c, s = np.cos(base[:, 2])[:, None], np.sin(base[:, 2])[:, None]
    x, y, z = rel_pos[..., 0], rel_pos[..., 1], rel_pos[..., 2] + base[:, 3:4]
    pos = np.stack([base[:, 0:1] + c * x - s * y, base[:, 1:2] + s * x + c * y, np.clip(z, *cfg.hand_z)], -1)
    quat = quat_multiply(yaw_quat(base[:, 2])[:, None], rel_quat)
    nb = int(round(cfg.blend_s / dt))
    w = np.linspace(0, 1, nb + 2)[1:-1]
    w = w * w * (3 - 2 * w)
    bpos = start_pos[None] + w[:, None, None] * (pos[0] - start_pos)[None]
    bquat = np.stack([slerp(np.array([0.0, 1.0]), np.stack([start_quat[h], pos_sign(start_quat[h], quat[0, h])]), w)
                      for h in range(2)], 1) if nb else np.zeros((0, 2, 4))
    bbase = np.repeat(base[:1], nb, 0)
    return Reference(dt=dt, pos=np.concatenate([bpos, pos]), quat=np.concatenate([bquat, quat]),
                     hands=np.zeros((nb + times.size, 0)), hand_names=(), traj_start=nb,
                     source_times=(nb + np.arange(times.size)) * dt, base=np.concatenate([bbase, base]))


def pos_sign(q_ref: np.ndarray, q: np.ndarray) -> np.ndarray:
    """``q`` on the same hemisphere as ``q_ref``."""
    return -q if float(np.dot(q_ref, q)) < 0 else q
