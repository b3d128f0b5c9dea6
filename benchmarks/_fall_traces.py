"""The balance state of the ``model_based`` walking worker in the seconds before each fall, as a figure.

:class:`FallTraces` keeps, per environment, a ring buffer of the last ``seconds`` of: the measured pelvis pitch
and roll and the IK's pelvis pitch (heading frame, deg), the measured CoM minus the worker's CoM reference
(heading frame, cm), the tilt of the supporting sole (deg) and the support share of the left foot. A fall
copies the buffer out; :meth:`FallTraces.plot` draws one row per fall. It reads the worker's state
(``heading``, ``com_ref``, ``support``, ``ik.q``), so it is specific to that worker.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from trajbooster.core.rotations import quat_to_matrix, to_heading_frame
from trajbooster_g1.robot import names
from trajbooster_g1.workers.model_based.leg_ik import rot_z

FIELDS = ("pitch", "pitch_ik", "roll", "com_err_x", "com_err_y", "sole_tilt", "left_share")


def _heading_frame_angles(rot: np.ndarray, yaw: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Pitch and roll (deg) of ``(N, 3, 3)`` rotations expressed in the heading frames with yaw ``yaw``."""
    m = np.swapaxes(rot_z(yaw), -1, -2) @ rot
    return np.degrees(np.arcsin(np.clip(-m[:, 2, 0], -1, 1))), np.degrees(np.arctan2(m[:, 2, 1], m[:, 2, 2]))


class FallTraces:
    """Ring buffers of the balance state of ``sim.num_envs`` environments (see the module docstring).

    Args:
        sim: The :class:`~trajbooster_g1.sim.VecSim` being stepped.
        worker: Its ``model_based`` worker.
        seconds: How much history each fall keeps (s).
    """

    def __init__(self, sim, worker, seconds: float = 2.0):
        self.sim, self.worker = sim, worker
        self.length = int(round(seconds / sim.dt))
        self.buffer = np.full((sim.num_envs, self.length, len(FIELDS)), np.nan)
        self.count = 0
        self.falls: list[tuple[int, float, np.ndarray]] = []
        self._feet = [sim.model.body(b).id for b in names.FOOT_BODIES]

    def record(self, obs) -> None:
        """Append the state after a step (``obs`` its observation)."""
        w = self.worker
        yaw = w.heading
        pitch, roll = _heading_frame_angles(quat_to_matrix(obs.base_quat), yaw)
        pitch_ik, _ = _heading_frame_angles(Rotation.from_quat(w.ik.q[:, 3:7]).as_matrix(), yaw)  # Pinocchio: xyzw
        err = 100 * to_heading_frame(obs.com_pos[:, :2] - w.com_ref, yaw)
        stance = np.argmax(w.support, axis=1)
        tilt = np.array([np.degrees(np.arccos(np.clip(d.xmat[self._feet[k]][8], -1, 1)))
                         for d, k in zip(self.sim.datas, stance, strict=True)])
        row = np.column_stack([pitch, pitch_ik, roll, err[:, 0], err[:, 1], tilt, w.support[:, 0]])
        self.buffer[:, self.count % self.length] = row
        self.count += 1

    def keep(self, env: int, time_s: float) -> None:
        """Copy out environment ``env``'s history for a fall at ``time_s``, then clear it."""
        order = (np.arange(self.length) + self.count) % self.length
        self.falls.append((env, time_s, self.buffer[env, order].copy()))
        self.buffer[env] = np.nan

    def plot(self, path: Path, max_falls: int = 6, title: str = "") -> Path | None:
        """One row per fall (the first ``max_falls``): pelvis pitch (measured, IK) and roll, CoM error, sole
        tilt and the left foot's support share, over the seconds before the fall. None without falls."""
        if not self.falls:
            return None
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        rows = self.falls[:max_falls]
        t = (np.arange(self.length) - self.length + 1) * self.sim.dt
        fig, axes = plt.subplots(len(rows), 3, figsize=(13, 2.2 * len(rows)), sharex=True, squeeze=False)
        col = {f: i for i, f in enumerate(FIELDS)}
        for (env, time_s, h), ax in zip(rows, axes, strict=True):
            ax[0].plot(t, h[:, col["pitch"]], label="pelvis pitch")
            ax[0].plot(t, h[:, col["pitch_ik"]], "--", label="IK pelvis pitch")
            ax[0].plot(t, h[:, col["roll"]], label="pelvis roll")
            ax[0].set_ylabel(f"env {env}, fall {time_s:.1f} s\ndeg")
            ax[1].plot(t, h[:, col["com_err_x"]], label="CoM - reference, forward")
            ax[1].plot(t, h[:, col["com_err_y"]], label="lateral")
            ax[1].set_ylabel("cm")
            ax[2].plot(t, h[:, col["sole_tilt"]], label="supporting sole tilt (deg)")
            ax[2].plot(t, 10 * h[:, col["left_share"]], ":", label="left support share x 10")
        for a, head in zip(axes[0], ("pelvis attitude", "CoM error (heading frame)", "stance sole"), strict=True):
            a.set_title(head)
            a.legend(fontsize=7, loc="upper left")
        for a in axes[-1]:
            a.set_xlabel("s before the fall")
        if title:
            fig.suptitle(title)
        fig.tight_layout()
        path.parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(path, dpi=80)
        plt.close(fig)
        return path
