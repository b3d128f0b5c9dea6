"""``trajbooster lerobot-make-sample``: regenerate the bundled SO-101 pair dataset."""

from __future__ import annotations

from pathlib import Path

import click


@click.command("lerobot-make-sample")
@click.option("--out", type=click.Path(path_type=Path), default=None,
              help="Dataset folder to write (replaced); default: the packaged sample_data/so_arm_pair.")
@click.option("--episodes", type=int, default=2, show_default=True)
@click.option("--duration", type=float, default=3.0, show_default=True, help="Seconds per episode.")
def make_sample_command(out: Path | None, episodes: int, duration: float) -> None:
    """Simulate two SO-101 arms in MuJoCo and write them as a LeRobot v3 dataset."""
    from trajbooster_lerobot.sample.generate import SAMPLE_DIR, write_sample

    path = write_sample(out or SAMPLE_DIR, episodes, duration)
    click.echo(f"wrote {path}")
