"""``trajbooster gr00t-evaluate``: offline metrics of a gr00t_flow checkpoint on held-out episodes."""

from __future__ import annotations

import json
from pathlib import Path

import click


def parse_episodes(text: str | None) -> list[int] | None:
    """``"3,4,7-9"`` -> ``[3, 4, 7, 8, 9]``; None or empty -> None (all episodes)."""
    if not text:
        return None
    out: list[int] = []
    for part in text.split(","):
        part = part.strip()
        if "-" in part:
            lo, hi = part.split("-", 1)
            out.extend(range(int(lo), int(hi) + 1))
        elif part:
            out.append(int(part))
    return out


def metrics_table(metrics: dict[str, float], title: str):
    """A rich table of metric name and value."""
    from rich.table import Table

    table = Table(title=title)
    table.add_column("metric")
    table.add_column("value", justify="right")
    for k, v in metrics.items():
        table.add_row(k, f"{v:.5g}")
    return table


@click.command("gr00t-evaluate")
@click.argument("checkpoint", type=click.Path(exists=True, file_okay=False, path_type=Path))
@click.argument("dataset", type=click.Path(exists=True, file_okay=False, path_type=Path))
@click.option("--episodes", default=None, help="held-out episode indices, e.g. '8,9' or '20-27' (default: all)")
@click.option("--json", "json_path", type=click.Path(dir_okay=False, path_type=Path), default=None,
              help="write the metrics here (default: <checkpoint>/eval.json)")
@click.option("--device", type=click.Choice(["auto", "cpu", "cuda"]), default="auto")
def evaluate_command(checkpoint: Path, dataset: Path, episodes: str | None, json_path: Path | None,
                     device: str) -> None:
    """Normalised action MSE (overall and per group), mean-prediction baseline and DTW of CHECKPOINT on
    episodes of the LeRobot DATASET."""
    from rich.console import Console

    from trajbooster_gr00t.backend import Gr00tFlowPolicy
    from trajbooster_gr00t.checkpoint import read_meta
    from trajbooster_gr00t.config import Gr00tFlowConfig

    try:
        meta = read_meta(checkpoint)
        cfg = Gr00tFlowConfig.model_validate({**meta["config"], "device": device})
        policy = Gr00tFlowPolicy(cfg)
        policy.load(checkpoint)
        metrics = policy.evaluate(dataset, parse_episodes(episodes))
    except (FileNotFoundError, ValueError, RuntimeError) as exc:  # CheckpointError included: a corrupt file
        err = click.ClickException(" ".join(str(exc).split()))
        err.exit_code = 2   # an expected failure, as everywhere in the trajbooster command line
        raise err from exc
    out = json_path or checkpoint / "eval.json"
    out.write_text(json.dumps({"checkpoint": str(checkpoint), "dataset": str(dataset),
                               "episodes": parse_episodes(episodes), **metrics}, indent=2))
    console = Console()
    console.print(metrics_table(metrics, f"gr00t_flow on {dataset.name}"))
    console.print(f"wrote {out}")
