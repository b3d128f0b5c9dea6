"""The run report: ``<run>/report/index.html`` (and ``report.md``) with figures and a side-by-side video.

Figures: hand-position heat maps before and after workspace mapping, per-episode tracking error,
target vs achieved wrist tracks and commanded base motion of one episode, policy loss curves, and an
mp4 of a retargeted episode beside its source head video (when the retarget model can render).
"""

from __future__ import annotations

import html
import logging
import shutil
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from trajbooster.core import plots
from trajbooster.core.episode_io import load_target_episode
from trajbooster.core.errors import EpisodeError
from trajbooster.core.retarget_runner import Components
from trajbooster.core.run_dir import OK, EpisodeRecords, RunPaths
from trajbooster.core.video import VideoError, write_mp4

log = logging.getLogger(__name__)


def _heatmaps(comps: Components, ids: Sequence[str], out: Path, max_episodes: int = 200) -> Path | None:
    before, after = [], []
    for eid in ids[:max_episodes]:
        try:
            ep = comps.source.load(eid)
            mapped = comps.mapper.map(ep)
        except EpisodeError:
            continue
        before.append(ep.ee_pos)
        after.append(mapped.ee_pos)
    if not before:
        return None
    return plots.zx_heatmaps({"source": np.concatenate(before), "mapped": np.concatenate(after)},
                             out / "workspace_heatmaps.png", "hand positions before and after workspace mapping")


def _video(comps: Components, paths: RunPaths, eid: str, out: Path, camera: str = "head") -> Path | None:
    if "render" not in comps.retarget.capabilities:
        return None
    try:
        src = comps.source.load(eid)
        ep = load_target_episode(paths.episode_file(eid))
        robot = comps.retarget.render(ep, 240, 320)
        left = src.cameras[camera].read() if camera in src.cameras else None
    except (EpisodeError, VideoError, KeyError) as exc:
        log.warning("report video skipped: %s", exc)
        return None
    if left is None:
        frames = robot
    else:
        idx = np.clip(np.round(ep.timestamps * ep.fps).astype(int), 0, len(left) - 1)
        frames = plots.side_by_side(left[idx], robot)
    return write_mp4(out / f"{eid}_source_vs_retargeted.mp4", frames, ep.fps)


def write_report(paths: RunPaths, comps: Components, ids: Sequence[str], summary: dict[str, Any]) -> Path:
    """Write the report folder and return the path of ``index.html``."""
    out = paths.root / "report"
    out.mkdir(parents=True, exist_ok=True)
    latest = EpisodeRecords(paths.records).outcome()
    records = [latest[i] for i in ids if i in latest]
    figures: list[tuple[str, Path]] = []
    hm = _heatmaps(comps, ids, out)
    if hm:
        figures.append(("Workspace mapping (Z-X plane)", hm))
    if any(r.get("pos_err_mean_cm") is not None for r in records):
        figures.append(("Per-episode tracking error", plots.tracking_errors(records, out / "tracking_errors.png")))
    good = [r for r in records if r["status"] == OK and paths.episode_file(r["episode_id"]).is_file()]
    video = None
    if good:
        best = min(good, key=lambda r: r.get("pos_err_mean_cm") or 0.0)["episode_id"]
        ep = load_target_episode(paths.episode_file(best))
        figures.append((f"Wrist targets vs achieved ({best})", plots.wrist_tracks(ep, out / f"{best}_wrists.png")))
        base = plots.base_commands(ep, out / f"{best}_base_commands.png")
        if base:
            figures.append((f"Commanded height and base velocity ({best})", base))
        video = _video(comps, paths, best, out)
    closed = _closed_loop_video(summary, out)
    for stage, metrics in summary.get("policy", {}).items():
        for name, p in dict(metrics.get("artifacts", {})).items():
            if str(p).endswith(".png") and Path(p).is_file():
                dst = out / f"policy_{stage}_{Path(p).name}"
                shutil.copyfile(p, dst)
                figures.append((f"Policy {stage}: {name}", dst))
    _write_html(out / "index.html", summary, figures, video, closed)
    _write_md(out / "report.md", summary, figures, video, closed)
    return out / "index.html"


def _closed_loop_video(summary: dict[str, Any], out: Path) -> Path | None:
    """Copy the first closed-loop video grid into the report folder."""
    videos = (summary.get("policy", {}).get("closed_loop") or {}).get("videos") or {}
    for path in videos.values():
        if Path(path).is_file():
            dst = out / f"closed_loop_{Path(path).name}"
            shutil.copyfile(path, dst)
            return dst
    return None


def _closed_loop_rows(summary: dict[str, Any]) -> list[list[str]]:
    """Header and rows of the closed-loop results (:func:`~trajbooster.core.closed_loop.table_rows`); empty when
    there are none."""
    from trajbooster.core.closed_loop import table_rows

    cl = summary.get("policy", {}).get("closed_loop")
    return table_rows(cl) if cl else []


CLOSED_LOOP_NOTE = ("Success judged from the physics state (object lifted at least 5 cm, then resting upright on the "
                    "goal disc, robot upright), on layouts never used for training; brackets: 95 % interval. Columns: "
                    "support height buckets (m).")


