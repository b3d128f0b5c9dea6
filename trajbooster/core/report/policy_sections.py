"""The report's policy sections: each training stage, the offline evaluation against simple predictors (with
a short "what these numbers mean"), and the closed-loop success in the physics task suite."""

from __future__ import annotations

import shutil
from pathlib import Path
from typing import Any

from trajbooster.core.report import labels
from trajbooster.core.report.media import poster_from_file
from trajbooster.core.report.page import Details, Figure, Note, Section, Table, Video

STAGES = {"ppt": "Training: post-pre-training (PPT) on the retargeted dataset",
          "post_train": "Training: post-training on target-robot demonstrations"}
STAGE_SHORT = {"ppt": "post-pre-training", "post_train": "post-training"}
TRAIN_HEADLINE = ["steps", "final_loss", "training_frames", "seconds", "samples_per_s"]
LOSS_CAPTION = ("Flow-matching loss of the policy per logged step (blue, log scale, left axis) and the learning rate "
                "(orange, right axis). A curve that falls and then flattens has converged; one still falling at the "
                "last step would gain from more steps. The loss is relative to this data set: compare its shape, "
                "not its level, across stages.")
# evaluation key -> (legend words, sentence words) of each simple predictor ("bars")
BARS = {"mean_baseline_mse": ("predict the mean action", "predicting the mean training action"),
        "copy_state_mse": ("copy the current joints", "copying the current joints (holding still)"),
        "repeat_previous_mse": ("repeat the previous action", "repeating the previous action"),
        "nearest_neighbour_mse": ("nearest training state", "the chunk after the nearest training state")}
EVAL_HEADLINE = ["dataset", "checkpoint_stage", "num_episodes", "num_steps", "eval_samples", "dtw"]
EVAL_DETAILS = ["scored_action_dims", "constant_action_dims", "bar_episodes"]
CLOSED_LOOP_NOTE = ("Success judged from the physics state (object lifted at least 5 cm, then resting upright on the "
                    "goal disc, robot upright), on layouts never used for training; brackets: 95 % interval; n: "
                    "episodes. Falls: episodes in which the robot fell.")


CLOSED_LOOP_COLUMNS = {"actor": "Policy", "task": "Task", "all": "All heights", "falls": "Falls"}
"""Words for the closed-loop table's columns; the others are support height buckets (m)."""


def training_sections(policy: dict[str, Any], out: Path) -> list[Section]:
    """One section per training stage: the headline numbers, the loss curve, the rest folded away."""
    sections = []
    for stage, metrics in policy.items():
        if stage in ("evaluation", "closed_loop") or not isinstance(metrics, dict):
            continue
        scalars = {k: v for k, v in metrics.items() if isinstance(v, int | float | str)}
        blocks: list = [Table(labels.rows(scalars, TRAIN_HEADLINE))]
        for name, p in dict(metrics.get("artifacts", {})).items():
            if str(p).endswith(".png") and Path(p).is_file():
                dst = out / f"policy_{stage}_{Path(p).name}"
                shutil.copyfile(p, dst)
                title = "Training loss" if name == "loss_png" else labels.words(name.removesuffix("_png"))[0]
                short = STAGE_SHORT.get(stage, labels.spell(stage).lower())
                blocks.append(Figure(dst, f"{title} ({short})", LOSS_CAPTION if name == "loss_png" else ""))
        rest = [k for k in scalars if k not in TRAIN_HEADLINE]
        if rest:
            blocks.append(Details("Run details", [Table(labels.rows(scalars, rest))]))
        sections.append(Section(STAGES.get(stage, f"Training: {labels.words(stage)[0]}"), blocks))
    return sections


def meaning(ev: dict[str, Any]) -> list[str | Note]:
    """Plain-words reading of the policy's MSE against the simple predictors (paragraphs and a verdict)."""
    mse = ev.get("mse")
    if mse is None:
        return []
    n = ev.get("num_episodes")
    out: list[str | Note] = [
        f"MSE is the mean squared error between the action chunks the policy predicts and those recorded, "
        f"on {labels.fmt(n) if n is not None else 'the'} held-out episodes, with every action channel scaled to "
        "[-1, 1]: 0 is perfect, lower is better. On its own the number says little; the simple predictors below "
        "are built from the training episodes and say what a policy that learned nothing would score."]
    bars = {k: ev[k] for k in BARS if ev.get(k) is not None}
    parts = []
    for k, v in bars.items():
        if mse < v:
            parts.append(f"{100 * (1 - mse / v):.0f} % lower than {BARS[k][1]} ({v:.3g})")
        else:
            parts.append(f"{mse / v:.1f} times that of {BARS[k][1]} ({v:.3g})" if v > 0
                         else f"above {BARS[k][1]} (0)")
    if parts:
        out.append(f"The policy's MSE, {mse:.3g} (one sampled chunk per frame), is " + "; ".join(parts) + ".")
    k_mse = ev.get("mse_mean_of_k")
    if k_mse is not None:
        out.append(f"Averaging {labels.fmt(ev.get('eval_samples'))} chunks sampled from different noise gives "
                   f"{k_mse:.3g}: a flow-matching policy draws each chunk at random, and the average of several "
                   "draws is closer to the recorded motion than one draw.")
    if bars:
        best_key = min(bars, key=bars.get)
        beaten = [k for k, v in bars.items() if mse < v]
        if len(beaten) == len(bars):
            out.append(Note("The policy beats every simple predictor: it predicts held-out motion better than "
                            "holding still or looking up the training data."))
        elif "mean_baseline_mse" in beaten:
            out.append(Note(f"The policy beats predicting the mean action but not {BARS[best_key][1]}: it has "
                            "learned the rough shape of the actions, yet a lookup of the training episodes "
                            "predicts these better. Treat its actions with caution (more data or steps).", "warn"))
        else:
            out.append(Note("The policy does not beat even predicting the mean action: it has not learned to "
                            "predict these actions.", "warn"))
    return out


