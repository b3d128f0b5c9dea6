"""Entry point of the ``trajbooster-unitree-g1`` distribution (group ``trajbooster``, name ``unitree_g1``)."""

from __future__ import annotations

from trajbooster.core.hookspecs import hookimpl
from trajbooster_g1.dex3 import Dex3Mapper, Dex3MapperConfig
from trajbooster_g1.ik.arm_ik import ArmIKBase, DlsArmIK, DlsArmIKConfig
from trajbooster_g1.kinematics import G1Kinematics, G1KinematicsConfig
from trajbooster_g1.managers import ManagerBase, PlannerManager, PlannerManagerConfig
from trajbooster_g1.managers.learned import LearnedManager, LearnedManagerConfig
from trajbooster_g1.retarget import G1HierarchicalConfig, G1HierarchicalRetarget
from trajbooster_g1.workers.base import WorkerBase
from trajbooster_g1.workers.model_based import ModelBasedConfig, ModelBasedWorker
from trajbooster_g1.workers.policy_file import PolicyFileWorker, PolicyFileWorkerConfig


@hookimpl
def trajbooster_register(registry) -> None:
    """Declare the ``g1.worker`` / ``g1.arm_ik`` kinds and register the plugin's components."""
    registry.add_kind("g1.worker", WorkerBase, "G1 lower-body worker: (vx, vy, vyaw, h) -> 12 leg joint targets")
    registry.add_kind("g1.arm_ik", ArmIKBase, "G1 arm policy: both wrist poses (pelvis frame) -> arm joints")
    registry.add("g1.arm_ik", "dls", DlsArmIK, DlsArmIKConfig)
    registry.add("ee_mapper", "dex3", Dex3Mapper, Dex3MapperConfig)
    registry.add("kinematics", "g1", G1Kinematics, G1KinematicsConfig)
    registry.add("g1.worker", "policy_file", PolicyFileWorker, PolicyFileWorkerConfig)
    registry.add("g1.worker", "model_based", ModelBasedWorker, ModelBasedConfig)
    # hierarchical retargeting (branch g1-retarget)
    from trajbooster_g1.tasksuite.suite import G1Tasks, G1TasksConfig

    registry.add("task_suite", "g1_tasks", G1Tasks, G1TasksConfig)
    registry.add_kind("g1.manager", ManagerBase, "G1 manager: wrist references + body state -> (vx, vy, vyaw, h)")
    registry.add("g1.manager", "planner", PlannerManager, PlannerManagerConfig)
    registry.add("g1.manager", "learned", LearnedManager, LearnedManagerConfig)
    registry.add("retarget", "g1_hierarchical", G1HierarchicalRetarget, G1HierarchicalConfig)


@hookimpl
def trajbooster_cli(cli) -> None:
    """Add ``trajbooster g1-render``, ``g1-make-demos`` and ``g1-calibrate-worker``."""
    from trajbooster_g1.cli import g1_calibrate_worker, g1_render
    from trajbooster_g1.demos.cli import g1_make_demos

    cli.add_command(g1_render)
    cli.add_command(g1_make_demos)
    cli.add_command(g1_calibrate_worker)
    from trajbooster_g1.tasksuite.cli import g1_make_task_demos

    cli.add_command(g1_make_task_demos)
