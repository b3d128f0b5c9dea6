"""Hand-identity checks: a motion of the left hand moves only left outputs, for every kind that has hands.

A swapped left/right passes every structural rule (shapes, norms, round trips), so these checks feed a motion
of one hand only and look at which outputs move. Joints and layout channels are assigned to a hand by name
(a ``left`` / ``right`` token, or an ``l_`` / ``r_`` prefix); when no name carries a side, the interface's
order is used (left joints first, then right).
"""

from __future__ import annotations

import re

import numpy as np

from trajbooster.core.types import JointTrajectory, SourceEpisode
from trajbooster.testing.base import check, ensure
from trajbooster.testing.fixtures import closure_sweep, synthetic_episode

STILL_ATOL = 1e-9
"""Largest change of an output of the hand that did not move (exact up to rounding)."""
MOVE_MIN = 1e-6
"""Smallest change that counts as the moving hand's outputs moving."""
SIDES = ("left", "right")
_TOKEN = re.compile(r"(?:^|[^a-z])(left|right)(?:[^a-z]|$)")
_PREFIX = re.compile(r"^(l|r)_")


def side_of(name: str) -> int | None:
    """0 for a left, 1 for a right channel name, None when the name names no side."""
    low = name.lower()
    found = set(_TOKEN.findall(low))
    if len(found) == 1:
        return SIDES.index(found.pop())
    m = _PREFIX.match(low)
    if m and not found:
        return 0 if m.group(1) == "l" else 1
    return None


