"""The G1 task suite: layouts, the physics judge, the scene's physics and closed-loop rollouts."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from trajbooster.testing import parametrize_with_checks
from trajbooster_g1.tasksuite import layout as L
from trajbooster_g1.tasksuite.config import G1TasksConfig
from trajbooster_g1.tasksuite.rollout import ACTION_LAYOUT, STATE_LAYOUT
from trajbooster_g1.tasksuite.scene import HAND_BIT, SUPPORT_HALF, SceneState, task_model
from trajbooster_g1.tasksuite.success import LIFT, judge
from trajbooster_g1.tasksuite.suite import G1Tasks

SUITE_CFG = {"duration_s": 1.0, "batch": 4}


@pytest.fixture(scope="module")
def suite():
    return G1Tasks(G1TasksConfig(**SUITE_CFG))


@parametrize_with_checks([lambda: G1Tasks(G1TasksConfig(**SUITE_CFG))])
def test_contract(component, check):
    check(component)


# layouts ------------------------------------------------------------------------------------------
def test_layouts_fixed_by_seed_and_splits_disjoint():
    a, b = L.draw_layouts("pick_place", 16, 3, "eval"), L.draw_layouts("pick_place", 16, 3, "eval")
    train = L.draw_layouts("pick_place", 16, 3, "train")
    assert a == b
    assert not {x.seed for x in a} & {x.seed for x in train}
    assert {x.obj for x in a}.isdisjoint({x.obj for x in train})


def test_layout_ranges_and_hand_side():
    lays = [L.draw_layout(t, s) for t in L.TASKS for s in range(200)]
    for lay in lays:
        assert L.HEIGHT_RANGE[0] <= lay.surface <= L.HEIGHT_RANGE[1]
        # the object sits on the side of the hand that picks it: left hand (0) at +y
        assert (lay.obj[1] > 0) == (lay.hand == 0)
        assert abs(lay.obj[0] - L.PICK_X) <= L.JITTER_X + 1e-12
        assert L.PICK_Y[0] <= abs(lay.obj[1]) <= L.PICK_Y[1]
        assert abs(lay.obj[2] - (lay.surface + L.OBJECT_HALF[2])) < 1e-12
        goal_side = lay.obj[1] > 0 if lay.task == "pick_place" else lay.obj[1] < 0
        assert (lay.goal[1] > 0) == goal_side
    ys = np.array([abs(x.obj[1]) for x in lays])
    # the sideways band (14 cm) is used to the full
    assert ys.max() - ys.min() > 0.13
    assert np.ptp([x.surface for x in lays]) > 0.7


def test_buckets_are_filled_evenly():
    lays = L.draw_layouts("handover", 12, 0)
    counts = {b: sum(x.bucket == b for x in lays) for b in {x.bucket for x in lays}}
    assert len(counts) == len(L.HEIGHT_BUCKETS) and set(counts.values()) == {3}
    assert L.bucket_of(0.35) == "0.35-0.55" and L.bucket_of(1.10) == "0.95-1.10"
    with pytest.raises(ValueError, match="outside"):
        L.bucket_of(1.2)


# judge --------------------------------------------------------------------------------------------
def _layout() -> L.TaskLayout:
    return L.TaskLayout("pick_place", 1, 0.7, 1, (0.36, -0.2, 0.76), (0.38, -0.04, 0.76))


def _track(points: list[tuple[float, float, float]], steps: int) -> np.ndarray:
    """Piecewise-linear object path through ``points`` over ``steps`` samples, upright."""
    p = np.asarray(points, float)
    s = np.linspace(0, len(p) - 1, steps)
    pos = np.stack([np.interp(s, np.arange(len(p)), p[:, j]) for j in range(3)], 1)
    return np.concatenate([pos, np.tile([1.0, 0.0, 0.0, 0.0], (steps, 1))], 1)


def test_judge_success_and_time():
    lay = _layout()
    up = (lay.obj[0], lay.obj[1], lay.obj[2] + 0.08)
    over = (lay.goal[0], lay.goal[1], lay.goal[2] + 0.08)
    tr = _track([lay.obj, up, over, lay.goal], 31)           # 10 samples a segment: it lowers at 0.4 m/s
    tr = np.concatenate([tr, np.repeat(tr[-1:], 100, 0)])
    j = judge(tr, lay, 0.02, fell=False)
    assert j.success and j.lifted and j.goal_dist < 1e-9
    # it arrives at sample 30 still moving (0.4 m/s > 5 cm/s): resting from sample 31 on
    assert j.time_to_success == pytest.approx(31 * 0.02)


@pytest.mark.parametrize("defect", ["never lifted", "lifted too little", "dropped beside", "toppled", "fell"])
def test_judge_failures(defect):
    lay = _layout()
    lift = LIFT + 0.03 if defect != "lifted too little" else LIFT - 0.01
    end = lay.goal if defect != "dropped beside" else (lay.goal[0] + 0.08, lay.goal[1], lay.goal[2])
    pts = [lay.obj, end] if defect == "never lifted" else [lay.obj, (lay.obj[0], lay.obj[1], lay.obj[2] + lift), end]
    tr = _track(pts, 200)
    tr = np.concatenate([tr, np.repeat(tr[-1:], 50, 0)])
    if defect == "toppled":  # lying on its side at the goal: 90 deg about x
        tr[-60:, 3:] = [np.cos(np.pi / 4), np.sin(np.pi / 4), 0.0, 0.0]
    j = judge(tr, lay, 0.02, fell=defect == "fell")
    assert not j.success
    assert j.time_to_success is None or defect in ("never lifted", "lifted too little")


def test_actors_get_the_scripted_length_plus_extra_time():
    """Independently of the script's phase table: the scripted episode's own last timestamp."""
    from trajbooster_g1.tasksuite.script import script_episode

    suite = G1Tasks(G1TasksConfig(extra_time=1.5))
    for task in L.TASKS:
        lay = L.draw_layout(task, 7)
        ep = script_episode(lay, np.zeros((2, 3)), np.tile([1.0, 0.0, 0.0, 0.0], (2, 1)), 30.0, "x")
        assert suite.duration(task) == pytest.approx(ep.timestamps[-1] + 1.5, abs=1 / 30)


# the physics scene --------------------------------------------------------------------------------
def test_hands_collide_with_the_object_and_the_rest_does_not():
    m = task_model()
    obj = m.geom("object").id
    hand_geoms = [g for g in range(m.ngeom) if m.geom_contype[g] & HAND_BIT and "_hand_" in m.body(m.geom_bodyid[g]).name]
    for side in ("left", "right"):
        fingers = {m.body(m.geom_bodyid[g]).name for g in hand_geoms if m.body(m.geom_bodyid[g]).name.startswith(side)}
        assert {f"{side}_hand_{f}_link" for f in ("thumb_2", "index_1", "middle_1")} <= fingers
    def collide(a, b):
        return bool(m.geom_contype[a] & m.geom_conaffinity[b] or m.geom_contype[b] & m.geom_conaffinity[a])
    assert all(collide(g, obj) for g in hand_geoms)
    torso = [g for g in range(m.ngeom) if m.body(m.geom_bodyid[g]).name == "torso_link"]
    assert not any(collide(g, obj) for g in torso)


def test_object_rests_on_the_shelf_and_falls_without_it():
    m = task_model()
    d = mujoco.MjData(m)
    sc = SceneState(m)
    lay = L.draw_layout("pick_place", 5, surface=0.6)
    sc.place(d, lay)
    mujoco.mj_step(m, d, nstep=200)          # 1 s
    assert np.linalg.norm(sc.object_pose(d)[:3] - lay.obj) < 0.003
    # a shelf out of the way: the carton lands on the floor, at its half height
    d.mocap_pos[sc.support_mocap] = (3.0, 0.0, -SUPPORT_HALF[2] - 0.1)
    mujoco.mj_step(m, d, nstep=400)
    assert sc.object_pose(d)[2] < L.OBJECT_HALF[2] + 0.02


# rollouts -----------------------------------------------------------------------------------------
def _holding_actor(offsets: dict[str, float] | None = None):
    """An actor sending the measured upper-body joints as targets (plus ``offsets`` by name) and a standing
    command: the robot should keep still."""
    state_idx = [STATE_LAYOUT.index(n) for n in ACTION_LAYOUT.names[:-4]]
    add = np.zeros(ACTION_LAYOUT.dim - 4)
    for name, v in (offsets or {}).items():
        add[ACTION_LAYOUT.index(name)] = v
    first = {}

    def act(obs):
        s = obs["observation.state"]
        if "q" not in first:
            first["q"] = s[:, state_idx].copy()
        a = np.zeros((s.shape[0], 16, ACTION_LAYOUT.dim), np.float32)
        a[:, :, :-4] = first["q"][:, None] + add
        a[:, :, -4:] = (0.0, 0.0, 0.0, 0.74)
        return a
    return act


def test_holding_actor_keeps_still(suite):
    lays = suite.layouts("pick_place", 4, 0)
    out = suite.rollout(_holding_actor(), "pick_place", lays, video=1)
    assert [o.layout_id for o in out] == [str(x.seed) for x in lays]
    assert not any(o.fell or o.success for o in out)
    assert all(o.info["goal_dist_m"] == pytest.approx(np.linalg.norm(np.subtract(x.obj[:2], x.goal[:2])), abs=0.01)
               for o, x in zip(out, lays, strict=True))
    # the hands start in front of the chest (x <= 0.15 m), the carton lies 0.35 m or more ahead
    assert all(o.info["closest_hand_m"] > 0.12 for o in out), [o.info for o in out]
    assert out[0].frames.shape == (30, 128, 128, 3) and out[1].frames is None
    assert out[0].frames.std() > 10      # a rendered scene, not a blank image


def test_actions_drive_the_joints_they_name(suite):
    """A left-elbow offset moves the left elbow, by name, and nothing on the right."""
    from trajbooster_g1.tasksuite.rollout import Rollout

    lays = suite.layouts("pick_place", 1, 0)
    seen = {}

    def probe(obs):
        seen.setdefault("first", obs["observation.state"].copy())
        seen["last"] = obs["observation.state"].copy()
        return base(obs)

    base = _holding_actor({"left_elbow_joint": 0.4})
    Rollout(suite.model, execute=4).run(probe, lays, duration=1.0)
    le, re = STATE_LAYOUT.index("left_elbow_joint"), STATE_LAYOUT.index("right_elbow_joint")
    assert seen["last"][0, le] - seen["first"][0, le] == pytest.approx(0.4, abs=0.08)
    assert abs(seen["last"][0, re] - seen["first"][0, re]) < 0.03


def test_bad_actor_output_is_refused(suite):
    lays = suite.layouts("pick_place", 1, 0)
    assert ACTION_LAYOUT.dim == 14 + 14 + 1 + 4      # arms, hands, waist yaw, base command
    with pytest.raises(ValueError, match=r"expected \(1, H, 33\)"):
        suite.rollout(lambda obs: np.zeros((1, 16, 7), np.float32), "pick_place", lays)


class _Named:
    """An actor with declared channels: the state it reads and the actions it writes, by name."""

    def __init__(self, state_names, action_names, values):
        self.state_names, self.action_names, self.values = state_names, action_names, values
        self.states = []

    def __call__(self, obs):
        self.states.append(obs["observation.state"].copy())
        return np.tile(np.asarray(self.values, np.float32), (obs["observation.state"].shape[0], 16, 1))


def test_actor_channels_are_read_and_written_by_name(suite):
    """A policy trained without the waist (and with its own state order) runs: its columns go to the joints
    they name, the waist holds its start pose, its state arrives in its order."""
    from trajbooster_g1.tasksuite.rollout import Rollout

    lays = suite.layouts("pick_place", 1, 0)
    hold = _Named(list(STATE_LAYOUT.names), list(ACTION_LAYOUT.names), np.zeros(ACTION_LAYOUT.dim))
    Rollout(suite.model, execute=30).run(hold, lays, duration=0.04)
    start = hold.states[0][0]
    state_names = ["right_elbow_joint", "waist_yaw_joint", "left_elbow_joint", "z", "left_wrist_pitch_joint"]
    action_names = ["vx", "vy", "vyaw", "height", "left_elbow_joint", "right_elbow_joint"]
    values = [0.0, 0.0, 0.0, 0.74, start[STATE_LAYOUT.index("left_elbow_joint")] + 0.4,
              start[STATE_LAYOUT.index("right_elbow_joint")]]
    actor = _Named(state_names, action_names, values)
    Rollout(suite.model, execute=4).run(actor, lays, duration=1.0)
    first, last = actor.states[0][0], actor.states[-1][0]
    assert first.shape == (5,)
    assert first[0] == pytest.approx(start[STATE_LAYOUT.index("right_elbow_joint")], abs=1e-4)
    assert first[3] == pytest.approx(start[STATE_LAYOUT.index("z")], abs=1e-4)
    assert last[2] - first[2] == pytest.approx(0.4, abs=0.08)      # the left elbow moved by name
    assert abs(last[0] - first[0]) < 0.03                        # the right one held
    assert abs(last[1] - first[1]) < 0.03                        # the waist, absent from the action, held
    assert first[4] == pytest.approx(-0.6, abs=0.05)               # the start pose's wrist pitch ...
    assert abs(last[4] - first[4]) < 0.03                        # ... held too


@pytest.mark.parametrize("state_names, action_names, match", [
    (None, ["left_elbow_joint", "elbow_of_a_panda", "vx", "vy", "vyaw", "height"], "elbow_of_a_panda"),
    (["left_elbow_joint", "torso_height"], None, "torso_height"),
    (None, ["left_elbow_joint", "vx", "vy", "height"], "vyaw"),
])
def test_unknown_actor_channels_are_refused(suite, state_names, action_names, match):
    from trajbooster_g1.tasksuite.rollout import Rollout

    actor = _Named(state_names, action_names, np.zeros(len(action_names or ACTION_LAYOUT.names)))
    with pytest.raises(ValueError, match=match):
        Rollout(suite.model).run(actor, suite.layouts("pick_place", 1, 0), duration=0.1)
    assert not actor.states                                      # refused before the first step


def test_scripted_demonstrator_succeeds_in_physics(suite):
    """The demonstrator picks and places in physics at every height bucket (judged from the object's track):
    12 unseen pick-and-place layouts, three per bucket. It succeeds on 11 of them (37 of 40 training layouts);
    with the old folded start pose 7, with the waist locked in the arm IK 9 of 40 training layouts."""
    lays = suite.layouts("pick_place", 12, 11)
    out = suite.rollout("scripted", "pick_place", lays)
    assert sum(o.success for o in out) >= 10
    assert not any(o.fell for o in out)
    assert {o.bucket for o in out if o.success} == set(suite.buckets())
    # a carton that was carried sat in the hand: a grasp centre came within 5 cm of its centre (half height 6 cm)
    assert all(o.info["closest_hand_m"] < 0.05 for o in out if o.success), [o.info for o in out]
