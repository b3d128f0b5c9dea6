"""Command-line tools: ``agibot-make-sample`` and ``agibot-inspect`` (added through ``trajbooster_cli``)."""

from __future__ import annotations

import json
from pathlib import Path

import click


@click.command("agibot-make-sample")
@click.argument("out", type=click.Path(file_okay=False, path_type=Path))
@click.option("--seed", default=0, show_default=True, help="generator seed (the bundled sample uses 0)")
@click.option("--task", "tasks", multiple=True, help="generate only this task id (repeatable)")
@click.option("--no-video", is_flag=True, help="skip rendering the head-camera videos")
def make_sample_command(out: Path, seed: int, tasks: tuple[str, ...], no_video: bool) -> None:
    """Write the Agibot-World-layout sample dataset (MuJoCo-rendered head videos) to OUT."""
    from trajbooster_agibot.sample.generate import generate

    generate(out, seed=seed, task_ids=list(tasks) or None, render=not no_video)
    click.echo(f"wrote sample dataset to {out}")


def _mapper_for(stats: Path | None, source, console):
    from trajbooster_agibot.config import AgibotMapperConfig
    from trajbooster_agibot.mapper import STATS_FORMAT, AgibotToTarget
    from trajbooster_agibot.stats import HandStats

    data = json.loads(stats.read_text()) if stats is not None else None
    if data is not None and data.get("format") == STATS_FORMAT and data.get("source") and data.get("target"):
        return AgibotToTarget(AgibotMapperConfig(stats=stats))
    if data is not None:
        mapper = AgibotToTarget(AgibotMapperConfig(target_stats=stats))
        mapper.fit(source.episodes(on_error=lambda e: None))
        return mapper
    console.print("[yellow]no --stats given: x is normalised against the source's own statistics "
                  "(unchanged); y is scaled and z clipped[/yellow]")
    mapper = AgibotToTarget(AgibotMapperConfig())
    from trajbooster_agibot.stats import source_stats

    mapper.source = source_stats(source.episodes(on_error=lambda e: None), mapper.config.fit_max_episodes)
    prov = dict(mapper.source.provenance, kind="source_as_target", note="no target statistics were given")
    mapper.target = HandStats(mapper.source.mean, mapper.source.std, mapper.source.frames,
                              mapper.source.episodes, prov)
    return mapper


@click.command("agibot-inspect")
@click.argument("root", required=False, type=click.Path(exists=True, file_okay=False, path_type=Path))
@click.option("--stats", type=click.Path(exists=True, dir_okay=False, path_type=Path),
              help="fitted statistics JSON, or target-only statistics (the source is then fitted on ROOT)")
@click.option("--out", type=click.Path(file_okay=False, path_type=Path), default=Path("agibot_inspect"),
              show_default=True, help="folder for the heat maps and the statistics used")
@click.option("--flange-to-ee", nargs=3, type=float, default=None,
              help="EE origin in the flange frame, m (default: the reader's, the grasp centre 0.143 m along z)")
@click.option("--camera", "cameras", multiple=True, default=("head",), show_default=True,
              help="camera to look for (repeatable): head, hand_left, hand_right, head_center_fisheye, ...")
@click.option("--decode-videos", is_flag=True, help="decode every head video to find corrupt ones (slower)")
def inspect_command(root: Path | None, stats: Path | None, out: Path,
                    flange_to_ee: tuple[float, float, float] | None, cameras: tuple[str, ...],
                    decode_videos: bool) -> None:
    """Per-task counts and durations of an Agibot-World ROOT (default: the bundled sample), and the
    Fig. 2 heat maps of hand positions in the Z-X plane before and after workspace mapping."""
    import numpy as np  # here, not at the top: `trajbooster --help` loads this module
    from rich.console import Console
    from rich.table import Table

    from trajbooster_agibot.config import AgibotSourceConfig
    from trajbooster_agibot.inspection import summarize, workspace_heatmap
    from trajbooster_agibot.source import AgibotSource

    console = Console()
    extra = {} if flange_to_ee is None else {"flange_to_ee_pos": flange_to_ee}
    try:
        config = AgibotSourceConfig(root=root, cameras=list(cameras),
                                    check_video="decode" if decode_videos else "probe", **extra)
    except ValueError as exc:
        raise click.BadParameter(str(exc)) from None
    source = AgibotSource(config)
    errors = []
    episodes = list(source.episodes(on_error=errors.append))
    task_of = {eid: eid.partition("-")[0] for eid in source.episode_ids()}
    table = Table(title=f"Agibot-World episodes in {source.root}")
    for col in ("task", "name", "gripper", "hand", "bad", "frames", "total [s]", "mean [s]", "min-max [s]"):
        table.add_column(col, justify="left" if col in ("task", "name") else "right")
    for s in summarize(episodes, errors, task_of):
        d = np.asarray(s.durations) if s.durations else np.zeros(1)
        table.add_row(s.task_id, s.name, str(s.gripper), str(s.dexterous), str(s.errors), str(s.frames),
                      f"{d.sum():.1f}", f"{d.mean():.2f}", f"{d.min():.2f}-{d.max():.2f}")
    console.print(table)
    reading = Table(title="How each task was read (episodes per entry)")
    for col in ("task", "closure from / gripper calibration", "cameras (file used)", "warnings"):
        reading.add_column(col, overflow="fold")
    for s in summarize(episodes, errors, task_of):
        reading.add_row(s.task_id, ", ".join(f"{k}: {v}" for k, v in s.closure.items()) or "-",
                        ", ".join(f"{k}: {v}" for k, v in s.cameras.items()) or "-", str(s.warnings))
    console.print(reading)
    for problem in source.files.archive_problems:
        console.print(f"[yellow]archive not read:[/yellow] {problem}", soft_wrap=True)
    notes = [(ep.episode_id, w) for ep in episodes for w in ep.meta.get("warnings", ())]
    if notes:
        warn = Table(title="Reader warnings (accepted, with doubt)")
        warn.add_column("episode")
        warn.add_column("warning", overflow="fold")
        for eid, w in notes:
            warn.add_row(eid, w)
        console.print(warn)
    if errors:
        bad = Table(title="Skipped episodes")
        for col in ("episode", "file", "field", "problem"):
            bad.add_column(col, overflow="fold")  # paths and reasons are never cut
        for e in errors:
            bad.add_row(str(e.episode), str(e.file), str(e.field), e.message)
        console.print(bad)
    if not episodes:
        raise click.ClickException("no readable episodes")
    mapper = _mapper_for(stats, source, console)
    mapped = [mapper.map(ep) for ep in episodes]
    before = np.concatenate([ep.ee_pos for ep in episodes])
    after = np.concatenate([ep.ee_pos for ep in mapped])
    clipped = int(sum(int(ep.clipped.sum()) for ep in mapped))
    c = mapper.config
    p1 = workspace_heatmap(before, out / "workspace_before.png", "Agibot hand positions (agibot_base)",
                           z_bounds=(c.z_min, c.z_max))
    p2 = workspace_heatmap(after, out / "workspace_after.png", "after workspace mapping (target_workspace)",
                           z_bounds=(c.z_min, c.z_max))
    p3 = mapper.save(out / "workspace_stats.json")
    console.print(f"{len(episodes)} episodes read, {len(errors)} skipped; {clipped} of {after.shape[0]} frames "
                  f"clipped in z")
    console.print(f"wrote {p1}, {p2} and {p3}")
