"""The reference timeline one environment tracks: hold, blend to the first frame, then the episode at 50 Hz.

A mapped source episode (``"target_workspace"`` frame: origin on the floor below the pelvis at the start,
x forward, z up, i.e. the sim world frame) is turned into wrist targets on the control grid
``t_k = k * dt``:

* ``[0, hold_s)``: the robot's own wrist poses at reset (it settles);
* ``[hold_s, hold_s + blend_s)``: a smoothstep blend from those poses to the first source frame (positions
  linearly, orientations by slerp);
* then the source frames resampled from their timestamps onto the control grid (positions linearly,
  orientations by slerp, hand joints linearly) until the last source timestamp.

Source frame ``i`` sits at control time ``t0 + (timestamps[i] - timestamps[0])`` with ``t0 = hold_s + blend_s``
(:attr:`Reference.source_times`), which is where outputs are sampled back at the source rate.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from trajbooster.core.errors import EpisodeError
from trajbooster.core.rotations import normalize, quat_multiply, slerp
from trajbooster.core.types import JointTrajectory, SourceEpisode


@dataclass(frozen=True)
class Reference:
    """Wrist and hand targets of one environment on the control grid.

    Attributes:
        dt: Control period (s).
        pos: ``(K, 2, 3)`` wrist target positions, world frame (m), hand axis [left, right].
        quat: ``(K, 2, 4)`` wrist target orientations, world frame, wxyz.
        hands: ``(K, J)`` hand joint targets (rad), columns :attr:`hand_names`.
        hand_names: Hand joint names.
        traj_start: First control step of the source trajectory (after hold and blend).
        source_times: ``(T,)`` control-grid time (s) of each source frame.
        base: ``(K, 4)`` base path ``[x, y, yaw, h]`` the reference was generated from, when known (training
            and benchmark trajectories); None for source episodes.
    """

    dt: float
    pos: np.ndarray
    quat: np.ndarray
    hands: np.ndarray
    hand_names: tuple[str, ...]
    traj_start: int
    source_times: np.ndarray
    base: np.ndarray | None = None

    @property
    def num_steps(self) -> int:
        """Number of control steps ``K``."""
        return int(self.pos.shape[0])

    @property
    def times(self) -> np.ndarray:
        """``(K,)`` control-grid times (s)."""
        return np.arange(self.num_steps) * self.dt

    def at(self, k: np.ndarray | int) -> tuple[np.ndarray, np.ndarray]:
        """Targets at control step(s) ``k`` (clamped to the last step): ``(..., 2, 3)``, ``(..., 2, 4)``."""
        k = np.clip(k, 0, self.num_steps - 1)
        return self.pos[k], self.quat[k]


def check_episode(episode: SourceEpisode, hands: JointTrajectory, hand_names: tuple[str, ...]) -> np.ndarray:
    """Validate a mapped episode and its hand targets; return the ``(T, J)`` hand targets in ``hand_names`` order.

    Raises:
        EpisodeError: naming the episode and field (frame, shapes, NaN, timestamps, quaternion norms, hands).
    """
    eid = episode.episode_id

    def bad(msg: str, field: str) -> EpisodeError:
        return EpisodeError(msg, episode=eid, field=field)

    if episode.frame != "target_workspace":
        raise bad(f"episode is in frame {episode.frame!r}; map it into 'target_workspace' first", "frame")
    t = np.asarray(episode.timestamps, float)
    n = t.shape[0]
    if n < 2:
        raise bad(f"needs at least 2 frames, got {n}", "timestamps")
    if not np.all(np.diff(t) > 0):
        raise bad("timestamps are not strictly increasing", "timestamps")
    for name, shape in (("ee_pos", (n, 2, 3)), ("ee_quat", (n, 2, 4))):
        arr = np.asarray(getattr(episode, name))
        if arr.shape != shape:
            raise bad(f"shape {arr.shape}, expected {shape}", name)
        if not np.all(np.isfinite(arr)):
            raise bad("holds NaN or inf", name)
    norms = np.linalg.norm(episode.ee_quat, axis=-1)
    if np.any(np.abs(norms - 1.0) > 1e-3):
        i = int(np.argmax(np.abs(norms - 1.0)))
        raise bad(f"quaternion of frame {i // 2} is not unit (norm {norms.flat[i]:.4f})", "ee_quat")
    if hands.positions.shape[0] != n:
        raise bad(f"hand targets have {hands.positions.shape[0]} rows for {n} frames", "hands")
    try:
        h = hands.select(hand_names)
    except KeyError as exc:
        raise bad(str(exc.args[0]), "hands") from None
    if not np.all(np.isfinite(h)):
        raise bad("hand targets hold NaN or inf", "hands")
    return h


def _smoothstep(s: np.ndarray) -> np.ndarray:
    s = np.clip(s, 0.0, 1.0)
    return s * s * (3.0 - 2.0 * s)


def _blend_quat(q0: np.ndarray, q1: np.ndarray, w: np.ndarray) -> np.ndarray:
    """Slerp ``(2, 4)`` -> ``(2, 4)`` at weights ``(K,)``: ``(K, 2, 4)``."""
    out = np.empty((w.shape[0], 2, 4))
    for h in range(2):
        out[:, h] = slerp(np.array([0.0, 1.0]), np.stack([q0[h], q1[h]]), w)
    return out


def build_reference(episode: SourceEpisode, hands: np.ndarray, hand_names: tuple[str, ...],
                    start_pos: np.ndarray, start_quat: np.ndarray, start_hands: np.ndarray, *,
                    dt: float, hold_s: float = 1.0, blend_s: float = 1.0, z_offset: float = 0.0) -> Reference:
    """Build the control-grid reference of one episode.

    Args:
        episode: Mapped episode (validated with :func:`check_episode`).
        hands: ``(T, J)`` hand joint targets in ``hand_names`` order.
        hand_names: Hand joint names.
        start_pos: ``(2, 3)`` wrist positions of the robot at reset (world, m).
        start_quat: ``(2, 4)`` wrist orientations at reset (world, wxyz).
        start_hands: ``(J,)`` hand joints at reset (rad).
        dt: Control period (s).
        hold_s: Hold time at the start pose (s).
        blend_s: Blend time from the start pose to the first frame (s).
        z_offset: Added to every target height (m).
    """
    t = np.asarray(episode.timestamps, float) - float(episode.timestamps[0])
    pos = np.asarray(episode.ee_pos, float).copy()
    pos[..., 2] += z_offset
    quat = normalize(np.asarray(episode.ee_quat, float))
    n_hold, n_blend = int(round(hold_s / dt)), int(round(blend_s / dt))
    t0 = (n_hold + n_blend) * dt
    n_traj = int(np.floor(t[-1] / dt + 1e-9)) + 1
    tk = np.arange(n_traj) * dt
    if tk[-1] < t[-1] - 1e-9:  # cover the last source frame
        tk = np.append(tk, tk[-1] + dt)
    traj_pos = np.stack([np.stack([np.interp(tk, t, pos[:, h, c]) for c in range(3)], -1) for h in range(2)], 1)
    traj_quat = np.stack([slerp(t, quat[:, h], tk) for h in range(2)], 1)
    traj_hands = np.stack([np.interp(tk, t, hands[:, j]) for j in range(hands.shape[1])], -1) \
        if hands.shape[1] else np.zeros((tk.shape[0], 0))
    w = _smoothstep((np.arange(n_blend) + 1) / max(n_blend, 1))
    blend_pos = start_pos[None] + w[:, None, None] * (traj_pos[0] - start_pos)[None]
    blend_quat = _blend_quat(start_quat, _same_hemisphere(start_quat, traj_quat[0]), w)
    blend_hands = start_hands[None] + w[:, None] * (traj_hands[0] - start_hands)[None]
    ref_pos = np.concatenate([np.repeat(start_pos[None], n_hold, 0), blend_pos, traj_pos])
    ref_quat = np.concatenate([np.repeat(start_quat[None], n_hold, 0), blend_quat, traj_quat])
    ref_hands = np.concatenate([np.repeat(start_hands[None], n_hold, 0), blend_hands, traj_hands])
    return Reference(dt=dt, pos=ref_pos, quat=normalize(ref_quat), hands=ref_hands, hand_names=tuple(hand_names),
                     traj_start=n_hold + n_blend, source_times=t0 + t)


def _same_hemisphere(q_ref: np.ndarray, q: np.ndarray) -> np.ndarray:
    """``q`` with signs flipped where it is on the other hemisphere from ``q_ref`` (both ``(..., 4)``)."""
    return np.where(np.sum(q_ref * q, axis=-1, keepdims=True) < 0, -q, q)


def yaw_quat(yaw: np.ndarray) -> np.ndarray:
    """``(..., 4)`` wxyz quaternions of rotations by ``yaw`` (rad) about world z."""
    yaw = np.asarray(yaw, float)
    return np.stack([np.cos(yaw / 2), np.zeros_like(yaw), np.zeros_like(yaw), np.sin(yaw / 2)], -1)


def compose_yaw(yaw: np.ndarray, quat: np.ndarray) -> np.ndarray:
    """Rotate ``(..., 4)`` orientations by ``(...)`` yaw angles about world z."""
    return quat_multiply(yaw_quat(yaw), quat)