def _table(rows: dict[str, Any]) -> str:
    body = "".join(f"<tr><th>{html.escape(str(k))}</th><td>{html.escape(_fmt(v))}</td></tr>" for k, v in rows.items())
    return f"<table>{body}</table>"


def _fmt(v: Any) -> str:
    if isinstance(v, list):
        return "[" + ", ".join(_fmt(x) for x in v) + "]"
    return f"{v:.4g}" if isinstance(v, float) else str(v)


def _fit_rows(summary: dict[str, Any]) -> dict[str, Any]:
    """The fitted workspace statistics as flat ``domain.key -> value`` rows, flags last."""
    fit = summary.get("workspace_fit") or {}
    rows = {f"{dom}.{k}": v for dom, sec in fit.items() if isinstance(sec, dict) for k, v in sec.items()}
    rows.update({f"flag {i + 1}": f for i, f in enumerate(fit.get("flags", []))})
    return rows


def _write_html(path: Path, summary: dict[str, Any], figures: list[tuple[str, Path]], video: Path | None,
                closed: Path | None = None) -> None:
    parts = [f"<html><head><meta charset='utf-8'><title>TrajBooster run {html.escape(summary['name'])}</title>",
             "<style>body{font-family:sans-serif;max-width:1100px;margin:auto}img,video{max-width:100%}"
             "table{border-collapse:collapse}td,th{border:1px solid #ccc;padding:2px 8px;text-align:left}</style>",
             f"</head><body><h1>TrajBooster run: {html.escape(summary['name'])}</h1>",
             "<h2>Episodes</h2>", _table(summary["episodes"]),
             "<h2>Tracking and throughput</h2>", _table({**summary["tracking"], **summary["throughput"]})]
    if _fit_rows(summary):
        parts += ["<h2>Fitted workspace statistics</h2>", _table(_fit_rows(summary))]
    if summary["problems"]:
        parts.append("<h2>Episodes not OK</h2><table><tr><th>episode</th><th>status</th><th>stage</th><th>reason</th></tr>")
        for r in summary["problems"]:
            parts.append("<tr>" + "".join(f"<td>{html.escape(str(r[k]))}</td>"
                                          for k in ("episode_id", "status", "stage", "reason")) + "</tr>")
        parts.append("</table>")
    for stage, metrics in summary.get("policy", {}).items():
        if stage == "closed_loop":
            continue
        parts += [f"<h2>Policy: {html.escape(stage)}</h2>",
                  _table({k: v for k, v in metrics.items() if isinstance(v, int | float | str)})]
    rows = _closed_loop_rows(summary)
    if rows:
        parts += ["<h2>Closed-loop success of the policy in the physics task suite</h2>",
                  f"<p>{html.escape(CLOSED_LOOP_NOTE)}</p><table>",
                  "<tr>" + "".join(f"<th>{html.escape(c)}</th>" for c in rows[0]) + "</tr>"]
        parts += ["<tr>" + "".join(f"<td>{html.escape(c)}</td>" for c in r) + "</tr>" for r in rows[1:]]
        parts.append("</table>")
    if closed:
        parts.append("<h3>The policy acting (head camera, first episodes of each task)</h3>"
                     f"<video controls loop muted src='{closed.name}'></video>")
    if video:
        parts.append(f"<h2>Source head camera beside the retargeted G1</h2><video controls loop src='{video.name}'></video>")
    for title, fig in figures:
        parts.append(f"<h2>{html.escape(title)}</h2><img src='{fig.name}'>")
    parts.append("</body></html>")
    path.write_text("\n".join(parts))


def _write_md(path: Path, summary: dict[str, Any], figures: list[tuple[str, Path]], video: Path | None,
              closed: Path | None = None) -> None:
    lines = [f"# TrajBooster run: {summary['name']}", "", "## Episodes", ""]
    lines += [f"- {k}: {_fmt(v)}" for k, v in summary["episodes"].items()]
    lines += ["", "## Tracking and throughput", ""]
    lines += [f"- {k}: {_fmt(v)}" for k, v in {**summary["tracking"], **summary["throughput"]}.items()]
    if _fit_rows(summary):
        lines += ["", "## Fitted workspace statistics", ""] + [f"- {k}: {_fmt(v)}" for k, v in _fit_rows(summary).items()]
    if summary["problems"]:
        lines += ["", "## Episodes not OK", "", "| episode | status | stage | reason |", "|---|---|---|---|"]
        lines += [f"| {r['episode_id']} | {r['status']} | {r['stage']} | {r['reason']} |" for r in summary["problems"]]
    rows = _closed_loop_rows(summary)
    if rows:
        lines += ["", "## Closed-loop success of the policy in the physics task suite", "", CLOSED_LOOP_NOTE, "",
                  "| " + " | ".join(rows[0]) + " |", "|" + "---|" * len(rows[0])]
        lines += ["| " + " | ".join(r) + " |" for r in rows[1:]]
    if closed:
        lines += ["", f"Policy video: [{closed.name}]({closed.name})"]
    if video:
        lines += ["", f"Video: [{video.name}]({video.name})"]
    for title, fig in figures:
        lines += ["", f"## {title}", "", f"![{title}]({fig.name})"]
    path.write_text("\n".join(lines) + "\n")
