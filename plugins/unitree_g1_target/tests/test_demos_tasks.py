"""G1 demo tasks: scripted wrist trajectories are smooth, unit-quaternion, inside the workspace, seeded."""

import numpy as np
import pytest

from trajbooster.core.rotations import quat_to_matrix
from trajbooster_g1.demos.generate import draw_scripts, script_episode
from trajbooster_g1.demos.tasks import GRASP_OFFSET, VARIANTS, make_script
from trajbooster_g1.demos.trajectory import Key, min_jerk, sample

AGIBOT_SAMPLE_TASKS = {"Move the cup on the low shelf", "Place the box in the middle of the table",
                       "Take the can from the high shelf", "Hand the bottle over to the other hand"}


def test_min_jerk_profile_and_key_checks():
    tau = np.linspace(0, 1, 2001)
    s = min_jerk(tau)
    ds = np.gradient(s, tau)
    assert s[0] == 0 and s[-1] == pytest.approx(1.0) and abs(ds[0]) < 1e-3 and abs(ds[-1]) < 1e-3
    assert np.all(np.diff(s) >= 0) and ds.max() == pytest.approx(1.875, abs=1e-3)  # peak speed 15/8
    q = (1.0, 0.0, 0.0, 0.0)
    with pytest.raises(ValueError, match="increase"):
        sample([Key(1.0, (0, 0, 0), q, 0), Key(0.5, (0, 0, 0), q, 0)], np.zeros(1))
    with pytest.raises(ValueError, match="at least one"):
        sample([], np.zeros(1))


def test_instructions_match_the_agibot_sample_and_skip_the_handover():
    names = {v.instruction for v in VARIANTS}
    assert names <= AGIBOT_SAMPLE_TASKS
    assert "Hand the bottle over to the other hand" not in names
    assert sorted(round(v.surface, 2) for v in VARIANTS) == [0.39, 0.55, 0.76, 1.05]


@pytest.mark.parametrize("variant", VARIANTS, ids=lambda v: v.key)
def test_trajectories_smooth_unit_quats_in_workspace(variant):
    for seed in (0, 1, 2):
        sc = make_script(variant, np.random.default_rng(seed))
        ep = script_episode(sc, f"{variant.key}_{seed}")
        assert 6.0 <= ep.duration <= 8.0
        assert ep.frame == "target_workspace" and ep.instruction == variant.instruction
        assert np.allclose(np.linalg.norm(ep.ee_quat, axis=-1), 1.0, atol=1e-9)
        p = ep.ee_pos
        assert p[..., 0].min() > 0.1 and p[..., 0].max() < 0.6 and np.abs(p[..., 1]).max() < 0.45
        assert p[..., 2].min() >= 0.15 and p[..., 2].max() <= 1.25  # the paper's z safety bounds
        assert ep.closure.min() >= 0 and ep.closure.max() <= 1
        dt = 1.0 / ep.fps
        v = np.diff(p, axis=0) / dt
        a = np.diff(v, axis=0) / dt
        assert np.linalg.norm(v, axis=-1).max() < 1.0  # m/s
        assert np.linalg.norm(a, axis=-1).max() < 4.0  # m/s^2
        assert np.linalg.norm(v[0], axis=-1).max() < 1e-6 and np.linalg.norm(v[-1], axis=-1).max() < 0.02
        w = np.linalg.norm(np.diff(ep.ee_quat, axis=0), axis=-1).max() * 2 / dt
        assert w < 1.5  # rad/s
        # both hands grip the object only through the active hand, which closes exactly at the object
        h = variant.hand
        closing = int(np.argmax(ep.closure[:, h] > 0.5))
        grasp = p[closing, h] + quat_to_matrix(ep.ee_quat[closing, h]) @ np.asarray(GRASP_OFFSET[h])
        assert np.linalg.norm(grasp - np.asarray(sc.scene.obj.start)) < 1e-3
        assert ep.closure[:, 1 - h].max() == 0.0
        # the object stands on the support
        obj = sc.scene.obj
        assert obj.start[2] - obj.half[2] == pytest.approx(sc.scene.surface_below(np.asarray(obj.start)))
        assert abs(sc.scene.supports[0].top - variant.surface) <= 0.015 + 1e-9


def test_scripts_are_seeded():
    a = draw_scripts(2, seed=7)
    b = draw_scripts(2, seed=7)
    c = draw_scripts(2, seed=8)
    assert [x[0] for x in a] == [f"{v.key}_{i:03d}" for v in VARIANTS for i in range(2)]
    ea, eb, ec = (script_episode(x[0][2], "e") for x in (a, b, c))
    assert np.array_equal(ea.ee_pos, eb.ee_pos) and ea.subtasks == eb.subtasks
    assert ea.ee_pos.shape != ec.ee_pos.shape or not np.allclose(ea.ee_pos, ec.ee_pos)
    assert a[0][2].scene.obj.start != c[0][2].scene.obj.start
    assert a[0][1] != a[1][1] and a[0][2].scene.obj.start != a[1][2].scene.obj.start
    with pytest.raises(ValueError, match="time_scale"):
        make_script(VARIANTS[0], np.random.default_rng(0), time_scale=0.0)
