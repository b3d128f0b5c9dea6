"""Demonstrations by simulation: the scripted demonstrator on training layouts, successful episodes exported.

Each training layout (seed stream ``"train"``, never an evaluation layout) is executed in physics by
:mod:`.demonstrator`; only the episodes judged successful from the physics state are rendered (head camera)
and written as a LeRobot v3 dataset with the retargeted triplets' state and action layouts, plus each episode's
layout as ``observation.scene`` (:data:`~trajbooster_g1.tasksuite.layout.SCENE_NAMES`, constant over the episode),
for policies that learn to read the scene off the first frame (``gr00t_flow``'s ``scene_key``). The summary
records the script's own success rate per task and height bucket, and why each left-out episode failed.
"""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

from trajbooster.core import progress
from trajbooster.core.config import ExportConfig
from trajbooster.core.errors import EpisodeError
from trajbooster.core.exporter import write_lerobot_dataset
from trajbooster.core.video import ArrayVideo
from trajbooster_g1.demos.scene import HEAD_CAMERA
from trajbooster_g1.tasksuite.demonstrator import DemoResult, demonstrate, make_model, render_frames
from trajbooster_g1.tasksuite.layout import SCENE_NAMES, TASKS, draw_layouts
from trajbooster_g1.tasksuite.scene import task_model

LAYOUTS_FILE = "meta/g1_task_layouts.json"
"""Sidecar: the generation settings, the script's success table and every exported episode's layout."""


def success_table(results: Sequence[DemoResult]) -> dict[str, dict[str, dict[str, int]]]:
    """``{task: {bucket: {"n", "successes", "falls"}}}`` of demonstrator results."""
    out: dict[str, dict[str, dict[str, int]]] = {}
    for r in results:
        cell = out.setdefault(r.layout.task, {}).setdefault(r.layout.bucket, {"n": 0, "successes": 0, "falls": 0})
        cell["n"] += 1
        cell["successes"] += int(r.judgement.success)
        cell["falls"] += int(r.judgement.fell)
    return out


def failure(r: DemoResult) -> str:
    """Why a demonstration failed, in words."""
    j = r.judgement
    if j.fell:
        return f"robot fell ({r.episode.reason})"
    if not j.lifted:
        return "object never lifted 5 cm"
    return f"object ended {j.goal_dist * 100:.1f} cm from the goal (or not resting upright)"


def make_task_demos(out: Path, episodes_per_task: int, seed: int = 0, tasks: Sequence[str] | None = None,
                    image_size: int = 128, batch: int = 8, registry: Any = None) -> dict[str, Any]:
    """Demonstrate ``episodes_per_task`` training layouts of each task in physics and export the successes.

    Args:
        out: Dataset folder (replaced if it exists).
        episodes_per_task: Layouts per task (spread evenly over the height buckets).
        seed: Layout seed.
        tasks: Task names (default: all).
        image_size: Head-camera frame size (px, square, even).
        batch: Environments simulated side by side.

    Returns:
        The summary (also in :data:`LAYOUTS_FILE`): per-task/bucket success table of the script, kept and
        left-out episodes with reasons.

    Raises:
        EpisodeError: no demonstration succeeded (nothing to export); the summary is printed in the message.
    """
    names = list(tasks or TASKS)
    from trajbooster.core.plugins import get_registry

    reg = registry or get_registry()
    model = make_model(reg)
    hands = reg.create("ee_mapper", {"type": "dex3"})
    layouts = [lay for t in names for lay in draw_layouts(t, episodes_per_task, seed, "train")]
    results: list[DemoResult] = []
    with progress.task("demonstrating in physics", total=len(layouts)) as bar:
        for s in range(0, len(layouts), batch):
            results.extend(demonstrate(layouts[s:s + batch], model, hands, batch=batch))
            bar.advance(len(layouts[s:s + batch]))
    table = success_table(results)
    kept = [r for r in results if r.judgement.success]
    left_out = {r.episode.episode_id: failure(r) for r in results if not r.judgement.success}
    summary = {"episodes": len(results), "kept": len(kept), "success_rate": len(kept) / max(len(results), 1),
               "script_success": table, "left_out": left_out, "seed": seed, "image_size": image_size}
    if not kept:
        raise EpisodeError(f"none of the {len(results)} scripted demonstrations succeeded in physics; script "
                           f"success per task and bucket: {json.dumps(table)}", file=str(out))
    renderer = mujoco.Renderer(task_model((image_size, image_size)), image_size, image_size)

    def rendered():  # one episode's frames in memory at a time, written as they are rendered
        with progress.task("rendering head camera and writing episodes", total=len(kept)) as bar:
            for r in kept:
                frames = render_frames(r, renderer, HEAD_CAMERA, np.asarray(r.episode.timestamps))
                yield dataclasses.replace(r.episode, cameras={"head": ArrayVideo(frames, f"{r.episode.episode_id}/head")},
                                          extras={**r.episode.extras, "scene": r.layout.scene})
                bar.advance(1)

    cfg = ExportConfig(repo_id="trajbooster/g1_task_demos", cameras={"head": "ego_view"},
                       image_size=(image_size, image_size), robot_type="unitree_g1",
                       observation_extras={"scene": list(SCENE_NAMES)})
    try:
        write_lerobot_dataset(rendered(), Path(out), cfg)
    finally:
        renderer.close()
    layouts_out = {r.episode.episode_id: r.layout.to_dict() for r in kept}
    (Path(out) / LAYOUTS_FILE).write_text(json.dumps({"summary": summary, "layouts": layouts_out}, indent=1))
    return summary
