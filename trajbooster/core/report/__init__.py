"""The run report: ``<run>/report/index.html`` (and the same content as ``report.md``).

One page a reader takes in within a minute: the key numbers at the top, then sections in words with units,
figures with colour bars, legends and captions that say how to read them, the source video beside the
retargeted robot (labelled halves, a poster frame), the policy's training, its offline error against simple
predictors with what that means, and its closed-loop success. No script and no external assets: it opens
from disk without network. ``benchmarks/report_browser.py`` checks it in a real headless browser.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

from trajbooster.core.report import labels
from trajbooster.core.report.page import Section, to_html, to_markdown
from trajbooster.core.report.policy_sections import closed_loop_section, evaluation_section, training_sections
from trajbooster.core.report.retarget_sections import (
    episode_sections,
    episodes_section,
    tracking_section,
    workspace_section,
)
from trajbooster.core.retarget_runner import Components
from trajbooster.core.run_dir import EpisodeRecords, RunPaths


def write_report(paths: RunPaths, comps: Components, ids: Sequence[str], summary: dict[str, Any]) -> Path:
    """Write the report folder and return the path of ``index.html``."""
    out = paths.root / "report"
    out.mkdir(parents=True, exist_ok=True)
    latest = EpisodeRecords(paths.records).outcome()
    records = [latest[i] for i in ids if i in latest]
    policy = summary.get("policy", {})
    sections: list[Section | None] = [episodes_section(summary), tracking_section(summary, records, out),
                                      *episode_sections(comps, paths, records, out),
                                      workspace_section(summary, comps, ids, out), *training_sections(policy, out)]
    if policy.get("evaluation"):
        sections.append(evaluation_section(policy["evaluation"], out))
    if policy.get("closed_loop"):
        sections.append(closed_loop_section(policy["closed_loop"], out))
    kept = [s for s in sections if s is not None]
    title = f"TrajBooster run: {summary['name']}"
    subtitle = "Source trajectories retargeted onto the target robot in simulation, exported, and a policy trained on them."
    (out / "index.html").write_text(to_html(title, subtitle, glance(summary), kept))
    (out / "report.md").write_text(to_markdown(title, subtitle, glance(summary), kept))
    return out / "index.html"


def glance(summary: dict[str, Any]) -> list[tuple[str, str]]:
    """The headline tiles: ``(value, what it is)``."""
    ep, tr = summary["episodes"], summary["tracking"]
    tiles = [(f"{ep['ok']} of {ep['selected']}", "episodes retargeted and valid"),
             (f"{ep['exported']}", "episodes in the exported dataset")]
    if tr.get("pos_err_mean_cm") is not None:
        tiles.append((labels.fmt(tr["pos_err_mean_cm"], "cm"), "mean wrist position error"))
    ev = summary.get("policy", {}).get("evaluation") or {}
    if ev.get("mse") is not None:
        best = min((ev[k] for k in ("mean_baseline_mse", "copy_state_mse", "repeat_previous_mse",
                                    "nearest_neighbour_mse") if ev.get(k) is not None), default=None)
        tiles.append((f"{ev['mse']:.3g}" + (f" vs {best:.3g}" if best is not None else ""),
                      "policy action MSE" + (" vs the best simple predictor (lower is better)" if best is not None
                                             else " (lower is better)")))
    cl = summary.get("policy", {}).get("closed_loop") or {}
    for actor, per_task in (cl.get("actors") or {}).items():
        n = sum(c["all"]["n"] for c in per_task.values())
        ok = sum(round(c["all"]["success_rate"] * c["all"]["n"]) for c in per_task.values())
        tiles.append((f"{ok} of {n}", f"closed-loop episodes succeeded ({labels.spell(actor).lower()})"))
    return tiles
