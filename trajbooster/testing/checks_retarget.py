"""Checks for :class:`~trajbooster.core.interfaces.RetargetModel` components.

Input: ``model.contract_episode()`` when the model defines it (a short episode already in its workspace
frame), else a 1 s synthetic episode in ``"target_workspace"``; hand targets are all zero.
"""

from __future__ import annotations

import numpy as np

from trajbooster.core.types import Layout, SourceEpisode, TargetEpisode
from trajbooster.testing.base import check, ensure, ensure_close, ensure_identical
from trajbooster.testing.checks_ee import ensure_joint_names
from trajbooster.testing.fixtures import hand_zeros, synthetic_episode
from trajbooster.testing.validation import validate_target_episode

SEED = 1234
BATCH_ATOL = 1e-6
"""Allowed difference between an episode retargeted in a batch and alone (parallel envs may reorder floats)."""
_ARRAYS = ("timestamps", "state", "action", "ee_target_pos", "ee_target_quat", "ee_pos", "ee_quat",
           "pos_err", "rot_err", "valid")


def contract_input(model, second: bool = False) -> SourceEpisode:
    """The episode the checks retarget; ``second`` gives another one for batching."""
    make = getattr(model, "contract_episode", None)
    if callable(make):
        ep = make()
        return ep.replace(episode_id=f"{ep.episode_id}_b") if second else ep
    seed = 1 if second else 0
    return synthetic_episode(seed, num_frames=30, fps=30.0, frame="target_workspace", with_video=False)


def run_one(model, ep: SourceEpisode, seed: int) -> TargetEpisode:
    """Retarget one episode with zero hand targets; fail unless exactly one TargetEpisode comes back."""
    hands = hand_zeros(tuple(model.hand_joint_names), ep.num_frames)
    out = model.retarget([ep], [hands], [seed])
    ensure(isinstance(out, list) and len(out) == 1, f"retarget of 1 episode returned {type(out).__name__} "
                                                     f"of length {len(out) if hasattr(out, '__len__') else '?'}")
    ensure(isinstance(out[0], TargetEpisode), f"retarget returned {type(out[0]).__name__}, expected TargetEpisode")
    return out[0]


def same_episode(a: TargetEpisode, b: TargetEpisode, what: str, atol: float = 0.0) -> None:
    """Fail unless the arrays of two target episodes agree (exactly when ``atol`` is 0)."""
    for name in _ARRAYS:
        x, y = np.asarray(getattr(a, name)), np.asarray(getattr(b, name))
        if atol == 0.0 or x.dtype.kind == "b":
            ensure_identical(x, y, f"{what}: {name}")
        else:
            ensure_close(x, y, f"{what}: {name}", atol=atol)
    ensure(a.reason == b.reason, f"{what}: reason {a.reason!r} vs {b.reason!r}")


@check("retarget")
def check_retarget_layouts(model) -> None:
    """``state_layout`` and ``action_layout`` are Layouts of unique names; ``hand_joint_names`` are valid;
    ``robot_type`` is a name."""
    for name in ("state_layout", "action_layout"):
        lay = getattr(model, name)
        ensure(isinstance(lay, Layout), f"{name} is a {type(lay).__name__}, expected a Layout")
        ensure(lay.dim > 0, f"{name} has no columns")
        ensure(len(set(lay.names)) == lay.dim, f"{name} has duplicate channel names")
    ensure_joint_names(model.hand_joint_names, "hand_joint_names")
    ensure(isinstance(model.batch_size, int) and model.batch_size >= 1,
           f"batch_size is {model.batch_size!r}, expected a positive int")
    robot = model.robot_type
    ensure(isinstance(robot, str) and robot.strip() == robot and robot != "",
           f"robot_type is {robot!r}, expected a robot name (LeRobot's info.json robot_type)")


@check("retarget")
def check_retarget_output(model) -> None:
    """One valid TargetEpisode per input: same T and timestamps, float32 state/action in the model's layouts."""
    ep = contract_input(model)
    out = run_one(model, ep, SEED)
    problems = validate_target_episode(out)
    ensure(not problems, "; ".join(problems))
    ensure(out.num_frames == ep.num_frames, f"T is {out.num_frames}, expected the source's {ep.num_frames}")
    ensure_identical(out.timestamps, ep.timestamps, "timestamps vs the source episode's")
    ensure(out.episode_id == ep.episode_id, f"episode_id {out.episode_id!r}, expected {ep.episode_id!r}")
    ensure(out.state_layout == model.state_layout, "the episode's state_layout differs from the model's")
    ensure(out.action_layout == model.action_layout, "the episode's action_layout differs from the model's")
    ensure(out.fps == ep.fps, f"fps {out.fps}, expected the source's {ep.fps}")


@check("retarget")
def check_retarget_deterministic(model) -> None:
    """The same episode and seed give identical results twice."""
    ep = contract_input(model)
    same_episode(run_one(model, ep, SEED), run_one(model, ep, SEED), "two runs with the same seed")


@check("retarget", requires="batched")
def check_retarget_batched(model) -> None:
    """A batch of two episodes gives the same results as each run alone."""
    a, b = contract_input(model), contract_input(model, second=True)
    hands = [hand_zeros(tuple(model.hand_joint_names), e.num_frames) for e in (a, b)]
    out = model.retarget([a, b], hands, [SEED, SEED + 1])
    ensure(isinstance(out, list) and len(out) == 2, "retarget of 2 episodes did not return 2 episodes")
    ensure([o.episode_id for o in out] == [a.episode_id, b.episode_id], "batch results are not in input order")
    alone = [run_one(model, a, SEED), run_one(model, b, SEED + 1)]
    try:
        same_episode(alone[0], run_one(model, a, SEED), "")
    except AssertionError:
        return  # nondeterminism is check_retarget_deterministic's finding
    same_episode(out[0], alone[0], "first episode, batched vs alone", atol=BATCH_ATOL)
    same_episode(out[1], alone[1], "second episode, batched vs alone", atol=BATCH_ATOL)

