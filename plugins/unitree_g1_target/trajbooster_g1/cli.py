"""CLI commands of the G1 plugin (added to ``trajbooster`` through the ``trajbooster_cli`` hook)."""

from __future__ import annotations

from pathlib import Path

import click


@click.command("g1-render")
@click.option("--npz", "npz", type=click.Path(exists=True, dir_okay=False, path_type=Path), default=None,
              help="saved joint trajectory (joint_names, positions, fps[, base_pos, base_quat])")
@click.option("--episode", "episode", type=click.Path(exists=True, dir_okay=False, path_type=Path), default=None,
              help="a retargeted episode (a run's retargeted/<episode>.npz)")
@click.option("--demo", is_flag=True, help="render a quick demo motion instead")
@click.option("--out", type=click.Path(dir_okay=False, path_type=Path), required=True, help="output .mp4")
@click.option("--seconds", type=float, default=4.0, show_default=True, help="demo length")
@click.option("--width", type=int, default=640, show_default=True)
@click.option("--height", type=int, default=480, show_default=True)
@click.option("--save-npz", type=click.Path(dir_okay=False, path_type=Path), default=None,
              help="also save the demo's joint trajectory")
def g1_render(npz: Path | None, episode: Path | None, demo: bool, out: Path, seconds: float, width: int,
              height: int, save_npz: Path | None) -> None:
    """Render a simulated Unitree G1 episode to mp4 (set MUJOCO_GL=egl on headless machines)."""
    import numpy as np

    from trajbooster.core.errors import EpisodeError
    from trajbooster.core.video import write_mp4
    from trajbooster_g1 import render

    if sum((npz is not None, episode is not None, demo)) != 1:
        raise click.UsageError("give exactly one of --npz PATH, --episode PATH or --demo")
    if width % 2 or height % 2:
        raise click.UsageError("--width and --height must be even (H.264)")
    if demo:
        frames, traj = render.demo_motion(seconds, 25.0, width, height)
        fps = 25.0
        if save_npz is not None:
            np.savez(save_npz, **traj)
    else:
        try:
            if episode is not None:
                from trajbooster.core.episode_io import load_target_episode

                traj = render.episode_trajectory(load_target_episode(episode))
            else:
                traj = render.load_trajectory(npz)
        except (EpisodeError, KeyError) as exc:
            raise click.ClickException(f"{episode or npz}: {exc}") from None
        fps = float(traj["fps"])
        frames = render.render_trajectory(traj, width, height)
    write_mp4(out, frames, fps)
    click.echo(f"wrote {out} ({len(frames)} frames at {fps:g} fps)")


@click.command("g1-calibrate-worker")
@click.argument("config", type=click.Path(exists=True, dir_okay=False, path_type=Path))
@click.option("--out", type=click.Path(dir_okay=False, path_type=Path), default=None,
              help="calibration JSON to write (default: CONFIG's name + .calibration.json); the plot goes beside it")
@click.option("--settle", type=float, default=1.0, show_default=True, help="standing before the command (s)")
@click.option("--warmup", type=float, default=2.0, show_default=True, help="command held before measuring (s)")
@click.option("--window", type=float, default=4.0, show_default=True, help="measuring window (s)")
@click.option("--heights", type=int, default=5, show_default=True, help="height grid points at zero velocity")
def g1_calibrate_worker(config: Path, out: Path | None, settle: float, warmup: float, window: float,
                        heights: int) -> None:
    """Measure a G1 worker's achieved height and velocity against commands on a grid; write the table, its
    dead band and height offset (load it with the worker's `calibration: FILE`) and a plot.

    CONFIG is a YAML/JSON file holding a worker config ({type: policy_file, path: ...}) or a run config
    (its retarget.worker is measured).
    """
    from trajbooster.core.config import load_yaml
    from trajbooster.core.plugins import get_registry
    from trajbooster_g1.workers.calibrate import calibrate, plot

    data = load_yaml(config)
    if isinstance(data, dict) and isinstance(data.get("retarget"), dict) and "worker" in data["retarget"]:
        data = data["retarget"]["worker"]
    if not isinstance(data, dict) or "type" not in data:
        raise click.UsageError(f"{config}: expected a worker config with a 'type' or a run config with "
                               f"retarget.worker")
    try:
        cal = calibrate(data, get_registry(), settle=settle, warmup=warmup, window=window, heights=heights)
    except (ValueError, FileNotFoundError) as exc:
        raise click.ClickException(f"{config}: {exc}") from None
    out = out or Path(f"{config.stem}.calibration.json")
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(cal.model_dump_json(indent=1) + "\n")
    plot(cal, out.with_suffix(".png"))
    click.echo(f"{'command [vx, vy, vyaw, h]':34s} {'achieved [vx, vy, vyaw, h]':36s} fell")
    for r in cal.rows:
        got = "-" if r.achieved is None else str([round(v, 3) for v in r.achieved])
        click.echo(f"{str([round(v, 3) for v in r.command]):34s} {got:36s} {'yes' if r.fell else ''}")
    click.echo(f"dead band (vx, vy, vyaw): {cal.dead_band}; height offset: {cal.height_offset:+.4f} m"
               + (f"; nothing executed on {', '.join(cal.unexecuted)}" if cal.unexecuted else ""))
    click.echo(f"wrote {out} and {out.with_suffix('.png')}")
