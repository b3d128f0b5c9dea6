"""The MuJoCo and Pinocchio models agree (names, limits, end-effector poses); builder options work."""

import mujoco
import numpy as np
import pytest

from trajbooster.core.rotations import matrix_to_quat, quat_angle_error
from trajbooster_g1.robot import assets, names
from trajbooster_g1.robot.mj_model import MjModelOptions, compiled_model, effort_limits
from trajbooster_g1.robot.pin_model import G1Pinocchio


def test_joint_names_and_limits_agree():
    m = compiled_model()
    robot = G1Pinocchio()
    mj_names = {m.joint(i).name for i in range(m.njnt)} - {"floating_base"}
    assert mj_names == set(robot.joint_names) == set(names.ALL_JOINTS)
    info = assets.joint_info()
    pm = robot.model
    for n in names.ALL_JOINTS:
        lo, hi = m.jnt_range[m.joint(n).id]
        iq = robot.q_index([n])[0]
        assert (lo, hi) == pytest.approx((info[n].lower, info[n].upper), abs=1e-9)
        assert (pm.lowerPositionLimit[iq], pm.upperPositionLimit[iq]) == pytest.approx((lo, hi), abs=1e-9)
        assert m.dof_armature[m.joint(n).dofadr[0]] == pytest.approx(0.01)
    assert sum(i.mass for i in pm.inertias) == pytest.approx(float(m.body_subtreemass[1]), rel=1e-6)


def test_ee_poses_agree_for_random_configurations():
    m = compiled_model()
    d = mujoco.MjData(m)
    robot = G1Pinocchio()
    rng = np.random.default_rng(0)
    for _ in range(20):
        q_named = {n: rng.uniform(*m.jnt_range[m.joint(n).id]) for n in names.ALL_JOINTS}
        pos = rng.normal(0, 0.3, 3)
        quat = rng.normal(size=4)
        quat /= np.linalg.norm(quat)
        d.qpos[:3], d.qpos[3:7] = pos, quat
        for n, v in q_named.items():
            d.qpos[m.joint(n).qposadr[0]] = v
        mujoco.mj_kinematics(m, d)
        p_pin, r_pin = robot.ee_poses(robot.make_q(q_named, pos, quat))
        for h, site in enumerate(names.EE_SITES):
            assert np.linalg.norm(d.site(site).xpos - p_pin[h]) < 1e-3
            ang = quat_angle_error(matrix_to_quat(d.site(site).xmat.reshape(3, 3)), matrix_to_quat(r_pin[h]))
            assert np.degrees(ang) < 0.1
        robot.forward(robot.make_q(q_named, pos, quat))
        assert np.linalg.norm(d.site(names.IMU_SITE).xpos - robot.frame_pose("imu").translation) < 1e-6


def test_nominal_height_matches_kinematics():
    robot = G1Pinocchio()
    robot.forward(robot.make_q())
    foot = robot.frame_pose("left_ankle_roll_link")
    sole_z = (foot.translation + foot.rotation @ np.array([0.035, 0, -0.035]))[2]
    assert -sole_z == pytest.approx(names.NOMINAL_PELVIS_HEIGHT, abs=1e-4)


@pytest.mark.parametrize("contact", ["box", "hull", "spheres"])
def test_foot_contact_options(contact):
    m = compiled_model(MjModelOptions(foot_contact=contact))
    foot = m.body("left_ankle_roll_link").id
    colliding = [g for g in range(m.ngeom) if m.geom_bodyid[g] == foot and m.geom_contype[g]]
    kinds = {int(m.geom_type[g]) for g in colliding}
    expected = {"box": mujoco.mjtGeom.mjGEOM_BOX, "hull": mujoco.mjtGeom.mjGEOM_MESH,
                "spheres": mujoco.mjtGeom.mjGEOM_SPHERE}[contact]
    assert kinds == {int(expected)}
    assert len(colliding) == (4 if contact == "spheres" else 1)
    # non-foot link meshes do not collide by default, except torso/pelvis with the floor only
    arm = m.body("left_elbow_link").id
    assert all(m.geom_contype[g] == 0 and m.geom_conaffinity[g] == 0 for g in range(m.ngeom) if m.geom_bodyid[g] == arm)
    # visual meshes are kept for rendering
    assert any(m.geom_group[g] == 1 for g in range(m.ngeom) if m.geom_bodyid[g] == arm)


def test_effort_limits_and_gains():
    m = compiled_model(MjModelOptions(ankle_effort=None))
    assert m.actuator_forcerange[m.actuator("left_ankle_pitch_joint").id, 1] == pytest.approx(35.0)
    assert effort_limits(MjModelOptions())["left_ankle_roll_joint"] == 50.0
    m = compiled_model()
    a = m.actuator("left_knee_joint").id
    assert m.actuator_gainprm[a, 0] == 300.0 and m.actuator_biasprm[a, 2] == -4.0
    h = m.actuator("right_hand_index_1_joint").id
    assert m.actuator_gainprm[h, 0] == 1.5 and m.actuator_biasprm[h, 2] == pytest.approx(-0.2)
    assert compiled_model() is compiled_model(MjModelOptions())  # cached per process
    with pytest.raises(ValueError, match="unknown joint"):
        MjModelOptions(gains=(("nope", 1.0, 0.1),))


def _knee_ankle_contacts(model: mujoco.MjModel, side: str, joints: dict[str, float]) -> int:
    """Contacts between the knee and ankle-roll links of ``side`` at a joint pose (base welded in the air)."""
    d = mujoco.MjData(model)
    for n, v in joints.items():
        d.qpos[model.joint(n).qposadr[0]] = v
    mujoco.mj_forward(model, d)
    pair = {f"{side}_knee_link", f"{side}_ankle_roll_link"}
    return sum({model.body(model.geom_bodyid[g]).name for g in d.contact.geom[i]} == pair for i in range(d.ncon))


@pytest.mark.parametrize("side", names.SIDES)
def test_all_collisions_excludes_knee_ankle_pair(side):
    """With all link collisions, a foot pitched fully down and rolled makes its ankle-roll link's mesh touch the
    knee link (contacts in the same model built without exclusions); the G1 model excludes that pair, so the
    pose gives none."""
    from trajbooster_g1.robot.mj_model import build_spec

    options = MjModelOptions(collisions="all", fixed_base=True)
    pose = {f"{side}_ankle_pitch_joint": -0.87, f"{side}_ankle_roll_joint": 0.26 if side == "left" else -0.26,
            f"{side}_knee_joint": 0.3}
    bare = build_spec(options)
    for exclude in list(bare.excludes):
        bare.delete(exclude)
    assert _knee_ankle_contacts(bare.compile(), side, pose) > 0  # the pose does make the contacts
    assert _knee_ankle_contacts(compiled_model(options), side, pose) == 0
