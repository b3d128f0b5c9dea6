"""The ``trajbooster`` command line. Plugins add commands through the ``trajbooster_cli`` hook."""

from __future__ import annotations

import contextlib
import json
import logging
import os
import re
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import TYPE_CHECKING, Any

import click

from trajbooster.core import progress as tb_progress
from trajbooster.core.errors import ConfigError, TrajBoosterError

if TYPE_CHECKING:
    from rich.console import Console
    from rich.progress import Progress

CONTEXT = {"help_option_names": ["-h", "--help"]}
_CONSOLE: list[Console] = []


def err_console() -> Console:
    """The rich console on stderr that bars and log messages share (made on first use: importing rich
    costs a third of a second, which ``trajbooster --help`` does not need)."""
    if not _CONSOLE:
        from rich.console import Console

        _CONSOLE.append(Console(stderr=True))
    return _CONSOLE[0]
_DEBUG = {"on": False}
"""Set by ``--debug``: show the traceback of every failure, expected ones included."""
EXPECTED = (TrajBoosterError, OSError)
"""Failures a user can cause and fix (bad config, bad or missing file, corrupt checkpoint): one line and exit
code 2. Anything else is a bug and keeps its traceback."""


class RichReporter:
    """Shows :mod:`trajbooster.core.progress` tasks as rich progress bars."""

    def __init__(self, prog: Progress):
        self.prog = prog

    def start(self, description: str, total: float | None) -> Any:
        tid = self.prog.add_task(description, total=total, info="")
        prog = self.prog

        class Handle:
            task_id = tid

            def advance(self, n: float = 1, **fields: object) -> None:
                info = " ".join(f"{k}={v:.4g}" if isinstance(v, float) else f"{k}={v}" for k, v in fields.items())
                prog.update(tid, advance=n, info=info)

        return Handle()

    def stop(self, handle: Any) -> None:
        task = next((t for t in self.prog.tasks if t.id == handle.task_id), None)
        if task is not None and task.total is None:  # a stage without a count: show it as done, not pulsing
            self.prog.update(handle.task_id, total=1, completed=1)


def _error(exc: Exception) -> None:
    """Print an error unwrapped (one problem per line, greppable), in red on a terminal."""
    click.secho(str(exc), fg="red", err=True)


def _progress() -> Progress:
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

    return Progress(TextColumn("[bold]{task.description}"), BarColumn(), MofNCompleteColumn(),
                    TimeElapsedColumn(), TextColumn("{task.fields[info]}"), console=err_console())


@contextlib.contextmanager
def progress_display() -> Iterator[None]:
    """Rich bars when stderr is a terminal, else plain progress lines at least every 10 s
    (``TRAJBOOSTER_PROGRESS_SECONDS``): a log file then shows every stage as it runs."""
    if err_console().is_terminal:
        with _progress() as prog, tb_progress.use_reporter(RichReporter(prog)):
            yield
    else:
        with tb_progress.LineReporter() as lines, tb_progress.use_reporter(lines):
            yield


_ROLE = re.compile(r":[a-z]+(?::[a-z]+)?:`~?([^`<]*?)(?:\s*<[^>]*>)?`")
_LITERAL = re.compile(r"``(.+?)``")
_EMPHASIS = re.compile(r"(?<![\w*])\*{1,2}([^*\s][^*]*?)\*{1,2}(?![\w*])")


def plain_text(text: str) -> str:
    """reST inline markup as plain text: ``:mod:`a.b``` -> ``a.b``, ``:class:`~a.B``` -> ``B``, double
    back-quoted literals and emphasis lose their marks. A few regular expressions: docutils would parse a
    whole document and render HTML or LaTeX, not the bare words a terminal table wants."""
    def role(m: re.Match[str]) -> str:
        target = m.group(1).strip()
        tilde = m.group(0).split("`", 1)[1].startswith("~")
        return target.rsplit(".", 1)[-1] if tilde else target

    text = _ROLE.sub(role, text)
    text = _LITERAL.sub(r"\1", text)
    return _EMPHASIS.sub(r"\1", text)


