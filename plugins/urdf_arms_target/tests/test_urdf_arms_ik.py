"""IK, limits, invalidity reasons and the gripper mapping of ``urdf_arms``, against values computed independently
(forward kinematics of known joint angles by Pinocchio straight from the URDF)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from trajbooster.core.robot_descriptions import robot_urdf
from trajbooster.core.rotations import matrix_to_quat
from trajbooster.testing.fixtures import synthetic_episode
from trajbooster_urdf_arms.config import ParallelGripperConfig, UrdfArmsConfig
from trajbooster_urdf_arms.gripper import ParallelGripper
from trajbooster_urdf_arms.model import UrdfArmsRetarget

BASE_Z = 0.924  # Baxter's base above the floor (m)
LEFT = [f"left_{j}" for j in ("s0", "s1", "e0", "e1", "w0", "w1", "w2")]
RIGHT = [n.replace("left", "right") for n in LEFT]


def _baxter_targets(q_left: np.ndarray, q_right: np.ndarray):
    """Gripper poses of Baxter at known joint angles, ``(T, 2, 3)`` and ``(T, 2, 4)`` in target_workspace."""
    model = pin.buildModelFromUrdf(str(robot_urdf("baxter")))
    data = model.createData()
    pos, quat = np.empty((len(q_left), 2, 3)), np.empty((len(q_left), 2, 4))
    for t in range(len(q_left)):
        q = pin.neutral(model)
        for names, vals in ((LEFT, q_left[t]), (RIGHT, q_right[t])):
            for n, v in zip(names, vals, strict=True):
                q[model.joints[model.getJointId(n)].idx_q] = v
        pin.framesForwardKinematics(model, data, q)
        for h, f in enumerate(("left_gripper", "right_gripper")):
            m = data.oMf[model.getFrameId(f)]
            pos[t, h] = m.translation + [0, 0, BASE_Z]
            quat[t, h] = matrix_to_quat(m.rotation)
    return pos, quat


def _episode(pos, quat):
    ep = synthetic_episode(0, num_frames=len(pos), frame="target_workspace", with_video=False)
    return ep.replace(ee_pos=pos, ee_quat=quat)


def test_ik_reaches_poses_of_known_joint_angles_within_limits():
    t = np.linspace(0, 1, 20)[:, None]
    q_left = np.array([0.1, -0.6, 0.2, 1.3, -0.2, 0.8, 0.3]) + 0.3 * np.sin(3 * t)
    q_right = np.array([-0.1, -0.5, -0.2, 1.1, 0.2, 1.0, -0.3]) + 0.3 * np.cos(3 * t)
    pos, quat = _baxter_targets(q_left, q_right)
    model = UrdfArmsRetarget(UrdfArmsConfig(robot="baxter"))
    hands = ParallelGripper(ParallelGripperConfig(robot="baxter")).map(np.full((20, 2), 0.5))
    out = model.retarget([_episode(pos, quat)], [hands], [0])[0]
    assert out.ok and out.pos_err.max() < 2e-4 and out.rot_err.max() < 2e-3
    assert np.allclose(out.ee_pos, pos, atol=2e-4)
    lay = out.state_layout
    assert lay.names[:7] == tuple(LEFT) and lay.names[7:14] == tuple(RIGHT)
    arm = model.arms[0]
    q = out.state[:, lay.slice("left_arm")]
    assert (q >= arm.lower - 1e-6).all() and (q <= arm.upper + 1e-6).all()
    # the action is the next frame's state (position targets), the last frame repeats
    assert np.array_equal(out.action[:-1], out.state[1:]) and np.array_equal(out.action[-1], out.state[-1])
    # half-closed grippers: half way between open 0.020833 and closed 0
    assert np.allclose(out.state[:, lay.slice("left_gripper")], [0.0104165, -0.0104165])


def test_out_of_reach_target_is_invalid_with_a_reason_naming_the_limit():
    q = np.tile([0.0, -0.55, 0.0, 1.2, 0.0, 0.9, 0.0], (10, 1))
    pos, quat = _baxter_targets(q, q * [-1, 1, -1, 1, -1, 1, -1])
    pos[5:, 0] += [2.0, 0.0, 0.0]  # the left target jumps 2 m ahead, beyond the arm's reach
    model = UrdfArmsRetarget(UrdfArmsConfig(robot="baxter"))
    hands = ParallelGripper(ParallelGripperConfig(robot="baxter")).map(np.zeros((10, 2)))
    ep = _episode(pos, quat)
    out = model.retarget([ep], [hands], [0])[0]
    assert out.valid.tolist() == [True] * 5 + [False] * 5
    clip_t = ep.timestamps[5] - ep.timestamps[0]
    assert "left hand" in out.reason and f"clip time {clip_t:.2f} s, frame 5" in out.reason
    assert "max_pos_err 5.0 cm" in out.reason and "(5 of 10 frames invalid)" in out.reason


def test_gripper_inverse_and_bad_config():
    g = ParallelGripper(ParallelGripperConfig(robot="panda_pair"))
    c = np.array([[0.0, 1.0], [0.25, 0.75]])
    j = g.map(c)
    assert np.allclose(j.select(["left_panda_finger_joint1", "right_panda_finger_joint2"]), [[0.04, 0.0], [0.03, 0.01]])
    assert np.allclose(g.inverse(j), c)
    with pytest.raises(ValueError, match="open equals closed"):
        ParallelGripper(ParallelGripperConfig(robot=None, left={"a": (0.0, 0.0)}, right={"b": (0.0, 1.0)}))
    problems = UrdfArmsRetarget.check_config(UrdfArmsConfig(robot="nao"))
    assert problems and "presets are" in problems[0][1]


def test_hands_driven_into_each_other_collide():
    # both grippers reach for the same point 0.75 m ahead: by the end the two arms must pass through each other
    model = UrdfArmsRetarget(UrdfArmsConfig(robot="baxter"))
    ep = model.contract_episode()
    t, start = ep.num_frames, np.asarray(ep.ee_pos[0])
    s = np.linspace(0, 1, t)[:, None, None]
    ep = ep.replace(ee_pos=start[None] + (np.array([0.75, 0.0, 1.05]) - start[None]) * s,
                    ee_quat=np.repeat(np.asarray(ep.ee_quat[:1]), t, 0))
    hands = ParallelGripper(ParallelGripperConfig(robot="baxter")).map(np.zeros((t, 2)))
    out = model.retarget([ep], [hands], [0])[0]
    assert out.pos_err.max() < 1e-3  # the IK reaches both targets: only the collision makes frames invalid
    assert out.valid[0] and not out.valid[-1]
    assert out.reason.startswith("self-collision: ") and "clip time" in out.reason
    assert "left_" in out.reason and "right_" in out.reason
    free = UrdfArmsRetarget(UrdfArmsConfig(robot="baxter", self_collision=False)).retarget([ep], [hands], [0])[0]
    assert free.ok


def test_targets_past_a_joint_limit_keep_every_joint_within_its_limits():
    # poses made with the left elbow bent 0.3 rad past its upper limit (2.618 rad)
    t = np.linspace(0, 1, 10)[:, None]
    q_left = np.array([0.0, -0.4, 0.0, 2.618, 0.0, 0.5, 0.0]) + t * [0, 0, 0, 0.3, 0, 0, 0]
    pos, quat = _baxter_targets(q_left, np.tile([0.0, -0.55, 0.0, 1.2, 0.0, 0.9, 0.0], (10, 1)))
    model = UrdfArmsRetarget(UrdfArmsConfig(robot="baxter", self_collision=False))
    hands = ParallelGripper(ParallelGripperConfig(robot="baxter")).map(np.zeros((10, 2)))
    out = model.retarget([_episode(pos, quat)], [hands], [0])[0]
    arm = model.arms[0]
    q = out.state[:, out.state_layout.slice("left_arm")].astype(float)
    assert (q >= arm.lower - 1e-6).all() and (q <= arm.upper + 1e-6).all(), q.max(0) - arm.upper
    assert out.pos_err[-1, 0] > 1e-3 or out.rot_err[-1, 0] > 1e-2  # that pose needs the elbow past its limit
