"""The ``g1`` kinematics component against MuJoCo's own forward kinematics of the same URDF: wrist sites'
positions and (wxyz, MuJoCo's native order) orientations on random arm and waist configurations."""

from __future__ import annotations

import mujoco
import numpy as np

from trajbooster.core.types import JointTrajectory
from trajbooster_g1.kinematics import G1Kinematics, G1KinematicsConfig
from trajbooster_g1.robot import names
from trajbooster_g1.robot.mj_model import MjModelOptions, compiled_model


def test_g1_kinematics_matches_mujoco_sites():
    kin = G1Kinematics(G1KinematicsConfig(use_waist=True))
    model = compiled_model(MjModelOptions(fixed_base=True))  # pelvis welded at the nominal standing height
    data = mujoco.MjData(model)
    rng = np.random.default_rng(4)
    joint_names = kin.joint_names
    lo = np.array([model.joint(n).range[0] for n in joint_names])
    hi = np.array([model.joint(n).range[1] for n in joint_names])
    q = lo + rng.uniform(0.1, 0.9, (12, len(joint_names))) * (hi - lo)
    pos, quat = kin.ee_poses(JointTrajectory(joint_names, q))
    sites = [model.site(s).id for s in names.EE_SITES]
    for t, row in enumerate(q):
        for n, v in zip(joint_names, row, strict=True):
            data.qpos[model.joint(n).qposadr[0]] = v
        mujoco.mj_kinematics(model, data)
        for h, sid in enumerate(sites):
            np.testing.assert_allclose(pos[t, h], data.site_xpos[sid], atol=1e-6)
            want = np.empty(4)
            mujoco.mju_mat2Quat(want, data.site_xmat[sid])
            sign = 1.0 if np.dot(want, quat[t, h]) >= 0 else -1.0
            np.testing.assert_allclose(sign * quat[t, h], want, atol=1e-6)