def _setup_logging(verbose: bool, logfile: Path | None = None) -> None:
    root = logging.getLogger()
    root.setLevel(logging.DEBUG if verbose else logging.INFO)
    for h in list(root.handlers):
        root.removeHandler(h)
    from rich.logging import RichHandler

    h = RichHandler(console=err_console(), show_path=False, level=logging.DEBUG if verbose else logging.WARNING)
    root.addHandler(h)
    if logfile is not None:
        logfile.parent.mkdir(parents=True, exist_ok=True)
        fh = logging.FileHandler(logfile)
        fh.setFormatter(logging.Formatter("%(asctime)s %(levelname)s %(name)s: %(message)s"))
        fh.setLevel(logging.DEBUG)
        root.addHandler(fh)


def _parse_sets(sets: tuple[str, ...]) -> dict[str, Any]:
    import yaml

    out = {}
    for s in sets:
        if "=" not in s:
            raise click.BadParameter(f"--set needs KEY=VALUE, got {s!r}")
        k, v = s.split("=", 1)
        try:
            out[k] = yaml.safe_load(v)
        except yaml.YAMLError as exc:
            problem = str(exc).splitlines()[0]
            raise ConfigError([(k, f"--set value {v!r} is not a YAML value ({problem})")]) from None
    return out


@click.group(context_settings=CONTEXT)
@click.version_option(package_name="trajbooster", prog_name="trajbooster", message="%(prog)s %(version)s")
@click.option("-v", "--verbose", is_flag=True, help="Debug logging.")
@click.option("--debug", is_flag=True, help="Show the traceback of every failure (expected ones too).")
@click.pass_context
def cli(ctx: click.Context, verbose: bool, debug: bool) -> None:
    """TrajBooster: retarget source-robot trajectories to a humanoid and train a policy on them."""
    os.environ.setdefault("HF_HUB_OFFLINE", "1")
    os.environ.setdefault("MUJOCO_GL", "egl")
    tb_progress.quiet_third_party()
    _DEBUG["on"] = debug
    ctx.obj = {"verbose": verbose, "debug": debug}
    _setup_logging(verbose)


@cli.command("plugins")
@click.option("--json", "as_json", is_flag=True, help="Machine-readable output.")
def plugins_cmd(as_json: bool) -> None:
    """List installed components: kind, name and description, by distribution.

    Nothing is imported but the plugins' configs (descriptions are read from the sources).
    """
    from trajbooster.core.plugins import get_plugins

    loaded = get_plugins()
    entries = loaded.registry.entries()
    if as_json:
        click.echo(json.dumps([{"kind": e.kind, "name": e.name, "distribution": e.distribution,
                                "version": e.version, "class": e.class_path, "description": plain_text(e.summary)}
                               for e in entries], indent=1))
        return
    if not entries:
        click.echo("no components installed")
        return
    from rich import box
    from rich.console import Console
    from rich.table import Table

    out = Console()
    kind_w = max(len(e.kind) for e in entries)
    name_w = max(len(e.name) for e in entries)
    by_dist: dict[tuple[str, str], list[Any]] = {}
    for e in entries:
        by_dist.setdefault((e.distribution, e.version), []).append(e)
    for (dist, version), group in sorted(by_dist.items()):
        # names never wrap or shorten; the description takes the rest of the width and wraps
        table = Table(title=f"{dist} {version}".strip(), title_justify="left", box=box.SIMPLE_HEAD,
                      pad_edge=False, expand=False)
        table.add_column("kind", no_wrap=True, min_width=kind_w)
        table.add_column("name", no_wrap=True, min_width=name_w)
        table.add_column("description", overflow="fold", ratio=1)
        for e in group:
            table.add_row(e.kind, e.name, plain_text(e.summary))
        out.print(table)
    if loaded.blocked:
        click.echo(f"blocked plugins: {', '.join(loaded.blocked)}")


@cli.command("config-reference")
@click.option("--output", type=click.Path(dir_okay=False, path_type=Path), help="Write the reference to this file.")
@click.option("--check", type=click.Path(dir_okay=False, path_type=Path),
              help="Exit with status 1 when this file is not the current reference.")
def config_reference_cmd(output: Path | None, check: Path | None) -> None:
    """Print every setting of the run file and of each installed component (Markdown).

    Example: trajbooster config-reference --output docs/configuration.md
    """
    from trajbooster.core.config_reference import render, stale_message
    from trajbooster.core.plugins import get_registry

    text = render(get_registry())
    if check is not None:
        problem = stale_message(check, text)
        if problem:
            click.secho(problem, fg="red", err=True)
            sys.exit(1)
        click.echo(f"{check}: current")
    elif output is not None:
        output.write_text(text)
        click.echo(f"wrote {output}")
    else:
        click.echo(text, nl=False)


