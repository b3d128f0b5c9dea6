"""Actions wider than the head's 32 slots: constant columns are filled with their value, not predicted."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from conftest import make_policy

from trajbooster.core.errors import EpisodeError
from trajbooster.core.types import Group, Layout

CONSTANT = {3: 0.3, 11: -0.2, 20: 1.1, 25: 0.0}
"""Extra column index -> its constant value (the G1 task demos: waist roll / pitch, the thumbs' base joints)."""


def _widen(episodes, extra: int, constant: dict[int, float]):
    out = []
    for ep in episodes:
        t = np.arange(ep.action.shape[0])[:, None]
        cols = np.sin(0.05 * t * (1 + np.arange(extra)) + ep.action[:1, :1])
        for j, v in constant.items():
            cols[:, j] = v
        layout = Layout(tuple(ep.action_layout.groups) + (Group("extra", tuple(f"x{j}" for j in range(extra))),))
        out.append(dataclasses.replace(ep, action=np.concatenate([ep.action, cols], 1).astype(np.float32),
                                       action_layout=layout))
    return out


def _dataset(root, extra, constant):
    from trajbooster_gr00t.synthetic import synthetic_triplets, write_dataset

    return write_dataset(_widen(synthetic_triplets(4, seed=5), extra, constant), root)


def test_constant_columns_take_no_slot_and_come_back_exactly(tmp_path):
    root = _dataset(tmp_path / "wide", 26, CONSTANT)          # 10 + 26 = 36 columns; vy and 4 extra are constant
    pol = make_policy()
    pol.train(root, stage="ppt", output_dir=tmp_path / "out")
    spec = pol.spec
    assert spec.action.dim == 36 and len(spec.action_slots) == 31
    assert {spec.action_names[i] for i in set(range(36)) - set(spec.action_slots.tolist())} == \
        {f"x{j}" for j in CONSTANT} | {"vy"}                  # the synthetic base command never moves sideways
    rng = np.random.default_rng(0)
    obs = {"observation.state": rng.uniform(-1, 1, (2, spec.state.dim)).astype(np.float32),
           "observation.images.ego_view": rng.integers(0, 255, (2, 32, 48, 3), dtype=np.uint8),
           "task": ["pick up the cube", "pick up the cube"]}
    a = pol.predict(obs, seed=1)
    assert a.shape == (2, 16, 36)
    for j, v in CONSTANT.items():
        np.testing.assert_allclose(a[..., 10 + j], v, atol=1e-6)
    np.testing.assert_allclose(a[..., spec.action_names.index("vy")], 0.0, atol=1e-6)
    varying = [i for i in range(36) if i - 10 not in CONSTANT and spec.action_names[i] != "vy"]
    assert a[..., varying].std(axis=(0, 1)).min() > 0             # the others are predicted, not filled


def test_too_many_varying_columns_are_refused(tmp_path):
    root = _dataset(tmp_path / "wider", 26, {3: 0.3})           # 36 columns, 34 vary (vy and x3 do not)
    with pytest.raises(ValueError, match=r"action has 36 dimensions, 34 of them varying; the head takes at most 32"):
        make_policy().train(root, stage="ppt", output_dir=tmp_path / "out")


def test_post_training_refuses_data_whose_varying_columns_differ(tmp_path):
    a = _dataset(tmp_path / "a", 26, CONSTANT)
    b = _dataset(tmp_path / "b", 26, {**{k: v for k, v in list(CONSTANT.items())[:3]}, 5: 0.7})
    pol = make_policy()
    rep = pol.train(a, stage="ppt", output_dir=tmp_path / "ppt")
    with pytest.raises(EpisodeError, match="varying ones are"):
        make_policy().train(b, stage="post_train", output_dir=tmp_path / "post", init_from=rep.checkpoint)
