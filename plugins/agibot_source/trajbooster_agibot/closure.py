"""Hand closure in ``[0, 1]`` (0 open, 1 closed) from Agibot effector states, and the flange -> EE offset."""

from __future__ import annotations

import numpy as np

from trajbooster.core.errors import EpisodeError
from trajbooster.core.rotations import quat_multiply, quat_to_matrix
from trajbooster_agibot.config import DexterousConfig, GripperConfig


def state_closure(opening_mm: np.ndarray, open_mm: float, closed_mm: float) -> np.ndarray:
    """``(N, 2)`` state opening in mm -> ``(N, 2)`` closure, linear from ``open_mm`` (0) to ``closed_mm`` (1),
    unclipped (either order: the direction follows from which of the two is larger)."""
    return (opening_mm - open_mm) / (closed_mm - open_mm)


def gripper_closure(effector: np.ndarray, action: np.ndarray | None,
                    cfg: GripperConfig) -> tuple[np.ndarray, dict[str, object]]:
    """Gripper closure in ``[0, 1]`` and a record of how it was obtained (see :class:`GripperConfig`).

    Args:
        effector: ``(N, 2)`` ``/state/effector/position`` opening, mm.
        action: ``(N, 2)`` ``/action/effector/position`` (0 open .. 1 closed), or None when unusable.
        cfg: The calibration settings.

    Returns:
        ``(N, 2)`` closure clipped to ``[0, 1]``, and ``{"from", "open_mm", "closed_mm", "clipped_values"}``
        (``from`` is ``"action"``, ``"state_fixed"`` or ``"state_per_episode"``; clipped values were outside
        ``[0, 1]`` before clipping).

    Raises:
        ValueError: ``closure_from: action`` but the file has no usable effector action.
    """
    note: dict[str, object]
    if action is not None and cfg.closure_from in ("auto", "action"):
        raw, note = action, {"from": "action"}
    elif cfg.closure_from == "action":
        raise ValueError("closure_from is 'action' but /action/effector/position is absent, empty or unusable")
    else:
        lo, hi = cfg.open_mm, cfg.closed_mm
        how = "state_fixed"
        if cfg.calibration == "per_episode" and float(np.ptp(effector)) >= cfg.min_span_mm:
            lo, hi = (float(effector.min()), float(effector.max()))[:: 1 if cfg.closed_mm > cfg.open_mm else -1]
            how = "state_per_episode"
        raw, note = state_closure(effector, lo, hi), {"from": how, "open_mm": lo, "closed_mm": hi}
    note["clipped_values"] = int(((raw < 0.0) | (raw > 1.0)).sum())
    return np.clip(raw, 0.0, 1.0), note


def dexterous_closure(angles: np.ndarray, cfg: DexterousConfig) -> np.ndarray:
    """``(N, 2 * J)`` hand joint angles in rad -> ``(N, 2)`` thumb-index closure (see :class:`DexterousConfig`)."""
    n, j = angles.shape[0], cfg.joints_per_hand
    per_hand = angles.reshape(n, 2, j)
    cols = list(cfg.thumb_joints) + list(cfg.index_joints)
    flex = (per_hand[:, :, cols] - cfg.open_rad) / (cfg.closed_rad - cfg.open_rad)
    return np.clip(flex, 0.0, 1.0).mean(axis=2)


def effector_closure(effector: np.ndarray, action: np.ndarray | None, gripper: GripperConfig,
                     dex: DexterousConfig, *, episode: str, file: str,
                     key: str) -> tuple[np.ndarray, str, dict[str, object]]:
    """Closure, end-effector kind (``"gripper"`` or ``"dexterous"``, from the effector state's width) and
    how the closure was obtained.

    Raises:
        EpisodeError: a width that is neither 2 (grippers) nor ``2 * dex.joints_per_hand``, or a closure
            source that the file cannot give.
    """
    width = effector.shape[1]
    if width == 2:
        try:
            closure, note = gripper_closure(effector, action, gripper)
        except ValueError as exc:
            raise EpisodeError(str(exc), episode=episode, file=file, field="/action/effector/position") from None
        return closure, "gripper", note
    if width == 2 * dex.joints_per_hand:
        return dexterous_closure(effector, dex), "dexterous", {"from": "dexterous_state_joints"}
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
