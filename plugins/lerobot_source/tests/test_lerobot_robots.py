"""Robots by name from example-robot-data: the URDF is found, Pinocchio builds it, and FK follows a joint."""

from __future__ import annotations

import numpy as np
import pytest

from trajbooster.core.robot_descriptions import robot_names, robot_urdf
from trajbooster_lerobot.kinematics import ArmKinematics

ARMS = [  # robot, urdf_file, end-effector frame, a joint that moves it
    ("so_arm", "so101.urdf", "gripper_frame_link", "shoulder_pan"),
    ("panda", "panda.urdf", "panda_hand", "panda_joint1"),
    ("ur", "ur5_robot.urdf", "tool0", "shoulder_pan_joint"),
    ("z1", None, "link06", "joint1"),
    ("kinova", None, "j2s6s200_end_effector", "j2s6s200_joint_1"),
]


@pytest.mark.parametrize(("robot", "urdf_file", "frame", "joint"), ARMS, ids=[a[0] for a in ARMS])
def test_arm_by_name_turns_about_its_first_joint(robot, urdf_file, frame, joint):
    kin = ArmKinematics(robot_urdf(robot, urdf_file), frame, (joint,))
    pos, rot = kin.poses(np.array([[0.0], [0.3]]))
    # a base joint turning by 0.3 rad turns the end effector by 0.3 rad (relative rotation angle)
    rel = rot[1] @ rot[0].T
    angle = np.arccos(np.clip((np.trace(rel) - 1) / 2, -1, 1))
    assert angle == pytest.approx(0.3, abs=1e-9)
    assert np.linalg.norm(pos[1] - pos[0]) > 1e-3
    # the joint at 0 rad is the URDF's zero: the same pose as with the joint left out (held at 0)
    rest_pos, rest_rot = ArmKinematics(robot_urdf(robot, urdf_file), frame, ()).poses(np.zeros((1, 0)))
    np.testing.assert_allclose(pos[0], rest_pos[0], atol=1e-12)
    np.testing.assert_allclose(rot[0], rest_rot[0], atol=1e-12)


def test_unknown_names_list_the_choices():
    assert {"so_arm", "panda", "ur", "z1", "kinova", "talos"} <= set(robot_names())
    with pytest.raises(ValueError, match="robots are"):
        robot_urdf("so_arms")
    with pytest.raises(ValueError, match="so101.urdf"):
        robot_urdf("so_arm")
    with pytest.raises(ValueError, match="no joint 'elbow'.*shoulder_pan"):
        ArmKinematics(robot_urdf("so_arm", "so101.urdf"), "gripper_frame_link", ("elbow",))
