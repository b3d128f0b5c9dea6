"""Kinematic replay of a retargeted G1 episode: MuJoCo ``qpos`` per frame from a TargetEpisode.

The state layout of ``g1_hierarchical`` holds the arm, hand and leg joints and the pelvis pose, but not the
three waist joints, which its arm IK also moves. They are recovered here: per frame, a few Gauss-Newton steps
on the waist angles (warm-started from the previous frame, clamped to the joint limits) make both ``*_ee``
sites match the achieved wrist poses the episode records (``ee_pos``/``ee_quat``, workspace = world frame).
"""

from __future__ import annotations

import mujoco
import numpy as np

from trajbooster.core.errors import EpisodeError
from trajbooster.core.types import TargetEpisode
from trajbooster_g1.robot import names

STATE_GROUPS = ("left_arm", "right_arm", "left_hand", "right_hand", "legs", "base_pose")
"""State groups the replay reads."""
ROT_WEIGHT = 0.1
"""Weight of the wrist orientation residual (m per rad) in the waist fit."""


def _quat_err(q: np.ndarray, q_ref: np.ndarray) -> np.ndarray:
    """Rotation vector taking ``q`` to ``q_ref`` (world frame), both wxyz."""
    res = np.zeros(3)
    neg = np.zeros(4)
    mujoco.mju_negQuat(neg, q)
    dq = np.zeros(4)
    mujoco.mju_mulQuat(dq, q_ref, neg)
    mujoco.mju_quat2Vel(res, dq, 1.0)
    return res


class Replayer:
    """Turns the state rows of a TargetEpisode into MuJoCo configurations of ``model``.

    Args:
        model: A G1 model from :func:`trajbooster_g1.demos.scene.build_scene_model` (or any model with the
            G1's joint names, a free joint on the pelvis and the ``*_ee`` sites).
        iterations: Gauss-Newton steps of the waist fit per frame.
    """

    def __init__(self, model: mujoco.MjModel, iterations: int = 3):
        self.model = model
        self.data = mujoco.MjData(model)
        self.iterations = iterations
        self.free_adr = int(model.joint("floating_base").qposadr[0])
        self.waist_q = np.array([model.joint(n).qposadr[0] for n in names.WAIST_JOINTS])
        self.waist_v = np.array([model.joint(n).dofadr[0] for n in names.WAIST_JOINTS])
        self.waist_lo = np.array([model.joint(n).range[0] for n in names.WAIST_JOINTS])
        self.waist_hi = np.array([model.joint(n).range[1] for n in names.WAIST_JOINTS])
        self.sites = [model.site(s).id for s in names.EE_SITES]

    def columns(self, ep: TargetEpisode) -> tuple[np.ndarray, np.ndarray]:
        """``(qpos addresses, state columns)`` of the replayed joints.

        Raises:
            EpisodeError: a needed state group or joint is missing (names the episode and field).
        """
        lay = ep.state_layout
        adr, cols = [], []
        for g in STATE_GROUPS:
            try:
                group = lay.group(g)
            except KeyError as exc:
                raise EpisodeError(str(exc), episode=ep.episode_id, field="state_layout") from None
            if g == "base_pose":
                if tuple(group.names) != ("x", "y", "z", "qw", "qx", "qy", "qz"):
                    raise EpisodeError(f"base_pose must be x y z qw qx qy qz, got {list(group.names)}",
                                       episode=ep.episode_id, field="state_layout.base_pose")
                continue
            for n in group.names:
                try:
                    adr.append(int(self.model.joint(n).qposadr[0]))
                except KeyError:
                    raise EpisodeError(f"unknown G1 joint {n!r}", episode=ep.episode_id,
                                       field=f"state_layout.{g}") from None
                cols.append(lay.index(n))
        return np.array(adr), np.array(cols)

    def qpos(self, ep: TargetEpisode) -> np.ndarray:
        """``(T, nq)`` configurations: state joints and pelvis pose, fitted waist, other joints at zero.

        Raises:
            EpisodeError: missing state groups, or a state with NaN.
        """
        adr, cols = self.columns(ep)
        state = np.asarray(ep.state, float)
        if not np.all(np.isfinite(state)):
            raise EpisodeError("state holds NaN or inf", episode=ep.episode_id, field="state")
        base = state[:, ep.state_layout.slice("base_pose")]
        m, d = self.model, self.data
        out = np.zeros((ep.num_frames, m.nq))
        waist = np.zeros(3)
        jac_p = np.zeros((3, m.nv))
        jac_r = np.zeros((3, m.nv))
        for t in range(ep.num_frames):
            d.qpos[:] = 0.0
            d.qpos[adr] = state[t, cols]
            d.qpos[self.free_adr:self.free_adr + 3] = base[t, :3]
            d.qpos[self.free_adr + 3:self.free_adr + 7] = base[t, 3:] / np.linalg.norm(base[t, 3:])
            for _ in range(self.iterations):
                d.qpos[self.waist_q] = waist
                mujoco.mj_kinematics(m, d)
                mujoco.mj_comPos(m, d)
                rows, res = [], []
                for h, sid in enumerate(self.sites):
                    mujoco.mj_jacSite(m, d, jac_p, jac_r, sid)
                    q_site = np.zeros(4)
                    mujoco.mju_mat2Quat(q_site, d.site_xmat[sid])
                    rows += [jac_p[:, self.waist_v], ROT_WEIGHT * jac_r[:, self.waist_v]]
                    res += [ep.ee_pos[t, h] - d.site_xpos[sid], ROT_WEIGHT * _quat_err(q_site, ep.ee_quat[t, h])]
                step = np.linalg.lstsq(np.concatenate(rows), np.concatenate(res), rcond=None)[0]
                waist = np.clip(waist + step, self.waist_lo, self.waist_hi)
            d.qpos[self.waist_q] = waist
            out[t] = d.qpos
        return out
