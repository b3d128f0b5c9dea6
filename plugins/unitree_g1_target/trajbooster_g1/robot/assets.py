"""Where the G1 URDF lives and what it says about each joint.

The URDF and meshes come from the ``example-robot-data`` package (found by
:func:`trajbooster.core.robot_descriptions.share_dir`). Joint metadata is read with yourdfpy.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from pathlib import Path

from trajbooster.core.robot_descriptions import resolved_urdf_text, share_dir

URDF_NAME = "g1_29dof_with_hand_rev_1_0.urdf"


def description_dir() -> Path:
    """The installed ``g1_description`` folder (holds ``urdf/`` and ``meshes/``).

    Raises:
        FileNotFoundError: example-robot-data (or its G1 URDF) is not installed in this environment.
    """
    folder = share_dir() / "robots" / "g1_description"
    if not (folder / "urdf" / URDF_NAME).is_file():
        raise FileNotFoundError(f"{folder}/urdf/{URDF_NAME} not found; install the 'example-robot-data' package")
    return folder


def urdf_path() -> Path:
    """Path of the G1 29-DoF URDF with Dex-3 hands."""
    return description_dir() / "urdf" / URDF_NAME


def mesh_dir() -> Path:
    """Folder holding the STL meshes."""
    return description_dir() / "meshes"


@functools.cache
def urdf_text_resolved() -> str:
    """URDF text with ``package://`` mesh URIs replaced by absolute file paths."""
    return resolved_urdf_text(urdf_path())


@dataclass(frozen=True)
class JointInfo:
    """URDF facts about one revolute joint.

    Attributes:
        name: Joint name.
        lower: Lower position limit (rad).
        upper: Upper position limit (rad).
        effort: Effort limit (Nm).
        velocity: Velocity limit (rad/s).
        parent: Parent link name.
        child: Child link name.
    """

    name: str
    lower: float
    upper: float
    effort: float
    velocity: float
    parent: str
    child: str


@functools.cache
def joint_info() -> dict[str, JointInfo]:
    """Metadata of every revolute joint of the URDF, keyed by name."""
    import yourdfpy  # here: it imports trimesh (seconds), which registering the plugin does not need

    urdf = yourdfpy.URDF.load(str(urdf_path()), build_scene_graph=False, load_meshes=False,
                              build_collision_scene_graph=False, load_collision_meshes=False)
    out = {}
    for name, j in urdf.joint_map.items():
        if j.type not in ("revolute", "continuous", "prismatic"):
            continue
        lim = j.limit
        out[name] = JointInfo(name, float(lim.lower), float(lim.upper), float(lim.effort),
                              float(lim.velocity), j.parent, j.child)
    return out
