"""Simulated Unitree G1 demonstrations with the G1's own head camera (stand-in for teleoperation data).

* :mod:`.tasks`: procedural pick-and-place tasks (support height, object, scripted min-jerk wrist path).
* :mod:`.scene`: MuJoCo scene (support box, object, head camera at the D435 mount) for rendering.
* :mod:`.replay`, :mod:`.render`: kinematic replay of a retargeted episode (waist fitted), head/chase cameras.
* :mod:`.inferred`: a table and object guessed from where a retargeted episode's hands close (report replays).
* :mod:`.generate`: script -> ``g1_hierarchical`` retarget -> head video -> LeRobot v3 dataset.
* ``trajbooster g1-make-demos`` (:mod:`.cli`).

The names below are imported on first use, so the ``g1-make-demos`` command loads without MuJoCo.
"""

from __future__ import annotations

import importlib
from typing import Any

_MODULE_OF = {"DEFAULT_DATASET": "generate", "load_scenes": "generate", "make_demos": "generate",
              "render_episode": "render", "render_target_episode": "render", "Box": "scene", "DemoScene": "scene",
              "SceneObject": "scene", "VARIANTS": "tasks", "TaskVariant": "tasks", "make_script": "tasks"}

__all__ = ["DEFAULT_DATASET", "VARIANTS", "Box", "DemoScene", "SceneObject", "TaskVariant", "load_scenes",
           "make_demos", "make_script", "render_episode", "render_target_episode"]


def __getattr__(name: str) -> Any:
    if name not in _MODULE_OF:
        raise AttributeError(f"module 'trajbooster_g1.demos' has no attribute {name!r}")
    return getattr(importlib.import_module(f"trajbooster_g1.demos.{_MODULE_OF[name]}"), name)
