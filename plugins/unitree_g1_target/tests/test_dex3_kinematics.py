"""dex3 mapper and g1 kinematics."""

import numpy as np
import pytest

from trajbooster.core.types import JointTrajectory
from trajbooster_g1.dex3 import Dex3Mapper, Dex3MapperConfig
from trajbooster_g1.kinematics import G1Kinematics, G1KinematicsConfig
from trajbooster_g1.robot import assets, names
from trajbooster_g1.robot.mj_model import MjModelOptions
from trajbooster_g1.sim import SimConfig, VecSim


def test_dex3_round_trip_and_limits():
    m = Dex3Mapper(Dex3MapperConfig())
    assert m.joint_names == names.HAND_JOINTS
    c = np.stack([np.linspace(0, 1, 11), np.linspace(1, 0, 11)], axis=1)
    traj = m.map(c)
    assert np.allclose(traj.positions[0, :7], 0) and np.allclose(traj.positions[0, 7:], m.closed[1])
    info = assets.joint_info()
    for j, n in enumerate(traj.names):
        assert np.all(traj.positions[:, j] >= info[n].lower - 1e-9) and np.all(traj.positions[:, j] <= info[n].upper + 1e-9)
    assert np.allclose(m.inverse(traj), c)
    # superset of joints, other order: still matched by name
    extra = JointTrajectory(("x",) + traj.names[::-1], np.concatenate([np.zeros((11, 1)), traj.positions[:, ::-1]], 1))
    assert np.allclose(m.inverse(extra), c)
    assert m.closed[1, 3] > 0 > m.closed[0, 3]  # right index curls positive, left negative


def test_dex3_bad_config():
    with pytest.raises(ValueError, match=r"closed_left.index_0: 0.5 outside"):
        Dex3Mapper(Dex3MapperConfig(closed_left={**Dex3MapperConfig().closed_left, "index_0": 0.5}))
    with pytest.raises(ValueError, match="needs exactly the joints"):
        Dex3Mapper(Dex3MapperConfig(closed_left={"thumb_0": 0.0}))


def test_kinematics_matches_simulated_sites():
    kin = G1Kinematics(G1KinematicsConfig())
    rng = np.random.default_rng(0)
    q = rng.uniform(-0.5, 0.5, (3, 14))
    pos, quat = kin.ee_poses(JointTrajectory(names.ARM_JOINTS, q))
    assert pos.shape == (3, 2, 3) and quat.shape == (3, 2, 4)
    sim = VecSim(1, SimConfig(model=MjModelOptions(fixed_base=True)))
    import mujoco
    d = sim.datas[0]
    for t in range(3):
        d.qpos[sim._qadr[sim.joint_index(names.ARM_JOINTS)]] = q[t]
        mujoco.mj_kinematics(sim.model, d)
        obs = sim.observe()
        assert np.allclose(obs.ee_pos[0], pos[t], atol=1e-6)
    assert pos[0, 0, 1] > 0 > pos[0, 1, 1]  # left hand on +y
    with pytest.raises(KeyError, match="left_elbow_joint"):
        kin.ee_poses(JointTrajectory(names.ARM_JOINTS[:3], q[:, :3]))
