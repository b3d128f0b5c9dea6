"""MuJoCo scene of the sample: two SO-101 arms (example-robot-data ``so_arm/so101.urdf``) on a table.

Each arm's URDF root (``base_link``) is placed at :data:`BASES` in the world; the ``gripper_frame_link``
(a fixed frame of the URDF, which MuJoCo's URDF import fuses away) is kept as a site per arm, so the
simulated end-effector pose can be read independently of Pinocchio. Joints are driven by position
servos; contacts are off (the arms never touch anything). Camera ``front`` looks at both arms from in
front of the table, pitched down. Rendering is offscreen (``MUJOCO_GL=egl``).
"""

from __future__ import annotations

import mujoco
import numpy as np

from trajbooster.core.robot_descriptions import resolved_urdf_text, robot_urdf

ROBOT, URDF_FILE, EE_FRAME = "so_arm", "so101.urdf", "gripper_frame_link"
ARM_JOINTS = ("shoulder_pan", "shoulder_lift", "elbow_flex", "wrist_flex", "wrist_roll")
GRIPPER_JOINT = "gripper"
SIDES = ("left", "right")
BASES = {"left": (0.0, 0.18, 0.0), "right": (0.0, -0.18, 0.0)}
"""Arm base positions in the table frame (origin on the table top, x forward, z up), m; no rotation."""
GRIPPER_FRAME = ((-0.0079, -0.000218121, -0.0981274), (0.0, np.pi, 0.0))
"""``gripper_frame_joint`` origin in ``gripper_link`` (xyz m, rpy rad), as in the URDF."""
KP, KD = 15.0, 0.3
"""Position-servo gains, N m / rad and N m s / rad."""
ARMATURE, DAMPING = 0.01, 0.1
"""Joint armature (kg m^2) and damping (N m s / rad): the URDF has neither; without armature the light
links make the servos unstable at this time step."""
TIMESTEP = 0.002


def build_model() -> mujoco.MjModel:
    """Compile the two-arm scene."""
    urdf = resolved_urdf_text(robot_urdf(ROBOT, URDF_FILE))
    world = mujoco.MjSpec()
    world.option.timestep = TIMESTEP
    world.option.disableflags |= mujoco.mjtDisableBit.mjDSBL_CONTACT
    world.visual.global_.offwidth, world.visual.global_.offheight = 320, 240
    world.visual.quality.shadowsize = 0
    world.visual.quality.offsamples = 0
    wb = world.worldbody
    wb.add_light(pos=[0.3, 0, 1.5], dir=[0, 0, -1], castshadow=False, diffuse=[0.6, 0.6, 0.6])
    wb.add_geom(type=mujoco.mjtGeom.mjGEOM_PLANE, size=[2, 2, 0.1], pos=[0, 0, -0.75], rgba=[0.6, 0.6, 0.58, 1])
    wb.add_geom(type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.35, 0.45, 0.375], pos=[0.2, 0, -0.375],
                rgba=[0.55, 0.4, 0.25, 1])
    wb.add_geom(type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.02, 0.02, 0.02], pos=[0.25, 0.0, 0.02],
                rgba=[0.85, 0.15, 0.15, 1])
    wb.add_camera(name="front", pos=[0.85, 0.0, 0.55], fovy=60.0,
                  xyaxes=[0, 1, 0, -0.55, 0, 0.835])
    for side in SIDES:
        arm = mujoco.MjSpec.from_string(urdf)
        frame = wb.add_frame(pos=list(BASES[side]))
        wb_base = frame.attach_body(arm.worldbody.first_body(), f"{side}_", "")
        del wb_base
    for side in SIDES:
        gripper = world.body(f"{side}_gripper_link")
        pos, rpy = GRIPPER_FRAME
        quat = np.zeros(4)
        mujoco.mju_euler2Quat(quat, np.asarray(rpy), "xyz")
        gripper.add_site(name=f"{side}_ee", pos=list(pos), quat=list(quat), size=[0.005, 0, 0])
        for j in (*ARM_JOINTS, GRIPPER_JOINT):
            name = f"{side}_{j}"
            world.add_actuator(name=name, target=name, trntype=mujoco.mjtTrn.mjTRN_JOINT,
                               gainprm=[KP] + [0] * 9, biastype=mujoco.mjtBias.mjBIAS_AFFINE,
                               biasprm=[0, -KP, -KD] + [0] * 7)
    model = world.compile()
    model.dof_armature[:] = ARMATURE
    model.dof_damping[:] = DAMPING
    return model
