"""``trajbooster g1-make-task-demos``: physics demonstrations of the G1 task suite as a LeRobot dataset."""

from __future__ import annotations

import json
from pathlib import Path

import click


@click.command("g1-make-task-demos")
@click.argument("out", type=click.Path(file_okay=False, path_type=Path))
@click.option("--episodes-per-task", type=click.IntRange(min=1), default=100, show_default=True,
              help="training layouts per task (spread evenly over the four height buckets)")
@click.option("--seed", type=int, default=0, show_default=True, help="layout seed (same seed, same dataset)")
@click.option("--task", "tasks", multiple=True, help="only these tasks (pick_place, handover); all by default")
@click.option("--image-size", type=click.IntRange(min=16), default=128, show_default=True,
              help="head camera frame size in px (square, even)")
def g1_make_task_demos(out: Path, episodes_per_task: int, seed: int, tasks: tuple[str, ...], image_size: int) -> None:
    """Run the scripted demonstrator in physics on training layouts; export the successful episodes."""
    from trajbooster.core.errors import EpisodeError
    from trajbooster_g1.tasksuite.dataset import make_task_demos
    from trajbooster_g1.tasksuite.layout import TASKS

    unknown = [t for t in tasks if t not in TASKS]
    if unknown:
        raise click.UsageError(f"unknown --task {unknown}; tasks are {sorted(TASKS)}")
    if image_size % 2:
        raise click.UsageError("--image-size must be even (H.264)")
    from trajbooster.core.cli import progress_display

    try:
        with progress_display():   # bars on a terminal, progress lines in a log
            summary = make_task_demos(out, episodes_per_task, seed, list(tasks) or None, image_size)
    except EpisodeError as exc:
        raise click.ClickException(str(exc)) from None
    click.echo(f"wrote {out}: kept {summary['kept']} of {summary['episodes']} demonstrations "
               f"({100 * summary['success_rate']:.0f} % of the script's episodes succeeded)")
    click.echo(json.dumps(summary["script_success"], indent=1))


@click.command("g1-task-dagger")
@click.argument("demos", type=click.Path(exists=True, file_okay=False, path_type=Path))
@click.argument("checkpoint", type=click.Path(exists=True, file_okay=False, path_type=Path))
@click.argument("out", type=click.Path(file_okay=False, path_type=Path))
@click.option("--policy-type", default="gr00t_flow", show_default=True, help="policy plugin that wrote CHECKPOINT")
@click.option("--exclude", "exclude", type=int, multiple=True,
              help="demonstration episode index not to roll out (repeatable): the policy's held-out episodes")
@click.option("--round", "round_id", type=click.IntRange(min=1), default=1, show_default=True,
              help="DAgger round (in the corrective episodes' ids)")
@click.option("--seed", type=int, default=0, show_default=True, help="seed of the policy's sampling noise")
def g1_task_dagger(demos: Path, checkpoint: Path, out: Path, policy_type: str, exclude: tuple[int, ...],
                   round_id: int, seed: int) -> None:
    """One DAgger round: roll the policy at CHECKPOINT out on the layouts of DEMOS, label the states it reached
    with the demonstrations' actions, and write DEMOS plus those corrective episodes to OUT."""
    from trajbooster.core.cli import progress_display
    from trajbooster.core.closed_loop import PolicyActor
    from trajbooster.core.errors import EpisodeError
    from trajbooster.core.plugins import get_registry
    from trajbooster_g1.tasksuite.dagger import make_dagger_dataset

    reg = get_registry()
    policy = reg.create("policy", {"type": policy_type})
    policy.load(checkpoint)
    info = json.loads((demos / "meta" / "info.json").read_text())
    skip = set(exclude)
    episodes = [e for e in range(int(info["total_episodes"])) if e not in skip]
    try:
        with progress_display():
            side = make_dagger_dataset(demos, PolicyActor(policy, seed), out, episodes, round_id=round_id,
                                       registry=reg)
    except EpisodeError as exc:
        raise click.ClickException(str(exc)) from None
    click.echo(f"wrote {out}: {side['demo_episodes']} demonstrations + {len(side['episodes'])} corrective episodes "
               f"({side['frames']} frames; the policy fell in {side['fell']}, succeeded in {side['succeeded']})")