def sides(names: tuple[str, ...]) -> np.ndarray:
    """Side per name (-1: none). When no name carries a side, the first half is left, the second right."""
    out = np.array([-1 if side_of(n) is None else side_of(n) for n in names], dtype=np.int64)
    if np.all(out < 0) and len(names) % 2 == 0:
        out = np.repeat([0, 1], len(names) // 2)
    return out


def one_hand_moves(ep: SourceEpisode, moving: int) -> SourceEpisode:
    """``ep`` with the other hand's pose and closure held at their first-frame values."""
    still = 1 - moving
    pos, quat, clo = (np.array(getattr(ep, f), dtype=np.float64, copy=True) for f in ("ee_pos", "ee_quat", "closure"))
    pos[:, still] = pos[0, still]
    quat[:, still] = quat[0, still]
    clo[:, still] = clo[0, still]
    return ep.replace(ee_pos=pos, ee_quat=quat, closure=clo)


def _span(a: np.ndarray) -> float:
    """Largest change of any element over time (axis 0)."""
    a = np.asarray(a, dtype=np.float64)
    return float(np.max(np.abs(a - a[:1]))) if a.size else 0.0


def _ensure_one_hand(moving: int, spans: dict[str, tuple[float, float]], what: str) -> None:
    """``spans``: output name -> (span of the left part, span of the right part)."""
    still = 1 - moving
    for name, span in spans.items():
        ensure(span[still] <= STILL_ATOL,
               f"{what}: moving only the {SIDES[moving]} hand changes the {SIDES[still]} {name} by {span[still]:.3g} "
               f"(left and right swapped or mixed?)")
    ensure(max(s[moving] for s in spans.values()) > MOVE_MIN,
           f"{what}: moving only the {SIDES[moving]} hand changes none of the {SIDES[moving]} outputs "
           f"({', '.join(spans)})")


def episode_spans(ep: SourceEpisode, fields: tuple[str, ...] = ("ee_pos", "ee_quat", "closure")) -> dict:
    """Per field, (span of the left hand, span of the right hand) over the episode."""
    return {f: (_span(np.asarray(getattr(ep, f))[:, 0]), _span(np.asarray(getattr(ep, f))[:, 1])) for f in fields}


# sources -----------------------------------------------------------------------------------------------------

@check("source")
def check_source_hand_identity(source) -> None:
    """Hand axis 0 is the left hand: on the source's own episodes the left hand is on the left (+y) of the
    right one (median over frames); a ``"writable"`` source also reads back a written episode in which only
    one hand moves with only that hand moving.

    ``"writable"``: the class has ``from_episodes(episodes, root) -> source``, which writes episodes in its own
    file format under ``root`` and returns a source reading them (see ``check_source_quat_convention``).
    """
    from trajbooster.testing.checks_source import _first_ids

    for eid in _first_ids(source):
        ep = source.load(eid)
        gap = float(np.median(np.asarray(ep.ee_pos)[:, 0, 1] - np.asarray(ep.ee_pos)[:, 1, 1]))
        ensure(gap > 0, f"episode {eid}: the left hand (index 0) is {-gap:.3f} m to the right of the right hand "
                        f"(median over frames; frames are y-left); are the hands swapped?")
    if "writable" not in source.capabilities:
        return
    import tempfile
    from pathlib import Path

    base = synthetic_episode(3, num_frames=30, with_video=False)
    eps = [one_hand_moves(base, h).replace(episode_id=f"contract_{SIDES[h]}_only") for h in (0, 1)]
    with tempfile.TemporaryDirectory(prefix="trajbooster-contract-") as root:
        reader = type(source).from_episodes(eps, Path(root))
        for h, ep in enumerate(eps):
            back = reader.load(ep.episode_id)
            if not np.array_equal(back.ee_pos, reader.load(ep.episode_id).ee_pos):
                return  # nondeterminism is check_source_load_deterministic's finding
            _ensure_one_hand(h, episode_spans(back), f"episode {ep.episode_id} read back")


# workspace mappers -----------------------------------------------------------------------------------------------

@check("workspace_mapper")
def check_mapper_hand_identity(mapper) -> None:
    """A contract episode in which only one hand moves maps to an episode in which only that hand moves."""
    from trajbooster.testing.checks_workspace import contract_input, ready

    ep = contract_input(mapper)
    ready(mapper)
    for h in (0, 1):
        one = one_hand_moves(ep, h)
        out = mapper.map(one)
        if not np.array_equal(out.ee_pos, mapper.map(one).ee_pos):
            return  # nondeterminism is check_mapper_deterministic's finding
        _ensure_one_hand(h, episode_spans(out), "mapped episode")


# end-effector mappers ----------------------------------------------------------------------------------------------

def _joint_spans(names: tuple[str, ...], positions: np.ndarray) -> dict:
    side = sides(names)
    out = {}
    for j, n in enumerate(names):
        span = _span(positions[:, j])
        if side[j] >= 0:
            out[n] = (span, 0.0) if side[j] == 0 else (0.0, span)
    return out


def _ensure_joint_sides(moving: int, names, positions, what: str) -> None:
    spans = _joint_spans(tuple(names), np.asarray(positions, dtype=np.float64))
    ensure(spans, f"{what}: no joint name tells its hand (left/right) and the count is odd")
    still = 1 - moving
    bad = {n: s[still] for n, s in spans.items() if s[still] > STILL_ATOL}
    ensure(not bad, f"{what}: moving only the {SIDES[moving]} hand moves {SIDES[still]} joints "
                    f"{sorted(bad)[:3]} by up to {max(bad.values(), default=0):.3g} (left and right swapped?)")
    ensure(max(s[moving] for s in spans.values()) > MOVE_MIN,
           f"{what}: moving only the {SIDES[moving]} hand moves no {SIDES[moving]} joint")


@check("ee_mapper")
def check_ee_hand_identity(mapper) -> None:
    """Closing only the left hand moves only joints of the left hand (by name), and the other way round;
    ``inverse`` of such joints changes only that hand's closure."""
    sweep = closure_sweep()
    for h in (0, 1):
        c = np.full_like(sweep, 0.4)
        c[:, h] = sweep[:, 0]
        out = mapper.map(c)
        _ensure_joint_sides(h, out.names, out.positions, f"map(closure of the {SIDES[h]} hand only)")
        back = np.asarray(mapper.inverse(out))
        ensure(back.shape == c.shape, f"inverse returned {back.shape}, expected {c.shape}")
        span = [_span(back[:, k]) for k in (0, 1)]
        ensure(span[1 - h] <= STILL_ATOL and span[h] > MOVE_MIN,
               f"inverse of joints moving only the {SIDES[h]} hand changes closures by {span} (left, right)")


# kinematics -------------------------------------------------------------------------------------------------------------

@check("kinematics")
def check_kinematics_hand_identity(kin) -> None:
    """Moving only the joints named for one arm moves that arm's pose (index 0 left) and leaves the other's."""
    names = tuple(kin.joint_names)
    side = sides(names)
    ensure(np.any(side == 0) and np.any(side == 1), "joint names do not tell the left arm's joints from the right's")
    rng = np.random.default_rng(7)
    q0 = rng.uniform(-0.3, 0.3, len(names))
    for h in (0, 1):
        rows = np.repeat(q0[None], 6, axis=0)
        rows[1:, side == h] += np.linspace(0.05, 0.3, 5)[:, None]
        joints = JointTrajectory(names, rows)
        pos, quat = (np.asarray(a, dtype=np.float64) for a in kin.ee_poses(joints))
        if not np.array_equal(pos, np.asarray(kin.ee_poses(joints)[0], dtype=np.float64)):
            return  # nondeterminism is check_kinematics_deterministic's finding
        spans = {"position": (_span(pos[:, 0]), _span(pos[:, 1])), "orientation": (_span(quat[:, 0]), _span(quat[:, 1]))}
        _ensure_one_hand(h, spans, f"ee_poses with only the {SIDES[h]} arm's joints moving")


# retarget models ----------------------------------------------------------------------------------------------------------

@check("retarget")
def check_retarget_hand_identity(model) -> None:
    """Hand targets of one hand reach only that hand's action columns (matched by name), and a wrist motion of
    one hand moves that arm's action columns more than the other arm's.

    Hand targets: the moving hand's joints ramp from zero to small, different per-joint values (rad), the other
    hand's stay at zero. Only the hand columns are held to exact stillness: a whole-body model may move
    the other arm a little to keep its wrist still while the body moves.
    """
    from trajbooster.testing.checks_retarget import SEED, contract_input

    hand_names = tuple(model.hand_joint_names)
    if len(set(hand_names)) != len(hand_names):
        return  # check_retarget_layouts' finding
    hand_side = sides(hand_names)
    action = model.action_layout
    for h in (0, 1):
        ep = one_hand_moves(contract_input(model), h)
        t = ep.num_frames
        ramp = np.linspace(0.0, 1.0, t)[:, None]
        per_joint = 0.04 + 0.02 * np.arange(len(hand_names))[None]
        cols = np.where(hand_side[None] == h, ramp * per_joint, 0.0)
        out = model.retarget([ep], [JointTrajectory(hand_names, cols)], [SEED])[0]
        act = np.asarray(out.action, dtype=np.float64)
        in_action = [n for n in hand_names if n in action.names]
        if in_action:
            hs = sides(tuple(in_action))
            pos = act[:, action.indices(in_action)]
            spans = {n: (_span(pos[:, j]), 0.0) if hs[j] == 0 else (0.0, _span(pos[:, j]))
                     for j, n in enumerate(in_action) if hs[j] >= 0}
            _ensure_one_hand(h, {"hand columns": (max(s[0] for s in spans.values()), max(s[1] for s in spans.values()))},
                             f"action columns {in_action[0]}, ... of a retargeted episode")
        arm = [(n, side_of(n)) for n in action.names if n not in hand_names and side_of(n) is not None]
        if any(s == 0 for _, s in arm) and any(s == 1 for _, s in arm):
            motion = [max(_span(act[:, action.index(n)]) for n, s in arm if s == k) for k in (0, 1)]
            ensure(motion[h] > motion[1 - h],
                   f"moving only the {SIDES[h]} wrist target moves the {SIDES[h]} arm's action columns by "
                   f"{motion[h]:.3g} and the {SIDES[1 - h]} arm's by {motion[1 - h]:.3g} (columns swapped?)")
