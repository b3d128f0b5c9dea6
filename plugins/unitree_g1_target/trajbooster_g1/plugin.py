"""Entry point of the ``trajbooster-unitree-g1`` distribution (group ``trajbooster``, name ``unitree_g1``).

Registration imports config classes only; implementations (and the kinds' base classes) are named as
``"module:Class"`` and imported when a component is built. Several configs still live beside their
implementation (MuJoCo, Pinocchio); none of them imports torch.
"""

from __future__ import annotations

from trajbooster.core.hookspecs import hookimpl

_G1 = "trajbooster_g1"


@hookimpl
def trajbooster_register(registry) -> None:
    """Declare the ``g1.worker`` / ``g1.arm_ik`` / ``g1.manager`` kinds and register the plugin's components."""
    from trajbooster_g1.dex3 import Dex3MapperConfig
    from trajbooster_g1.ik.arm_ik import DlsArmIKConfig
    from trajbooster_g1.kinematics import G1KinematicsConfig
    from trajbooster_g1.managers.learned_config import LearnedManagerChecks, LearnedManagerConfig
    from trajbooster_g1.managers.planner import PlannerManagerConfig
    from trajbooster_g1.retarget.model import G1HierarchicalConfig
    from trajbooster_g1.tasksuite.config import G1TasksConfig
    from trajbooster_g1.workers.model_based.config import ModelBasedConfig
    from trajbooster_g1.workers.policy_file import PolicyFileWorkerConfig

    registry.add_kind("g1.worker", f"{_G1}.workers.base:WorkerBase",
                      "G1 lower-body worker: (vx, vy, vyaw, h) -> 12 leg joint targets")
    registry.add_kind("g1.arm_ik", f"{_G1}.ik.arm_ik:ArmIKBase",
                      "G1 arm policy: both wrist poses (pelvis frame) -> arm joints")
    registry.add("g1.arm_ik", "dls", f"{_G1}.ik.arm_ik:DlsArmIK", DlsArmIKConfig)
    registry.add("ee_mapper", "dex3", f"{_G1}.dex3:Dex3Mapper", Dex3MapperConfig)
    registry.add("kinematics", "g1", f"{_G1}.kinematics:G1Kinematics", G1KinematicsConfig)
    registry.add("g1.worker", "policy_file", f"{_G1}.workers.policy_file:PolicyFileWorker", PolicyFileWorkerConfig)
    registry.add("g1.worker", "model_based", f"{_G1}.workers.model_based.worker:ModelBasedWorker", ModelBasedConfig)
    # hierarchical retargeting
    registry.add_kind("g1.manager", f"{_G1}.managers.base:ManagerBase",
                      "G1 manager: wrist references + body state -> (vx, vy, vyaw, h)")
    registry.add("g1.manager", "planner", f"{_G1}.managers.planner:PlannerManager", PlannerManagerConfig)
    registry.add("g1.manager", "learned", f"{_G1}.managers.learned:LearnedManager", LearnedManagerConfig,
                 checks=LearnedManagerChecks)
    registry.add("retarget", "g1_hierarchical", f"{_G1}.retarget.model:G1HierarchicalRetarget", G1HierarchicalConfig)
    registry.add("task_suite", "g1_tasks", f"{_G1}.tasksuite.suite:G1Tasks", G1TasksConfig)


@hookimpl
def trajbooster_cli(cli) -> None:
    """Add ``trajbooster g1-render``, ``g1-make-demos`` and ``g1-calibrate-worker``."""
    from trajbooster_g1.cli import g1_calibrate_worker, g1_render
    from trajbooster_g1.demos.cli import g1_make_demos

    cli.add_command(g1_render)
    cli.add_command(g1_make_demos)
    cli.add_command(g1_calibrate_worker)
    from trajbooster_g1.tasksuite.cli import g1_make_task_demos, g1_task_dagger

    cli.add_command(g1_make_task_demos)
    cli.add_command(g1_task_dagger)
