"""``trajbooster urdf-arms-workspace``: write a robot's reachable-workspace statistics (JSON)."""

from __future__ import annotations

import json
from pathlib import Path

import click


@click.command("urdf-arms-workspace")
@click.option("--robot", required=True, help="urdf_arms preset (baxter, panda_pair, talos)")
@click.option("--output", type=click.Path(path_type=Path), required=True, help="JSON file to write")
@click.option("--samples", default=20000, show_default=True, help="joint configurations drawn per arm")
@click.option("--seed", default=0, show_default=True)
@click.option("--z-min", default=0.15, show_default=True, help="lowest hand height kept, m")
@click.option("--z-max", default=1.25, show_default=True, help="highest hand height kept, m")
@click.option("--min-x", default=0.25, show_default=True, help="hands at least this far ahead of the root, m")
def workspace_command(robot: str, output: Path, samples: int, seed: int, z_min: float, z_max: float,
                      min_x: float) -> None:
    """Hand statistics of a robot's reachable workspace, for agibot_to_target's target_stats."""
    from trajbooster_urdf_arms.config import UrdfArmsConfig
    from trajbooster_urdf_arms.model import build_arms
    from trajbooster_urdf_arms.workspace import workspace_stats

    try:
        stats = workspace_stats(build_arms(UrdfArmsConfig(robot=robot)), samples=samples, seed=seed, z_min=z_min,
                                z_max=z_max, min_x=min_x)
    except ValueError as exc:
        raise click.ClickException(str(exc)) from None
    stats["provenance"]["robot"] = robot
    output.parent.mkdir(parents=True, exist_ok=True)
    output.write_text(json.dumps(stats, indent=2) + "\n")
    click.echo(f"wrote {output}: " + ", ".join(f"{h} x {stats[h]['x']['mean']:.3f} +- {stats[h]['x']['std']:.3f} m"
                                               for h in ("left", "right")))
