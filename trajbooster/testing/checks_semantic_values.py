"""Checks of values against an independent expectation: known rotations, rigid-body kinematics, clipping.

The structural checks hold for a component that gets its numbers wrong in a consistent way (xyzw read as
wxyz, positions passed through unmapped, a clip never flagged). These feed inputs whose right answer is
known without the component's own formulas:

* a ``"writable"`` source must read back known rotations as the same wxyz quaternions, and reject NaN in
  every float field with an :class:`EpisodeError`;
* kinematics must move like a chain of revolute joints: turning one joint by ``theta`` turns each wrist it
  moves by exactly ``theta``, about an axis its displacement is perpendicular to (finite differences of the
  positions against the rotation the quaternions give);
* a workspace mapper must change positions (unless it declares ``"identity"``) and flag ``clipped`` exactly
  on the frames where an output position stops following its input.

Quaternions are read here with scipy (``scalar_first=True``), independently of :mod:`trajbooster.core.rotations`.
"""

from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from trajbooster.core.errors import EpisodeError
from trajbooster.core.types import JointTrajectory
from trajbooster.testing.base import check, ensure, fail
from trajbooster.testing.fixtures import synthetic_episode

QUAT_ATOL = 1e-6
"""Largest component difference between a known and a read-back quaternion (up to sign)."""
JOINT_STEP = 0.3
"""rad; the joint turn of the rigid-motion check."""
RIGID_ATOL = 1e-6
"""rad for the turn angle, m for the displacement along the rotation axis."""
SATURATION_STEP = 1e-7
"""m; the position nudge that finds clipped coordinates."""
SATURATION_GAIN = 1e-3
"""An output coordinate that moves less than this fraction of a nudge of its inputs counts as clipped."""
IDENTITY_ATOL = 1e-9
"""m; a mapper whose positions all stay within this of the input's changes nothing."""


def _rot(q: np.ndarray) -> Rotation:
    return Rotation.from_quat(np.asarray(q, dtype=np.float64).reshape(-1, 4), scalar_first=True)


def known_rotations(num_frames: int) -> np.ndarray:
    """``(T, 2, 4)`` wxyz of known rotations written out by hand: left about x, y, z in turn, right about the
    diagonal, by angles that grow with the frame."""
    out = np.empty((num_frames, 2, 4))
    for i in range(num_frames):
        a = 0.1 + 0.05 * i
        axis = np.eye(3)[i % 3]
        out[i, 0] = [np.cos(a / 2), *(np.sin(a / 2) * axis)]
        out[i, 1] = [np.cos(a / 2), *(np.sin(a / 2) * np.ones(3) / np.sqrt(3))]
    return out


# sources --------------------------------------------------------------------------------------------------------

def _written(source, episodes, root: Path):
    make = getattr(type(source), "from_episodes", None)
    ensure(callable(make), "the source declares 'writable' but its class has no from_episodes(episodes, root)")
    return make(episodes, root)


@check("source", requires="writable")
def check_source_quat_convention(source) -> None:
    """A ``"writable"`` source reads back known rotations as the same wxyz quaternions (up to sign).

    ``from_episodes(episodes, root)`` writes the episodes in the source's own file format (its own quaternion
    order included) under ``root``; the returned source must load them unchanged.
    """
    ep = synthetic_episode(4, num_frames=24, with_video=False, episode_id="contract_known_rotations")
    ep = ep.replace(ee_quat=known_rotations(ep.num_frames))
    with tempfile.TemporaryDirectory(prefix="trajbooster-contract-") as root:
        back = _written(source, [ep], Path(root)).load(ep.episode_id)
    q = np.asarray(back.ee_quat, dtype=np.float64)
    if q.shape != ep.ee_quat.shape:
        return  # check_source_load_valid's finding
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)  # norms are check_source_load_valid's finding
    sign = np.where(np.sum(q * ep.ee_quat, axis=-1, keepdims=True) < 0, -1.0, 1.0)
    diff = np.max(np.abs(sign * q - ep.ee_quat), axis=-1)
    i, h = np.unravel_index(int(np.argmax(diff)), diff.shape)
    ensure(diff[i, h] <= QUAT_ATOL, f"a written rotation reads back as {np.round(q[i, h], 4).tolist()}, expected the "
                                    f"wxyz {np.round(ep.ee_quat[i, h], 4).tolist()} (frame {i}, hand {h}; xyzw read "
                                    f"as wxyz?)")


