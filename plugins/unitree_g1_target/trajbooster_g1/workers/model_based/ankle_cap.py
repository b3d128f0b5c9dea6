"""Keep the ankle torques of the model-based worker within what the soles can carry.

An ankle torque ``tau`` on a foot with normal force ``F_z`` puts the centre of pressure at ``x = tau_pitch /
F_z`` ahead of and ``y = -tau_roll / F_z`` beside the ankle (foot flat, contact wrench balanced by the joint).
A larger torque than the sole allows does not move the centre of pressure any further: it rolls the foot onto
its edge, and the stance foot then loses its grip (turning, slipping) and the leg its reference. Measured in
the walking benchmark: the lateral centre of pressure sat on the sole edge in most single supports and
inverse-dynamics feed-forward spikes (up to several hundred Nm) flipped stance feet over.

:func:`cap_ankle_targets` predicts each ankle's PD-plus-feed-forward torque from the measured joint state and
moves the position target so that the torque stays inside the sole's range for the measured normal force
(a foot in the air gets ``air_torque``, enough to hold its own orientation).
"""

from __future__ import annotations

import numpy as np

from trajbooster_g1.robot import names
from trajbooster_g1.robot.mj_model import FOOT_BOX_CENTER, FOOT_BOX_SIZE

PITCH = np.array([names.LEG_JOINTS.index(f"{s}_ankle_pitch_joint") for s in names.SIDES])
ROLL = np.array([names.LEG_JOINTS.index(f"{s}_ankle_roll_joint") for s in names.SIDES])
# Centre-of-pressure range relative to the ankle axis (m): the sole box is FOOT_BOX_CENTER[0] ahead of it.
_X_RANGE = (FOOT_BOX_CENTER[0] - FOOT_BOX_SIZE[0] / 2, FOOT_BOX_CENTER[0] + FOOT_BOX_SIZE[0] / 2)
_Y_HALF = FOOT_BOX_SIZE[1] / 2


def cap_ankle_targets(q_target: np.ndarray, tau_ff: np.ndarray | None, q: np.ndarray, qd: np.ndarray,
                      foot_force: np.ndarray, kp: np.ndarray, kd: np.ndarray, margin: float = 0.8,
                      air_torque: float = 3.0) -> np.ndarray:
    """Ankle-limited copy of ``q_target``.

    Args:
        q_target: ``(N, 12)`` leg position targets (rad), :data:`names.LEG_JOINTS` order.
        tau_ff: ``(N, 12)`` feed-forward torques (Nm) or None.
        q, qd: ``(N, 12)`` measured leg joint positions (rad) and velocities (rad/s).
        foot_force: ``(N, 2)`` measured normal force per foot (N).
        kp, kd: ``(12,)`` PD gains of the leg joints.
        margin: Share of the sole's half length / width the centre of pressure may use.
        air_torque: Torque bound (Nm) on the ankle of a foot without load.

    Returns:
        ``(N, 12)`` targets with the ankle pitch / roll entries moved so that the predicted torque
        ``kp (q* - q) - kd qd + tau_ff`` stays within the sole's range.
    """
    out = q_target.copy()
    ff = np.zeros_like(q_target) if tau_ff is None else tau_ff
    fz = np.maximum(foot_force, 0.0)
    x_lo, x_hi = _X_RANGE
    c = FOOT_BOX_CENTER[0]
    bounds = (
        (PITCH, c + margin * (x_lo - c), c + margin * (x_hi - c)),   # tau_pitch = x_cop F_z
        (ROLL, -margin * _Y_HALF, margin * _Y_HALF),                  # tau_roll = -y_cop F_z
    )
    for cols, lo, hi in bounds:
        tau = kp[cols] * (q_target[:, cols] - q[:, cols]) - kd[cols] * qd[:, cols] + ff[:, cols]
        capped = np.clip(tau, lo * fz - air_torque, hi * fz + air_torque)
        out[:, cols] += (capped - tau) / kp[cols]
    return out
