"""CLI commands of the G1 plugin (added to ``trajbooster`` through the ``trajbooster_cli`` hook)."""

from __future__ import annotations

from pathlib import Path

import click


@click.command("g1-render")
@click.option("--npz", "npz", type=click.Path(exists=True, dir_okay=False, path_type=Path), default=None,
              help="saved joint trajectory (joint_names, positions, fps[, base_pos, base_quat])")
@click.option("--demo", is_flag=True, help="render a quick demo motion instead")
@click.option("--out", type=click.Path(dir_okay=False, path_type=Path), required=True, help="output .mp4")
@click.option("--seconds", type=float, default=4.0, show_default=True, help="demo length")
@click.option("--width", type=int, default=640, show_default=True)
@click.option("--height", type=int, default=480, show_default=True)
@click.option("--save-npz", type=click.Path(dir_okay=False, path_type=Path), default=None,
              help="also save the demo's joint trajectory")
def g1_render(npz: Path | None, demo: bool, out: Path, seconds: float, width: int, height: int,
              save_npz: Path | None) -> None:
    """Render a simulated Unitree G1 episode to mp4 (set MUJOCO_GL=egl on headless machines)."""
    import numpy as np

    from trajbooster.core.errors import EpisodeError
    from trajbooster.core.video import write_mp4
    from trajbooster_g1 import render

    if (npz is None) == (not demo):
        raise click.UsageError("give exactly one of --npz PATH or --demo")
    if width % 2 or height % 2:
        raise click.UsageError("--width and --height must be even (H.264)")
    if demo:
        frames, traj = render.demo_motion(seconds, 25.0, width, height)
        fps = 25.0
        if save_npz is not None:
            np.savez(save_npz, **traj)
    else:
        try:
            traj = render.load_trajectory(npz)
        except EpisodeError as exc:
            raise click.ClickException(str(exc)) from None
        fps = float(traj["fps"])
        frames = render.render_trajectory(traj, width, height)
    write_mp4(out, frames, fps)
    click.echo(f"wrote {out} ({len(frames)} frames at {fps:g} fps)")