def group_unit(group: str) -> str:
    """Physical unit of an action group's absolute error, from its name."""
    g = group.lower()
    if any(w in g for w in ("arm", "hand", "leg", "waist", "joint")):
        return "rad"
    if "velocity" in g:
        return "m/s or rad/s"
    if "height" in g:
        return "m"
    return "m/s, rad/s, m" if g == "base" else "physical units"


def evaluation_section(ev: dict[str, Any], out: Path) -> Section:
    """The offline evaluation: meaning, bar chart, per-group errors, the rest folded away."""
    from trajbooster.core.report.figures import policy_bars

    blocks: list = [*meaning(ev)]
    values = {"policy (1 sample)": ev.get("mse"),
              f"policy (mean of {labels.fmt(ev.get('eval_samples'))})": ev.get("mse_mean_of_k"),
              **{BARS[k][0]: ev.get(k) for k in BARS}}
    values = {k: v for k, v in values.items() if v is not None}
    if "mse" in ev and len(values) > 1:
        fig = policy_bars(values, out / "policy_mse_bars.png")
        blocks.append(Figure(fig, "Policy error against simple predictors",
                             "Mean squared error of predicted action chunks on the held-out episodes (normalised "
                             "[-1, 1] units; shorter is better). Blue: the trained policy. Grey: predictors that "
                             "need no learning, built from the training episodes. A useful policy has the shortest "
                             "bar."))
    groups = sorted(k.split("/", 1)[1] for k in ev if k.startswith("mse/"))
    if groups:
        rows = [[labels.spell(g), f"{ev[f'mse/{g}']:.3g}",
                 labels.fmt(ev.get(f"mae_physical/{g}"), group_unit(g)) if f"mae_physical/{g}" in ev else "-"]
                for g in groups]
        blocks += ["Per action group: the normalised MSE, and the mean absolute error in the group's own units "
                   "(which a wrong normalisation could not hide).",
                   Table(rows, ["Action group", "MSE (normalised)", "Mean absolute error"])]
    blocks.append(Table(labels.rows(ev, EVAL_HEADLINE)))
    if any(k in ev for k in EVAL_DETAILS):
        blocks.append(Details("Evaluation details", [Table(labels.rows(ev, EVAL_DETAILS))]))
    return Section("Policy evaluation on held-out episodes", blocks)


def closed_loop_section(cl: dict[str, Any], out: Path) -> Section | None:
    """Success per task and height bucket (the table of :func:`~trajbooster.core.closed_loop.table_rows`) and the
    first closed-loop video grid with a poster; None when there are no results."""
    from trajbooster.core.closed_loop import table_rows

    rows = table_rows(cl) if cl.get("actors") else []
    if not rows:
        return None
    header = [CLOSED_LOOP_COLUMNS.get(c, f"{c} m") for c in rows[0]]
    body = [[labels.spell(c) if i < 2 else c for i, c in enumerate(r)] for r in rows[1:]]
    blocks: list = [CLOSED_LOOP_NOTE, Table(body, header)]
    for actor, path in (cl.get("videos") or {}).items():
        if Path(path).is_file():
            dst = out / f"closed_loop_{Path(path).name}"
            shutil.copyfile(path, dst)
            tasks = ", ".join(labels.spell(t).lower() for t in (cl.get("settings") or {}).get("tasks") or [])
            blocks.append(Video(dst, poster_from_file(dst), f"The policy acting ({labels.spell(actor).lower()})",
                                "Each tile is one episode seen from the robot's head camera, the policy's own "
                                f"input; tiles run left to right, then down, task by task ({tasks}). A tile whose "
                                "episode ended holds its last frame."))
            break
    return Section("Closed-loop success in the physics task suite", blocks)
