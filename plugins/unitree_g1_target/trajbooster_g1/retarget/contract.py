"""A short mapped episode the standing G1 can reach, for the contract kit and quick tests."""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from trajbooster.core.rotations import from_rotation, quat_multiply
from trajbooster.core.types import SourceEpisode
from trajbooster_g1.sim import SimConfig, VecSim


def start_wrist_poses(sim: SimConfig) -> tuple[np.ndarray, np.ndarray]:
    """World wrist poses ``(2, 3)``, ``(2, 4)`` of the G1 right after a reset (default standing pose)."""
    obs = VecSim(1, sim).observe()
    return obs.ee_pos[0].copy(), obs.ee_quat[0].copy()


def contract_episode(sim: SimConfig, duration: float = 1.5, fps: float = 30.0, episode_id: str = "g1_contract"
                     ) -> SourceEpisode:
    """Both wrists 5 cm forward and 5 cm up from their reset poses, swaying +-3 cm and +-10 deg.

    Returns:
        A ``"target_workspace"`` episode of ``duration * fps`` frames, half-open hands.
    """
    p0, q0 = start_wrist_poses(sim)
    t = np.arange(int(round(duration * fps))) / fps
    phase = 2 * np.pi * t / duration
    pos = np.repeat((p0 + [0.05, 0.0, 0.05])[None], t.size, 0)
    pos[:, :, 1] += 0.03 * np.sin(phase)[:, None] * np.array([1.0, -1.0])
    pos[:, :, 2] += 0.03 * (1 - np.cos(phase))[:, None]
    ang = np.deg2rad(10.0) * np.sin(phase)
    quat = np.empty((t.size, 2, 4))
    for h in range(2):
        rv = np.zeros((t.size, 3))
        rv[:, 1] = ang
        quat[:, h] = quat_multiply(q0[h], from_rotation(Rotation.from_rotvec(rv)))
    return SourceEpisode(episode_id=episode_id, task_id="g1_contract", timestamps=t, ee_pos=pos, ee_quat=quat,
                         closure=np.full((t.size, 2), 0.5), instruction="sway both hands", frame="target_workspace",
                         fps=fps, clipped=np.zeros(t.size, bool))

