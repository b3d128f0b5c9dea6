"""Simulated Unitree G1 demonstrations with the G1's own head camera (stand-in for teleoperation data).

* :mod:`.tasks`: procedural pick-and-place tasks (support height, object, scripted min-jerk wrist path).
* :mod:`.scene`: MuJoCo scene (support box, object, head camera at the D435 mount) for rendering.
* :mod:`.replay`, :mod:`.render`: kinematic replay of a retargeted episode (waist fitted), head/chase cameras.
* :mod:`.generate`: script -> ``g1_hierarchical`` retarget -> head video -> LeRobot v3 dataset.
* ``trajbooster g1-make-demos`` (:mod:`.cli`).
"""

from trajbooster_g1.demos.generate import DEFAULT_DATASET, load_scenes, make_demos
from trajbooster_g1.demos.render import render_episode, render_target_episode
from trajbooster_g1.demos.scene import Box, DemoScene, SceneObject
from trajbooster_g1.demos.tasks import VARIANTS, TaskVariant, make_script

__all__ = ["DEFAULT_DATASET", "VARIANTS", "Box", "DemoScene", "SceneObject", "TaskVariant", "load_scenes",
           "make_demos", "make_script", "render_episode", "render_target_episode"]
