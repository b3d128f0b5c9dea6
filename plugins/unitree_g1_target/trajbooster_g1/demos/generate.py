"""Generate simulated G1 demonstrations: scripted task -> ``g1_hierarchical`` retarget -> head camera -> LeRobot.

Each scripted episode (:mod:`.tasks`) becomes a :class:`~trajbooster.core.types.SourceEpisode` already in the
``"target_workspace"`` frame, its closure goes through the ``dex3`` end-effector mapper, and both go through the
``g1_hierarchical`` retarget model (planner manager) exactly as mapped Agibot episodes do, so the state and
action layouts are the same as the retargeted Agibot triplets'. The head camera is then rendered from the
retargeted motion (:mod:`.render`) and attached as camera ``"head"`` (an
:class:`~trajbooster.core.video.ArrayVideo`); the core exporter writes it as ``observation.images.ego_view``.
Episodes the retarget model marks invalid are left out and listed in the summary.
"""

from __future__ import annotations

import dataclasses
import json
import logging
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from trajbooster.core import progress
from trajbooster.core.config import ExportConfig
from trajbooster.core.errors import EpisodeError
from trajbooster.core.exporter import write_lerobot_dataset
from trajbooster.core.seeding import derive_seed
from trajbooster.core.types import SourceEpisode, TargetEpisode
from trajbooster.core.video import ArrayVideo
from trajbooster_g1.demos.render import render_episode
from trajbooster_g1.demos.scene import HEAD_CAMERA, Box, DemoScene, SceneObject, build_scene_model
from trajbooster_g1.demos.tasks import VARIANTS, DemoScript, TaskVariant, make_script
from trajbooster_g1.demos.trajectory import sample

log = logging.getLogger(__name__)
DEFAULT_DATASET = Path(__file__).parent / "data" / "g1_sim_demos"
"""The committed default dataset (``trajbooster g1-make-demos`` with its defaults)."""
SCENES_FILE = "meta/g1_demo_scenes.json"
"""Sidecar with the generation settings and every exported episode's scene."""
FPS = 30.0
"""Frame rate of the demonstrations (Hz), as the Unitree G1 LeRobot datasets."""


def script_episode(script: DemoScript, episode_id: str, fps: float = FPS) -> SourceEpisode:
    """The scripted episode as a mapped SourceEpisode (``"target_workspace"`` frame, ``(T, 2, .)`` arrays)."""
    t = np.arange(int(round(script.duration * fps)) + 1) / fps
    pos, quat, clo = zip(*(sample(script.keys[h], t) for h in range(2)), strict=True)
    return SourceEpisode(
        episode_id=episode_id, task_id=script.variant.task_id, timestamps=t, ee_pos=np.stack(pos, 1),
        ee_quat=np.stack(quat, 1), closure=np.clip(np.stack(clo, 1), 0.0, 1.0), instruction=script.variant.instruction,
        frame="target_workspace", fps=fps, end_effector="dexterous", subtasks=script.subtask_frames(fps),
        clipped=np.zeros(t.size, bool), meta={"source": "trajbooster_g1.demos", "task_variant": script.variant.key})


def draw_scripts(episodes_per_task: int, seed: int, variants: Sequence[TaskVariant] = VARIANTS,
                 time_scale: float = 1.0) -> list[tuple[str, int, DemoScript]]:
    """``(episode_id, seed, script)`` for every variant; the seed depends only on ``seed``, variant and index."""
    out = []
    for v in variants:
        for i in range(episodes_per_task):
            s = derive_seed(seed, v.key, i)
            out.append((f"{v.key}_{i:03d}", s, make_script(v, np.random.default_rng(s), time_scale)))
    return out


def default_components(num_envs: int = 16) -> tuple[Any, Any]:
    """``(retarget model, ee mapper)``: ``g1_hierarchical`` (planner manager) and ``dex3`` from the registry."""
    from trajbooster.core.plugins import get_registry

    reg = get_registry()
    model = reg.create("retarget", {"type": "g1_hierarchical", "num_envs": num_envs, "manager": {"type": "planner"}})
    return model, reg.create("ee_mapper", {"type": "dex3"})


def retarget_scripts(items: Sequence[tuple[str, int, DemoScript]], model: Any, hands: Any) -> list[TargetEpisode]:
    """Retarget scripted episodes through the core interfaces (batches of ``model.batch_size``)."""
    out: list[TargetEpisode] = []
    step = max(1, int(model.batch_size))
    with progress.task("retargeting", total=len(items)) as bar:
        for s in range(0, len(items), step):
            chunk = items[s:s + step]
            eps = [script_episode(sc, eid) for eid, _, sc in chunk]
            out.extend(model.retarget(eps, [hands.map(e.closure) for e in eps], [sd for _, sd, _ in chunk]))
            bar.advance(len(chunk))
    return out


def with_head_video(ep: TargetEpisode, scene: DemoScene, image_size: int) -> TargetEpisode:
    """``ep`` with its head camera rendered at ``image_size`` x ``image_size`` as camera ``"head"``."""
    frames = render_episode(ep, image_size, image_size, scene, camera=HEAD_CAMERA,
                            model=build_scene_model(scene, (image_size, image_size)))
    return dataclasses.replace(ep, cameras={"head": ArrayVideo(frames, f"{ep.episode_id}/head")})