def _load_config(path: str, sets: tuple[str, ...]) -> Any:
    from trajbooster.core.config import load_run_config
    from trajbooster.core.plugins import get_registry

    registry = get_registry()
    cfg = load_run_config(path, registry, _parse_sets(sets))
    return cfg, registry


def _validated_config(config: str, sets: tuple[str, ...]) -> tuple[Any, Any]:
    """Schema and semantic checks; on any problem print them all and exit with status 2."""
    from trajbooster.core.validate import semantic_problems

    try:
        cfg, registry = _load_config(config, sets)
        problems = semantic_problems(cfg, registry)
        if problems:
            raise ConfigError(problems, config)
    except ConfigError as exc:
        if _DEBUG["on"]:
            raise
        _error(exc)
        sys.exit(2)
    return cfg, registry


@cli.command("validate")
@click.argument("config", type=click.Path(dir_okay=False))
@click.option("--set", "sets", multiple=True, help="Override a key: --set export.shard_size=4")
def validate_cmd(config: str, sets: tuple[str, ...]) -> None:
    """Check a run config (schema and semantics) without doing any work."""
    _validated_config(config, sets)
    click.echo(f"{config}: OK")


@cli.command("run")
@click.argument("config", type=click.Path(dir_okay=False))
@click.option("--set", "sets", multiple=True, help="Override a key: --set execution.max_episodes=2")
@click.option("--force", is_flag=True, help="Redo finished episodes and stages.")
@click.option("--retry-failed", is_flag=True,
              help="Also redo episodes whose last retarget or export result is skipped or failed.")
@click.option("--stage", "stages", multiple=True, type=click.Choice(["retarget", "export", "train", "evaluate", "report"]),
              help="Run only these stages (repeatable).")
@click.pass_context
def run_cmd(ctx: click.Context, config: str, sets: tuple[str, ...], force: bool, retry_failed: bool,
            stages: tuple[str, ...]) -> None:
    """Run the configured pipeline; re-running resumes."""
    from trajbooster.core.pipeline import STAGES, Pipeline

    with progress_display():
        with tb_progress.task("loading plugins and checking the config"):
            cfg, registry = _validated_config(config, sets)
        pipe = Pipeline(cfg, registry, force=force, retry_failed=retry_failed)
        _setup_logging(ctx.obj["verbose"], pipe.paths.log)
        summary = pipe.run(stages or STAGES)
    render_summary(summary)


@cli.command("closed-loop")
@click.argument("config", type=click.Path(dir_okay=False))
@click.option("--checkpoint", type=click.Path(exists=True, file_okay=False), multiple=True,
              help="Policy checkpoint to score (repeatable; the name shown is the folder's name).")
@click.option("--reference", multiple=True, help="A reference actor of the task suite (e.g. scripted).")
@click.option("--blind", "blind", type=click.Path(exists=True, file_okay=False), default=None,
              help="Also score the blind baseline: the mean action trajectory of this LeRobot dataset's tasks.")
@click.option("--episodes", type=int, default=None, help="Episodes per task and bucket (default: the config's).")
@click.option("--out", type=click.Path(file_okay=False), default=None,
              help="Output folder (default: <output_dir>/closed_loop).")
