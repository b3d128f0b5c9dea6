"""Checks for :class:`~trajbooster.core.interfaces.PolicyBackend` components.

Trainable backends are trained with their own (tiny) config on the kit's tiny LeRobot dataset
(:func:`~trajbooster.testing.datasets.kit_dataset`, stage ``"ppt"``). One instance is trained at most
once, whichever checks it goes through.
"""

from __future__ import annotations

import atexit
import math
import shutil
import tempfile
import weakref
from pathlib import Path

import numpy as np

from trajbooster.core.types import TrainReport
from trajbooster.testing.base import check, ensure, ensure_close, ensure_identical, fail
from trajbooster.testing.datasets import action_dim, dataset_features, kit_dataset, observation_batch

SEED = 7
SAVE_LOAD_ATOL = 1e-5
"""Allowed prediction difference after save -> load (a backend may store weights in a lossy format)."""
_trained: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def scratch_dir(prefix: str) -> Path:
    """A temporary folder removed when the process exits."""
    path = Path(tempfile.mkdtemp(prefix=f"trajbooster-kit-{prefix}-"))
    atexit.register(shutil.rmtree, path, True)
    return path


def trained(policy) -> TrainReport:
    """Train ``policy`` on the tiny dataset unless this instance was trained already; return the report."""
    if policy not in _trained:
        _trained[policy] = policy.train(kit_dataset(), stage="ppt", output_dir=scratch_dir("train"))
    return _trained[policy]


def _raw_predict(policy, obs) -> np.ndarray:
    return np.asarray(policy.predict(obs, seed=SEED))


def _predict(policy, obs) -> np.ndarray:
    out = policy.predict(obs, seed=SEED)
    b, h, a = len(obs["task"]), policy.action_horizon, action_dim(kit_dataset())
    ensure(isinstance(out, np.ndarray), f"predict returned {type(out).__name__}, expected a numpy array")
    ensure(out.shape == (b, h, a), f"predict returned shape {out.shape}, expected (B, horizon, A) = {(b, h, a)}")
    ensure(out.dtype == np.float32, f"predict returned dtype {out.dtype}, expected float32")
    ensure(np.all(np.isfinite(out)), "predict returned non-finite actions")
    return out


@check("policy", requires="trainable")
def check_policy_train(policy) -> None:
    """``train`` on the tiny dataset returns a TrainReport with an existing checkpoint and a finite loss."""
    report = trained(policy)
    ensure(isinstance(report, TrainReport), f"train returned {type(report).__name__}, expected TrainReport")
    ensure(Path(report.checkpoint).exists(), f"the reported checkpoint {report.checkpoint} does not exist")
    ensure(isinstance(report.final_loss, int | float) and math.isfinite(report.final_loss),
           f"final_loss is {report.final_loss!r}, expected a finite number")
    ensure(isinstance(report.steps, int) and report.steps >= 0, f"steps is {report.steps!r}")


@check("policy", requires="trainable")
def check_policy_predict_shape(policy) -> None:
    """After training, ``predict`` on 2 observations from the dataset gives finite float32 ``(2, horizon, A)``."""
    h = policy.action_horizon
    ensure(isinstance(h, int) and h > 0, f"action_horizon is {h!r}, expected a positive int")
    trained(policy)
    _predict(policy, observation_batch(kit_dataset(), 2))


@check("policy", requires="trainable")
def check_policy_predict_deterministic(policy) -> None:
    """The same observations and seed give identical action chunks."""
    trained(policy)
    obs = observation_batch(kit_dataset(), 2)
    ensure_identical(_raw_predict(policy, obs), _raw_predict(policy, obs), "two predictions with the same seed")


@check("policy", requires="trainable")
def check_policy_save_load_round_trip(policy) -> None:
    """save -> a fresh instance from the same config -> load gives the same predictions for the same seed."""
    trained(policy)
    obs = observation_batch(kit_dataset(), 2)
    before = _raw_predict(policy, obs)
    if not np.array_equal(before, _raw_predict(policy, obs)):
        return  # nondeterminism is check_policy_predict_deterministic's finding
    folder = scratch_dir("save") / "policy"
    policy.save(folder)
    ensure(folder.is_dir(), f"save({folder}) did not create the folder")
    fresh = type(policy)(policy.config)
    fresh.load(folder)
    ensure_close(_raw_predict(fresh, obs), before, "predictions after save/load vs before", atol=SAVE_LOAD_ATOL)


@check("policy")
def check_policy_load_missing(policy) -> None:
    """``load`` of a folder that does not exist raises an error naming the folder."""
    missing = scratch_dir("missing") / "no_such_checkpoint"
    fresh = type(policy)(policy.config)
    try:
        fresh.load(missing)
    except Exception as exc:
        ensure(str(missing) in str(exc) or missing.name in str(exc),
               f"load(missing folder) raised {type(exc).__name__} without naming the folder: {exc}")
        return
    fail(f"load({missing}) returned although the folder does not exist")


@check("policy")
def check_policy_layouts(policy) -> None:
    """``check_layouts`` returns a list of strings, and has no objection to the kit dataset's widths (which
    every trainable backend must train on)."""
    from trajbooster.core.types import Layout

    feats = dataset_features(kit_dataset())
    state, action = (Layout.flat(key, [f"{key}_{i}" for i in range(int(feats[key]["shape"][0]))])
                     for key in ("observation.state", "action"))
    problems = type(policy).check_layouts(policy.config, state, action)
    ensure(isinstance(problems, list) and all(isinstance(p, str) for p in problems),
           f"check_layouts must return a list of strings, got {problems!r}")
    if "trainable" in policy.capabilities:
        ensure(not problems, f"check_layouts objects to the kit dataset (state {state.dim}, action {action.dim}) "
                             f"that the backend trains on: {problems}")
