"""The report's retargeting sections: episode counts, tracking, the workspace fit, the figures of one
episode, and the source video beside the retargeted robot."""

from __future__ import annotations

import logging
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from trajbooster.core import plots
from trajbooster.core.episode_io import load_target_episode
from trajbooster.core.errors import EpisodeError
from trajbooster.core.report import labels
from trajbooster.core.report.media import label, side_by_side, write_poster
from trajbooster.core.report.page import Details, Figure, Note, Section, Table, Video
from trajbooster.core.retarget_runner import Components
from trajbooster.core.run_dir import OK, RunPaths
from trajbooster.core.video import VideoError, write_mp4

log = logging.getLogger(__name__)
RENDER_HW = (240, 320)
"""Height and width (px) the retargeted robot is rendered at (then scaled to the source video's height)."""


def episodes_section(summary: dict[str, Any]) -> Section:
    """Episode counts, the episodes that are not OK with their reasons, and the run's hints."""
    blocks: list = [Table(labels.rows(summary["episodes"]))]
    for hint in summary.get("hints", []):
        blocks.append(Note(hint, "warn"))
    if summary["problems"]:
        blocks.append(Table([[str(r[k]) for k in ("episode_id", "status", "stage", "reason")]
                             for r in summary["problems"]], ["Episode", "Status", "Stage", "Reason"]))
    return Section("Episodes", blocks)


def tracking_section(summary: dict[str, Any], records: list[dict], out: Path) -> Section:
    """Mean tracking errors and throughput, and the per-episode error bars."""
    blocks: list = ["How closely the simulated robot's wrists followed the mapped source wrists (means over the "
                    "retargeted episodes), and how fast the simulation ran.",
                    Table(labels.rows({**summary["tracking"], **summary["throughput"]}))]
    if any(r.get("pos_err_mean_cm") is not None for r in records):
        blocks.append(Figure(plots.tracking_errors(records, out / "tracking_errors.png"), "Tracking error per episode",
                             "Mean distance (top, cm) and rotation angle (bottom, deg) between each episode's wrist "
                             "targets and the wrists the robot reached. Blue: valid episodes; red: invalid ones "
                             "(a frame off target or a fall). Look for bars far above the rest."))
    return Section("Wrist tracking and speed", blocks)


def workspace_section(summary: dict[str, Any], comps: Components, ids: Sequence[str], out: Path,
                      max_episodes: int = 200) -> Section | None:
    """The fitted statistics of the workspace mapping and the before/after heat maps; None when neither exists."""
    blocks: list = []
    fit = summary.get("workspace_fit") or {}
    for dom in ("source", "target"):
        if isinstance(fit.get(dom), dict):
            blocks.append(Details(f"Fitted {dom} hand statistics", [Table(labels.rows(fit[dom]))]))
    before, after = [], []
    for eid in ids[:max_episodes]:
        try:
            ep = comps.source.load(eid)
            mapped = comps.mapper.map(ep)
        except EpisodeError:
            continue
        before.append(ep.ee_pos)
        after.append(mapped.ee_pos)
    if before:
        fig = plots.zx_heatmaps({"source": np.concatenate(before), "mapped": np.concatenate(after)},
                                out / "workspace_heatmaps.png", "hand positions before and after workspace mapping")
        blocks.insert(0, Figure(fig, "Where the hands are, before and after workspace mapping",
                                "Density of wrist positions seen from the side (x forward, z up, metres): top row "
                                "the source robot's, bottom row after mapping into the target robot's reach. "
                                "Brighter is more frequent (colour bar: density per square metre, one scale per "
                                "row). The mapped cloud should sit where the target robot's hands can go."))
    return Section("Workspace mapping", blocks) if blocks else None


def episode_sections(comps: Components, paths: RunPaths, records: list[dict], out: Path) -> list[Section]:
    """For the best-tracked valid episode: the side-by-side video and its wrist and base-command figures."""
    good = [r for r in records if r["status"] == OK and paths.episode_file(r["episode_id"]).is_file()]
    if not good:
        return []
    best = min(good, key=lambda r: r.get("pos_err_mean_cm") or 0.0)["episode_id"]
    ep = load_target_episode(paths.episode_file(best))
    blocks: list = [f"The best-tracked valid episode, {best}: \u201c{ep.instruction}\u201d."]
    video = episode_video(comps, paths, best, out)
    if video is not None:
        blocks.append(video)
    blocks.append(Figure(plots.wrist_tracks(ep, out / f"{best}_wrists.png"), "Wrist targets and achieved positions",
                         "Each wrist's target (dashed black) and the position the robot reached (blue) over time, "
                         "per axis (x forward, y left, z up; metres, in the target robot's workspace frame). The "
                         "closer the two lines, the better the tracking."))
    base = plots.base_commands(ep, out / f"{best}_base_commands.png")
    if base:
        blocks.append(Figure(base, "Commanded base motion",
                             "The base commands of the episode's actions over time: forward, sideways and turning "
                             "velocity and the pelvis height the lower body was asked for. Flat lines mean the "
                             "robot stood still."))
    return [Section("One retargeted episode", blocks)]


def episode_video(comps: Components, paths: RunPaths, eid: str, out: Path, camera: str = "head") -> Video | None:
    """Source camera and the rendered robot side by side, labelled, with a poster; None if it cannot render."""
    if "render" not in comps.retarget.capabilities:
        return None
    try:
        src = comps.source.load(eid)
        ep = load_target_episode(paths.episode_file(eid))
        robot = comps.retarget.render(ep, *RENDER_HW)
        left = src.cameras[camera].read() if camera in src.cameras else None
    except (EpisodeError, VideoError, KeyError) as exc:
        log.warning("report video skipped: %s", exc)
        return None
    robot_label = "Retargeted robot (simulation replay)"
    if left is None:
        frames = label(robot[:, : robot.shape[1] // 2 * 2, : robot.shape[2] // 2 * 2], robot_label)  # even for H.264
        caption = "The retargeted robot replayed in simulation (the source has no camera to show beside it)."
    else:
        idx = np.clip(np.round(ep.timestamps * ep.fps).astype(int), 0, len(left) - 1)
        frames = side_by_side(left[idx], robot, f"Source: {camera} camera", robot_label)
        caption = (f"Left: the source robot's {camera} camera, as recorded. Right: the target robot replaying the "
                   "retargeted episode in simulation, frame for frame (a table and object in the replay are placed "
                   "by the retarget model where the hands close: a guess, not recorded geometry). Hands that move "
                   "together and reach the same places mean the motion carried over.")
    path = write_mp4(out / f"{eid}_source_vs_retargeted.mp4", frames, ep.fps)
    poster = write_poster(frames, out / f"{eid}_source_vs_retargeted_poster.png")
    return Video(path, poster, "Source video beside the retargeted robot", caption)
