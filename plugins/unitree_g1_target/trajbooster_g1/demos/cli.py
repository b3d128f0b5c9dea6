"""``trajbooster g1-make-demos``: write simulated G1 demonstrations as a LeRobot v3 dataset."""

from __future__ import annotations

from pathlib import Path

import click


@click.command("g1-make-demos")
@click.argument("out", type=click.Path(file_okay=False, path_type=Path))
@click.option("--episodes-per-task", type=click.IntRange(min=1), default=3, show_default=True,
              help="episodes per task variant (4 variants)")
@click.option("--seed", type=int, default=0, show_default=True, help="base seed (same seed, same dataset)")
@click.option("--image-size", type=click.IntRange(min=16), default=128, show_default=True,
              help="head camera frame size in px (square, even)")
@click.option("--time-scale", type=click.FloatRange(min=0.1, max=3.0), default=1.0, show_default=True,
              help="multiplies the scripted segment durations (1 = about 6.8 s per episode)")
@click.option("--task", "tasks", multiple=True, metavar="KEY",
              help="only these task variants (low_shelf, table_55, table_76, high_shelf); all by default")
@click.option("--min-valid-fraction", type=click.FloatRange(0.0, 1.0), default=1.0, show_default=True,
              help="leave out episodes with fewer valid retargeted frames")
def g1_make_demos(out: Path, episodes_per_task: int, seed: int, image_size: int, time_scale: float,
                  tasks: tuple[str, ...], min_valid_fraction: float) -> None:
    """Script G1 pick-and-place tasks, retarget them (g1_hierarchical, planner), render the head camera, export."""
    from trajbooster.core.cli import progress_display
    from trajbooster.core.errors import EpisodeError
    from trajbooster_g1.demos.generate import make_demos
    from trajbooster_g1.demos.tasks import VARIANTS

    if image_size % 2:
        raise click.UsageError("--image-size must be even (H.264)")
    known = {v.key: v for v in VARIANTS}
    unknown = [t for t in tasks if t not in known]
    if unknown:
        raise click.UsageError(f"unknown --task {unknown}; tasks are {sorted(known)}")
    variants = [known[t] for t in tasks] if tasks else list(VARIANTS)
    with progress_display():   # bars on a terminal, progress lines in a log
        try:
            summary = make_demos(out, episodes_per_task=episodes_per_task, seed=seed, image_size=image_size,
                                 time_scale=time_scale, variants=variants, min_valid_fraction=min_valid_fraction)
        except EpisodeError as exc:
            raise click.ClickException(str(exc)) from None
    size = sum(p.stat().st_size for p in Path(out).rglob("*") if p.is_file())
    t = summary["timings"]
    click.echo(f"wrote {out}: {summary['episodes']} episodes, {summary['frames']} frames, {size / 1e6:.2f} MB")
    for task, n in summary["tasks"].items():
        click.echo(f"  {n} x {task}")
    for eid, why in summary["dropped"].items():
        click.echo(f"  left out {eid}: {why}")
    click.echo(f"tracking error: mean {summary['pos_err_mean_cm']:.2f} cm, max {summary['pos_err_max_cm']:.2f} cm")
    click.echo(f"time: retarget {t['retarget_s']:.1f} s, render {t['render_s']:.1f} s "
               f"({summary['render_ms_per_frame']:.1f} ms/frame at {image_size}x{image_size}), "
               f"export {t['export_s']:.1f} s, total {t['total_s']:.1f} s")
