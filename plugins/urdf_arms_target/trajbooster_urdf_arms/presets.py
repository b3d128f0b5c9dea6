"""Robots by name: two arms each, ready to retarget onto. Pure data (no model is loaded here).

Where a number comes from:

* ``baxter``: the URDF root ``base`` stands 0.924 m above the floor (the bottom of the pedestal's collision mesh
  in example-robot-data's URDF lies 0.924 m below ``base``). Hand frame ``left_gripper``/``right_gripper``: z
  points out of the gripper, the fingers close along y. Fingers: 0.0208 m (open, tips 7.3 cm apart) to 0
  (closed, 3.1 cm apart), mirrored on the second finger.
* ``panda_pair``: two Franka Pandas on stands 0.75 m high, 0.6 m apart, facing forward (x); hand frame
  ``panda_hand_tcp`` (z out of the hand, fingers along y), fingers 0.04 m (open) to 0 (closed). Joint names get
  ``left_`` / ``right_`` prefixes (both arms are the same URDF). Start pose: Franka's "ready" pose.
* ``talos``: PAL Talos with a fixed pelvis (the URDF root ``base_link``, 1.083 m above the floor, from its
  ``left_sole_link`` with straight legs); legs and torso stay at 0, the IK moves the 7 arm joints. Hand frame
  ``gripper_*_base_link`` (points down at the zero pose); gripper joint ``gripper_*_joint`` 0 (open) to -0.96
  (closed, its limit). The right gripper frame is the left one turned half a turn about z (as in the URDF), so
  only positions mirror between the hands.
"""

from __future__ import annotations

from trajbooster_urdf_arms.config import ArmConfig, Placement

_BAXTER_POSTURE = {"s0": 0.0, "s1": -0.55, "e0": 0.0, "e1": 1.2, "w0": 0.0, "w1": 0.9, "w2": 0.0}
_PANDA_READY = {"panda_joint1": 0.0, "panda_joint2": -0.785, "panda_joint3": 0.0, "panda_joint4": -2.356,
                "panda_joint5": 0.0, "panda_joint6": 1.571, "panda_joint7": 0.785}
_TALOS_POSTURE = {"1": -0.25, "2": 0.0, "3": 0.0, "4": -1.1, "5": 0.0, "6": 0.0, "7": 0.0}  # hand ~(0.36, 0.21, 0.98) m


def _baxter(side: str) -> ArmConfig:
    s = side[0]
    sign = 1.0 if side == "left" else -1.0
    return ArmConfig(robot="baxter", ee_frame=f"{side}_gripper", base=Placement(position=(0.0, 0.0, 0.924)),
                     gripper={f"{s}_gripper_l_finger_joint": (0.020833, 0.0),
                              f"{s}_gripper_r_finger_joint": (-0.020833, 0.0)},
                     posture={f"{side}_{k}": (v * sign if k in ("s0", "e0", "w0", "w2") else v)
                              for k, v in _BAXTER_POSTURE.items()})


def _panda(side: str) -> ArmConfig:
    y = 0.3 if side == "left" else -0.3
    return ArmConfig(robot="panda", urdf_file="panda.urdf", ee_frame="panda_hand_tcp",
                     base=Placement(position=(0.0, y, 0.75)), joint_prefix=f"{side}_",
                     gripper={"panda_finger_joint1": (0.04, 0.0), "panda_finger_joint2": (0.04, 0.0)},
                     posture=dict(_PANDA_READY))


def _talos(side: str) -> ArmConfig:
    sign = 1.0 if side == "left" else -1.0
    return ArmConfig(robot="talos", urdf_file="talos_full_v2.urdf", ee_frame=f"gripper_{side}_base_link",
                     base=Placement(position=(0.0, 0.0, 1.083)),
                     gripper={f"gripper_{side}_joint": (0.0, -0.959931)},
                     posture={f"arm_{side}_{k}_joint": (v if k == "4" else v * sign)  # mirrors the hand position
                              for k, v in _TALOS_POSTURE.items()})


PRESETS = {"baxter": (_baxter("left"), _baxter("right")),
           "panda_pair": (_panda("left"), _panda("right")),
           "talos": (_talos("left"), _talos("right"))}
"""Preset name -> (left arm, right arm)."""


def arms_of(robot: str | None, left: ArmConfig | None, right: ArmConfig | None) -> tuple[ArmConfig, ArmConfig]:
    """The two arms of a config: the preset's, each replaced by an explicitly given arm.

    Raises:
        ValueError: unknown preset (the message lists them), or an arm missing without a preset.
    """
    if robot is None:
        if left is None or right is None:
            raise ValueError("without a preset robot both left and right arms must be given")
        return left, right
    if robot not in PRESETS:
        raise ValueError(f"unknown urdf_arms robot {robot!r}; presets are {sorted(PRESETS)}")
    pl, pr = PRESETS[robot]
    return left or pl, right or pr
