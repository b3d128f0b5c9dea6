"""Entry point of the ``trajbooster-urdf-arms`` distribution (group ``trajbooster``, name ``urdf_arms``).

Registration imports the config classes only (pydantic); Pinocchio is imported when a component is built.
"""

from __future__ import annotations

from trajbooster.core.hookspecs import hookimpl

_PKG = "trajbooster_urdf_arms"


@hookimpl
def trajbooster_register(registry) -> None:
    """Register the retarget model ``urdf_arms``, its kinematics and the hand mapper ``parallel_gripper``."""
    from trajbooster_urdf_arms.config import ParallelGripperConfig, UrdfArmsConfig, UrdfArmsKinematicsConfig

    registry.add_retarget("urdf_arms", f"{_PKG}.model:UrdfArmsRetarget", UrdfArmsConfig)
    registry.add("kinematics", "urdf_arms", f"{_PKG}.kinematics:UrdfArmsKinematics", UrdfArmsKinematicsConfig)
    registry.add_ee_mapper("parallel_gripper", f"{_PKG}.gripper:ParallelGripper", ParallelGripperConfig)


@hookimpl
def trajbooster_cli(cli) -> None:
    """Add ``trajbooster urdf-arms-workspace``."""
    from trajbooster_urdf_arms.cli import workspace_command

    cli.add_command(workspace_command)