def scene_to_dict(scene: DemoScene) -> dict[str, Any]:
    """JSON form of a scene."""
    return dataclasses.asdict(scene)


def scene_from_dict(d: dict[str, Any]) -> DemoScene:
    """Inverse of :func:`scene_to_dict`."""
    return DemoScene(tuple(Box(tuple(b["center"]), tuple(b["half"]), tuple(b["rgba"])) for b in d["supports"]),
                     SceneObject(d["obj"]["kind"], tuple(d["obj"]["half"]), tuple(d["obj"]["start"]),
                                 tuple(d["obj"]["rgba"])))


def load_scenes(root: Path) -> dict[str, DemoScene]:
    """``{episode_id: scene}`` of a dataset written by :func:`make_demos`."""
    d = json.loads((Path(root) / SCENES_FILE).read_text())
    return {eid: scene_from_dict(s) for eid, s in d["scenes"].items()}


def make_demos(out: Path, episodes_per_task: int = 3, seed: int = 0, image_size: int = 128, time_scale: float = 1.0,
               variants: Sequence[TaskVariant] = VARIANTS, num_envs: int = 16,
               min_valid_fraction: float = 1.0) -> dict[str, Any]:
    """Generate, retarget, render and export G1 demonstrations into a new LeRobot v3 dataset at ``out``.

    Args:
        out: Dataset folder (replaced if it exists).
        episodes_per_task: Episodes per task variant.
        seed: Base seed; the same seed gives the same dataset.
        image_size: Head camera frame size (square, px, even).
        time_scale: Multiplies the scripted segment durations.
        variants: Task variants to generate.
        num_envs: Parallel retargeting environments.
        min_valid_fraction: Episodes with a smaller fraction of valid frames are left out (1 = only episodes
            the retarget model fully accepts).

    Returns:
        A summary: counts per task, frames, dropped episodes with reasons, timings (s), tracking errors.
    """
    if image_size < 16 or image_size % 2:
        raise ValueError(f"image_size must be an even number >= 16, got {image_size}")
    timings: dict[str, float] = {}
    t0 = time.perf_counter()
    items = draw_scripts(episodes_per_task, seed, variants, time_scale)
    model, hands = default_components(num_envs)
    targets = retarget_scripts(items, model, hands)
    timings["retarget_s"] = time.perf_counter() - t0
    def accepted(ep: TargetEpisode) -> bool:
        return ep.ok if min_valid_fraction >= 1.0 else float(np.mean(ep.valid)) >= min_valid_fraction

    dropped = {ep.episode_id: ep.reason or "invalid frames" for ep in targets if not accepted(ep)}
    for eid, why in dropped.items():
        log.warning("episode %s left out: %s", eid, why)
    kept = [(ep, sc) for ep, (_, _, sc) in zip(targets, items, strict=True) if accepted(ep)]
    if not kept:
        first = next(iter(dropped.items()))
        raise EpisodeError(f"all {len(targets)} episodes were left out (first: {first[0]}: {first[1]}); "
                           f"try a larger time_scale or a lower min_valid_fraction", file=str(out))
    t1 = time.perf_counter()
    rendered = []
    with progress.task("rendering head camera", total=len(kept)) as bar:
        for ep, sc in kept:
            rendered.append(with_head_video(ep, sc.scene, image_size))
            bar.advance(1)
    frames = sum(ep.num_frames for ep in rendered)
    timings["render_s"] = time.perf_counter() - t1
    t2 = time.perf_counter()
    cfg = ExportConfig(repo_id="trajbooster/g1_sim_demos", cameras={"head": "ego_view"},
                       image_size=(image_size, image_size), robot_type="unitree_g1")
    with progress.task("exporting", total=None):
        write_lerobot_dataset(rendered, Path(out), cfg)
    timings["export_s"] = time.perf_counter() - t2
    timings["total_s"] = time.perf_counter() - t0
    tasks: dict[str, int] = {}
    for ep in rendered:
        tasks[ep.instruction] = tasks.get(ep.instruction, 0) + 1
    summary = {
        "episodes": len(rendered), "frames": frames, "tasks": tasks, "dropped": dropped, "seed": seed,
        "episodes_per_task": episodes_per_task, "image_size": image_size, "time_scale": time_scale,
        "render_ms_per_frame": 1000.0 * timings["render_s"] / max(frames, 1), "timings": timings,
        "pos_err_mean_cm": float(np.mean([ep.pos_err.mean() for ep in rendered]) * 100) if rendered else 0.0,
        "pos_err_max_cm": float(max(ep.pos_err.max() for ep in rendered) * 100) if rendered else 0.0,
    }
    scenes = {ep.episode_id: scene_to_dict(sc.scene) for ep, sc in kept}
    settings = {k: summary[k] for k in ("seed", "episodes_per_task", "image_size", "time_scale")}
    (Path(out) / SCENES_FILE).write_text(json.dumps({"settings": settings, "scenes": scenes}, indent=1))
    return summary
