"""Hand closure in ``[0, 1]`` (0 open, 1 closed) from Agibot effector states, and the flange -> EE offset."""

from __future__ import annotations

import numpy as np

from trajbooster.core.errors import EpisodeError
from trajbooster.core.rotations import quat_multiply, quat_to_matrix
from trajbooster_agibot.config import DexterousConfig


def gripper_closure(opening_mm: np.ndarray, full_opening_mm: float) -> np.ndarray:
    """``(N, 2)`` opening in mm (0 = jaws touching) -> ``(N, 2)`` closure ``1 - opening / full``, clipped."""
    return np.clip(1.0 - opening_mm / full_opening_mm, 0.0, 1.0)


def dexterous_closure(angles: np.ndarray, cfg: DexterousConfig) -> np.ndarray:
    """``(N, 2 * J)`` hand joint angles in rad -> ``(N, 2)`` thumb-index closure (see :class:`DexterousConfig`)."""
    n, j = angles.shape[0], cfg.joints_per_hand
    per_hand = angles.reshape(n, 2, j)
    cols = list(cfg.thumb_joints) + list(cfg.index_joints)
    flex = (per_hand[:, :, cols] - cfg.open_rad) / (cfg.closed_rad - cfg.open_rad)
    return np.clip(flex, 0.0, 1.0).mean(axis=2)


def effector_closure(effector: np.ndarray, full_opening_mm: float, dex: DexterousConfig, *, episode: str,
                     file: str, key: str) -> tuple[np.ndarray, str]:
    """Closure and end-effector kind (``"gripper"`` or ``"dexterous"``) from the effector state's width.

    Raises:
        EpisodeError: a width that is neither 2 (grippers) nor ``2 * dex.joints_per_hand``.
    """
    width = effector.shape[1]
    if width == 2:
        return gripper_closure(effector, full_opening_mm), "gripper"
    if width == 2 * dex.joints_per_hand:
        return dexterous_closure(effector, dex), "dexterous"
    raise EpisodeError(f"wrong shape {list(effector.shape)}, expected [N, 2] (gripper, mm) or "
                       f"[N, {2 * dex.joints_per_hand}] (dexterous hand, rad)", episode=episode, file=file, field=key)


def flange_to_ee(flange_pos: np.ndarray, flange_quat: np.ndarray, offset_pos: np.ndarray,
                 offset_quat: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Compose flange poses with a fixed flange -> EE transform.

    Args:
        flange_pos: ``(N, 2, 3)`` flange positions, m.
        flange_quat: ``(N, 2, 4)`` flange orientations, wxyz.
        offset_pos: ``(3,)`` EE origin in the flange frame, m.
        offset_quat: ``(4,)`` EE orientation in the flange frame, wxyz.

    Returns:
        ``(N, 2, 3)`` EE positions and ``(N, 2, 4)`` EE orientations (wxyz, w >= 0), same base frame.
    """
    rot = quat_to_matrix(flange_quat)
    pos = flange_pos + np.einsum("nhij,j->nhi", rot, offset_pos)
    quat = quat_multiply(flange_quat, np.broadcast_to(offset_quat, flange_quat.shape))
    quat = quat / np.linalg.norm(quat, axis=-1, keepdims=True)
    return pos, quat * np.where(quat[..., :1] < 0, -1.0, 1.0)
