"""The ``lerobot`` source settings that read the bundled sample (what ``configs/lerobot_so_arm_to_g1.yaml``
spells out), as a function for tests and examples."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from trajbooster_lerobot.sample.generate import SAMPLE_DIR
from trajbooster_lerobot.sample.scene import ARM_JOINTS, EE_FRAME, ROBOT, SIDES, URDF_FILE

G1_BASES = {"left": (0.0, 0.2, 0.8), "right": (0.0, -0.2, 0.8)}
"""Where the sample's arm bases are put in the G1's ``target_workspace`` (m): the grippers then move 0.18-0.28 m
in front of the pelvis, 0.83-0.97 m above the floor, within the G1's reach."""
EE_TO_G1_HAND = (0.70710678, 0.0, -0.70710678, 0.0)
"""``ee_rotation`` from the SO-101 ``gripper_frame_link`` axes (z along the jaws, x down at rest) to the G1
hand frame (x along the forearm, z up at rest): -90 deg about y."""


def sample_source_config(mode: str = "fk", frame: str = "target_workspace", root: Path = SAMPLE_DIR,
                         bases: dict[str, tuple[float, float, float]] | None = None, **overrides: Any) -> dict:
    """Settings of the ``lerobot`` source for the sample.

    Args:
        mode: ``fk`` (joint columns in degrees through so101.urdf) or ``columns`` (the simulated
            ``observation.ee_pose``, rotation vectors in each arm's base frame).
        frame: Output frame name.
        root: Dataset folder.
        bases: Arm base positions in ``frame``; default :data:`G1_BASES`.
    """
    bases = bases or G1_BASES
    arms = {}
    for side in SIDES:
        if mode == "fk":
            pose = {"kind": "fk", "robot": ROBOT, "urdf_file": URDF_FILE, "ee_frame": EE_FRAME,
                    "column": "observation.state", "joint_unit": "deg",
                    "joints": {j: f"{side}_{j}.pos" for j in ARM_JOINTS}}
        else:
            pose = {"kind": "columns", "rotation_format": "rotvec",
                    "position": {"column": "observation.ee_pose", "channels": [f"{side}_{c}" for c in "xyz"]},
                    "rotation": {"column": "observation.ee_pose",
                                 "channels": [f"{side}_r{c}" for c in "xyz"]}}
        arms[side] = {"pose": pose, "base": {"position": list(bases[side])}, "ee_rotation": list(EE_TO_G1_HAND),
                      # the sample writes the jaw opening in percent: 100 open (JAW_OPEN rad), 0 closed
                      "gripper": {"column": "observation.state", "channel": f"{side}_gripper.pos",
                                  "open": 100.0, "closed": 0.0}}
    cfg = {"type": "lerobot", "root": str(root), "frame": frame, **arms,
           "cameras": {"head": "observation.images.front"}}
    cfg.update(overrides)
    return cfg