@click.option("--set", "sets", multiple=True, help="Override a key: --set task_suite.batch=4")
@click.pass_context
def closed_loop_cmd(ctx: click.Context, config: str, checkpoint: tuple[str, ...], reference: tuple[str, ...],
                    blind: str | None, episodes: int | None, out: str | None, sets: tuple[str, ...]) -> None:
    """Score policies (and reference actors) in the config's task suite, in physics, on unseen layouts."""
    from trajbooster.core.closed_loop import MeanTrajectoryActor, PolicyActor, evaluate, format_table

    cfg, registry = _validated_config(config, sets)
    if cfg.task_suite is None:
        _error(ValueError(f"{config}: no task_suite section; add one from the target plugin "
                          "(see `trajbooster plugins`)"))
        sys.exit(2)
    if checkpoint and cfg.policy is None:
        _error(ValueError(f"{config}: --checkpoint needs a policy section"))
        sys.exit(2)
    _setup_logging(ctx.obj["verbose"])
    suite = registry.create("task_suite", cfg.task_suite)
    actors: dict[str, Any] = {name: name for name in reference}
    notes: dict[str, dict[str, Any]] = {}
    for path in checkpoint:
        policy = registry.create("policy", cfg.policy)
        policy.load(Path(path))
        actors[Path(path).name] = PolicyActor(policy, cfg.seed, samples=cfg.training.closed_loop.samples)
        notes[Path(path).name] = {"checkpoint": str(path)}
    cl = cfg.training.closed_loop
    if blind is not None:
        mean = MeanTrajectoryActor.from_dataset(Path(blind), horizon=16)
        wanted = {t: text for t, text in suite.tasks().items() if cl.tasks is None or t in cl.tasks}
        missing = sorted(text for text in wanted.values() if text not in mean.trajectories)
        if missing:
            _error(ValueError(f"--blind {blind}: no demonstrations of {missing}; it has {sorted(mean.trajectories)}"))
            sys.exit(2)
        actors["blind"] = mean
    if not actors:
        _error(ValueError("nothing to score: give --checkpoint, --reference or --blind"))
        sys.exit(2)
    out_dir = Path(out) if out else Path(cfg.output_dir) / "closed_loop"
    with progress_display():
        res = evaluate(suite, actors, episodes or max(cl.episodes_per_cell, 1), cl.seed, out_dir=out_dir,
                       video_per_task=cl.video_per_task, tasks=cl.tasks,
                       notes={**notes, **({"blind": {"dataset": str(blind)}} if blind is not None else {})})
    click.echo(format_table(res))
    click.echo(f"results: {out_dir / 'closed_loop.json'}")


def render_summary(summary: dict[str, Any]) -> None:
    """Print a run summary as tables."""
    from rich.console import Console
    from rich.table import Table

    out = Console()
    ep = summary["episodes"]
    t = Table(title=f"run {summary['name']}: episodes")
    for k in ep:
        t.add_column(k)
    t.add_row(*[str(v) for v in ep.values()])
    out.print(t)
    if summary["problems"]:
        p = Table(title="episodes not OK")
        for col in ("episode", "status", "stage", "reason"):
            p.add_column(col, overflow="fold")
        for r in summary["problems"]:
            p.add_row(r["episode_id"], r["status"], str(r["stage"]), str(r["reason"]))
        out.print(p)
    m = Table(title="tracking and throughput")
    m.add_column("metric")
    m.add_column("value")
    for section in ("tracking", "throughput", "stage_seconds"):
        for k, v in summary[section].items():
            m.add_row(f"{section}.{k}", f"{v:.4g}" if isinstance(v, float) else str(v))
    for stage, metrics in summary.get("policy", {}).items():
        for k, v in metrics.items():
            if isinstance(v, int | float):
                m.add_row(f"policy.{stage}.{k}", f"{v:.4g}" if isinstance(v, float) else str(v))
    out.print(m)
    cl = summary.get("policy", {}).get("closed_loop")
    if cl:
        from trajbooster.core.closed_loop import format_table

        out.print("[bold]closed-loop success (physics task suite, unseen layouts, 95 % intervals)[/bold]")
        out.print(format_table(cl), markup=False, highlight=False, soft_wrap=True)
    for k, v in summary["paths"].items():
        if v:
            out.print(f"[bold]{k}[/bold]: {v}")
    for hint in summary.get("hints", []):
        out.print(f"[yellow]{hint}[/yellow]")


def build_cli() -> click.Group:
    """The CLI with plugin commands added (entry points are loaded; nothing is registered yet)."""
    from trajbooster.core.plugins import get_manager

    try:
        get_manager()[0].hook.trajbooster_cli(cli=cli)
    except TrajBoosterError as exc:  # a broken plugin must not hide the core commands
        click.secho(f"plugin error: {exc}", fg="red", err=True)
    return cli


def one_line(exc: BaseException) -> str:
    """An expected failure as one line (a config error keeps one line per problem)."""
    if isinstance(exc, ConfigError):
        return str(exc)
    if isinstance(exc, OSError) and not isinstance(exc, TrajBoosterError):
        where = f": {exc.filename}" if exc.filename else ""
        return f"error: {exc.strerror or exc}{where}"
    return "error: " + " ".join(str(exc).split())


def main() -> None:
    """Entry point of the ``trajbooster`` script (plugin commands included): an expected failure prints one
    line and exits with status 2; ``--debug`` shows its traceback."""
    try:
        build_cli()(standalone_mode=True)
    except EXPECTED as exc:
        if _DEBUG["on"]:
            raise
        click.secho(one_line(exc), fg="red", err=True)
        sys.exit(2)