@check("source", requires="writable")
def check_source_nan_fields(source) -> None:
    """A written episode with one NaN in ``ee_pos``, ``ee_quat``, ``closure`` or ``timestamps`` fails to load
    with an :class:`EpisodeError` naming the episode (the others of the same folder still load)."""
    base = synthetic_episode(5, num_frames=20, with_video=False)
    eps = [base.replace(episode_id="contract_clean")]
    for name in ("ee_pos", "ee_quat", "closure", "timestamps"):
        arr = np.array(getattr(base, name), dtype=np.float64, copy=True)
        arr.reshape(arr.shape[0], -1)[arr.shape[0] // 2, 0] = np.nan
        eps.append(base.replace(episode_id=f"contract_nan_{name}", **{name: arr}))
    with tempfile.TemporaryDirectory(prefix="trajbooster-contract-") as root:
        reader = _written(source, eps, Path(root))
        reader.load("contract_clean")
        for ep in eps[1:]:
            try:
                reader.load(ep.episode_id)
            except EpisodeError as exc:
                ensure(ep.episode_id in str(exc), f"the EpisodeError for {ep.episode_id} does not name it: {exc}")
                continue
            except Exception as exc:
                fail(f"loading {ep.episode_id} raised {type(exc).__name__} ({exc}), expected EpisodeError")
            fail(f"{ep.episode_id} (one NaN in {ep.episode_id.removeprefix('contract_nan_')}) loaded without an error")


# kinematics -----------------------------------------------------------------------------------------------------------

@check("kinematics")
def check_kinematics_rigid_motion(kin) -> None:
    """Turning one joint by 0.3 rad turns each wrist it moves by exactly 0.3 rad, about an axis the wrist's
    displacement is perpendicular to (revolute joints; a wrist it does not move stays put).

    The rotation comes from the returned quaternions (read as wxyz), the displacement from the returned
    positions, so positions and orientations are checked against each other: a constant or xyzw orientation,
    or positions from another chain than the orientations, break the relation.
    """
    names = tuple(kin.joint_names)
    rng = np.random.default_rng(11)
    q0 = rng.uniform(-0.3, 0.3, len(names))
    rows = np.repeat(q0[None], len(names) + 1, axis=0)
    rows[1:] += JOINT_STEP * np.eye(len(names))
    joints = JointTrajectory(names, rows)
    pos, quat = (np.asarray(a, dtype=np.float64) for a in kin.ee_poses(joints))
    again = [np.asarray(a, dtype=np.float64) for a in kin.ee_poses(joints)]
    if not (np.array_equal(pos, again[0]) and np.array_equal(quat, again[1])):
        return  # nondeterminism is check_kinematics_deterministic's finding
    moved = 0
    for j, name in enumerate(names):
        for h in (0, 1):
            disp = pos[j + 1, h] - pos[0, h]
            rel = _rot(quat[j + 1, h]) * _rot(quat[0, h]).inv()  # world-frame turn
            rotvec = rel.as_rotvec()[0]
            angle = float(np.linalg.norm(rotvec))
            if angle < RIGID_ATOL and np.linalg.norm(disp) < RIGID_ATOL:
                continue
            moved += 1
            ensure(abs(angle - JOINT_STEP) <= RIGID_ATOL,
                   f"turning joint {name} by {JOINT_STEP} rad turns wrist {h} by {angle:.6f} rad "
                   f"(it moves by {np.linalg.norm(disp):.4f} m)")
            along = float(np.dot(disp, rotvec / angle))
            ensure(abs(along) <= RIGID_ATOL,
                   f"turning joint {name} moves wrist {h} by {along:.3g} m along the rotation axis its quaternions "
                   f"give (a revolute joint's wrist moves perpendicular to it; wxyz expected)")
    # no joint moving any wrist is check_kinematics_hand_identity's finding


# workspace mappers -----------------------------------------------------------------------------------------------------

@check("workspace_mapper")
def check_mapper_changes_positions(mapper) -> None:
    """A mapper changes positions (it maps between two robots' workspaces) unless it declares ``"identity"``."""
    if "identity" in mapper.capabilities:
        return
    from trajbooster.testing.checks_workspace import contract_input, ready

    ep = contract_input(mapper)
    out = np.asarray(ready(mapper).map(ep).ee_pos, dtype=np.float64)
    if out.shape != ep.ee_pos.shape:
        return  # check_mapper_map_valid's finding
    ensure(float(np.max(np.abs(out - ep.ee_pos))) > IDENTITY_ATOL,
           "mapped positions equal the source positions (declare the capability 'identity' if that is intended)")


def out_of_range(ep):
    """``ep`` with every third frame's left hand 1 m higher and every third (offset) right hand 1 m lower."""
    pos = np.array(ep.ee_pos, dtype=np.float64, copy=True)
    pos[0::3, 0, 2] += 1.0
    pos[1::3, 1, 2] -= 1.0
    return ep.replace(ee_pos=pos)


@check("workspace_mapper")
def check_mapper_clipped_exact(mapper) -> None:
    """``clipped`` is True exactly on the frames where some output position coordinate stops following its
    input, on an episode with hands planted 1 m above and below their paths.

    A coordinate is clipped when nudging the input positions by 1e-7 m along each axis moves it by less than
    a thousandth of that; a mapper that saturates without flagging, or flags frames it did not clip, fails.
    """
    from trajbooster.testing.checks_workspace import contract_input, ready

    ep = out_of_range(contract_input(mapper))
    ready(mapper)
    out = mapper.map(ep)
    base = np.asarray(out.ee_pos, dtype=np.float64)
    if base.shape != ep.ee_pos.shape or out.clipped is None or np.shape(out.clipped) != (ep.num_frames,):
        return  # check_mapper_map_valid's finding
    if not np.array_equal(base, np.asarray(mapper.map(ep).ee_pos, dtype=np.float64)):
        return  # nondeterminism is check_mapper_deterministic's finding
    response = np.zeros_like(base)
    for axis in range(3):
        pos = np.array(ep.ee_pos, dtype=np.float64, copy=True)
        pos[..., axis] += SATURATION_STEP
        nudged = np.asarray(mapper.map(ep.replace(ee_pos=pos)).ee_pos, dtype=np.float64)
        response = np.maximum(response, np.abs(nudged - base))
    saturated = np.any(response < SATURATION_GAIN * SATURATION_STEP, axis=(1, 2))
    flagged = np.asarray(out.clipped, dtype=bool)
    missed, extra = np.flatnonzero(saturated & ~flagged), np.flatnonzero(flagged & ~saturated)
    ensure(missed.size == 0, f"frames {missed[:5].tolist()} are clipped (an output position stops following its "
                             f"input) but not flagged ({missed.size} of {ep.num_frames})")
    ensure(extra.size == 0, f"frames {extra[:5].tolist()} are flagged clipped but every output position follows "
                            f"its input ({extra.size} of {ep.num_frames})")
