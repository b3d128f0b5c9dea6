"""Closed-loop evaluation: run actors (trained policies, reference actors) in a task suite and tabulate success.

For every task the suite draws ``episodes_per_cell x len(buckets)`` unseen layouts from a fixed seed, so
every actor meets the very same layouts. Results per task and bucket: success rate with its 95 % Wilson
interval, falls, mean time to success; plus a video grid of the first episodes of each actor, each tile
labelled with its task, height bucket and outcome.
"""

from __future__ import annotations

import json
import logging
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from trajbooster.core import progress
from trajbooster.core.interfaces import PolicyBackend, TaskSuite
from trajbooster.core.types import TaskOutcome

log = logging.getLogger(__name__)


def wilson(successes: int, n: int, z: float = 1.96) -> tuple[float, float]:
    """95 % Wilson score interval of a success rate (``z`` = 1.96); ``(0, 1)`` when ``n`` is 0.

    Chosen over the normal approximation because it stays inside [0, 1] and is honest at 0 % and 100 %,
    where small evaluation budgets put most results."""
    if n == 0:
        return 0.0, 1.0
    p = successes / n
    den = 1.0 + z * z / n
    mid = (p + z * z / (2 * n)) / den
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / den
    return max(0.0, mid - half), min(1.0, mid + half)


class PolicyActor:
    """A :class:`~trajbooster.core.interfaces.PolicyBackend` as an actor.

    Args:
        policy: The trained policy.
        seed: Seed of its sampling noise.
        fresh_noise: Draw new noise at every query (seed + query number) instead of the same noise each time.
            Off by default: with fresh noise, successive chunks of a sampling policy jump between modes; in
            the G1 task suite a post-trained policy then fell in 17 of 40 pick-and-place episodes, and in 3 of
            8 against 0 of 8 with the same noise (``docs/experiments/task_suite_policy.md``).
        samples: Execute the mean of this many chunks, sampled with consecutive seeds. Averages out the
            spread of an imprecise sampling policy (in the G1 task suite: 5 and 2 of 40 successes against 1
            and 0 with one sample); it suits unimodal demonstrations, since the mean of two modes is neither.
    """

    def __init__(self, policy: PolicyBackend, seed: int = 0, fresh_noise: bool = False, samples: int = 1):
        if samples < 1:
            raise ValueError(f"samples must be >= 1, got {samples}")
        self.policy, self.seed, self.calls, self.fresh_noise = policy, int(seed), 0, bool(fresh_noise)
        self.samples = int(samples)

    @property
    def state_names(self) -> tuple[str, ...] | None:
        """The policy's state channel names (from its training data), if it exposes them."""
        return getattr(self.policy, "state_names", None)

    @property
    def action_names(self) -> tuple[str, ...] | None:
        """The policy's action channel names, if it exposes them."""
        return getattr(self.policy, "action_names", None)

    def describe(self) -> dict[str, Any]:
        """How it acts, for the result file: the sampling settings."""
        return {"kind": "policy", "seed": self.seed, "samples": self.samples, "fresh_noise": self.fresh_noise}

    def __call__(self, observation: Mapping[str, Any]) -> np.ndarray:
        self.calls += 1
        first = self.seed + (self.calls * self.samples if self.fresh_noise else 0)
        if self.samples == 1:
            return self.policy.predict(observation, seed=first)
        return np.mean([self.policy.predict(observation, seed=first + k) for k in range(self.samples)], axis=0)


class MeanTrajectoryActor:
    """The blind baseline: replays the mean demonstration action trajectory of the instruction's task,
    ignoring images and state (frame ``t`` of the chunk is the mean over demonstrations of their frame ``t``;
    past the shortest demonstration the mean covers those still running, past the longest the last row holds).

    Args:
        trajectories: instruction -> ``(T, A)`` mean action trajectory.
        horizon: Chunk length returned per call.
    """

    def __init__(self, trajectories: Mapping[str, np.ndarray], horizon: int,
                 action_names: Sequence[str] | None = None):
        self.trajectories, self.horizon = dict(trajectories), int(horizon)
        self.action_names = tuple(action_names) if action_names is not None else None
        self.state_names = None   # blind: the state is not read

    @classmethod
    def from_dataset(cls, root: Path, horizon: int, episodes: Sequence[int] | None = None) -> MeanTrajectoryActor:
        """Mean action trajectories per task of a LeRobot v3 dataset (``episodes``: only these, e.g. the
        training episodes)."""
        import pandas as pd

        root = Path(root)
        files = sorted((root / "data").rglob("*.parquet"))
        if not files:
            raise FileNotFoundError(f"{root}: no data/*.parquet files (not a LeRobot v3 dataset)")
        df = pd.concat([pd.read_parquet(f, columns=["action", "episode_index", "frame_index", "task_index"])
                        for f in files])
        tasks = pd.read_parquet(root / "meta" / "tasks.parquet")
        text = {int(i): str(t) for t, i in zip(tasks.index, tasks["task_index"], strict=True)}
        if episodes is not None:
            df = df[df["episode_index"].isin(list(episodes))]
        out: dict[str, np.ndarray] = {}
        for ti, g in df.groupby("task_index"):
            eps = [np.stack(e.sort_values("frame_index")["action"].to_numpy()) for _, e in g.groupby("episode_index")]
            length = max(len(e) for e in eps)
            total = np.zeros((length, eps[0].shape[1]))
            count = np.zeros((length, 1))
            for e in eps:
                total[: len(e)] += e
                count[: len(e)] += 1
            out[text[int(ti)]] = (total / count).astype(np.float32)
        info = json.loads((root / "meta" / "info.json").read_text())
        names = info.get("features", {}).get("action", {}).get("names")
        return cls(out, horizon, action_names=names if isinstance(names, list) else None)

    def __call__(self, observation: Mapping[str, Any]) -> np.ndarray:
        chunks = []
        for task, k in zip(observation["task"], np.asarray(observation["frame_index"]), strict=True):
            if task not in self.trajectories:
                raise KeyError(f"blind baseline: no demonstrations of task {task!r}; tasks: {sorted(self.trajectories)}")
            traj = self.trajectories[task]
            idx = np.minimum(int(k) + np.arange(self.horizon), len(traj) - 1)
            chunks.append(traj[idx])
        return np.stack(chunks).astype(np.float32)


def summarize(outcomes: Sequence[TaskOutcome], buckets: Sequence[str]) -> dict[str, Any]:
    """Success per task and bucket (rate, 95 % interval, n), falls and mean time to success."""
    def cell(items: list[TaskOutcome]) -> dict[str, Any]:
        n, k = len(items), sum(o.success for o in items)
        lo, hi = wilson(k, n)
        times = [o.time_to_success for o in items if o.success and o.time_to_success is not None]
        return {"n": n, "successes": k, "success_rate": k / n if n else 0.0, "ci95": [lo, hi],
                "falls": sum(o.fell for o in items), "time_to_success_s": float(np.mean(times)) if times else None}

    out: dict[str, Any] = {}
    for task in sorted({o.task for o in outcomes}):
        mine = [o for o in outcomes if o.task == task]
        out[task] = {"all": cell(mine), **{b: cell([o for o in mine if o.bucket == b]) for b in buckets}}
    return out


OUTCOME_COLOURS = {"success": (40, 200, 60), "fail": (150, 150, 150), "fell": (230, 40, 40)}
"""Tile border colour (RGB) by an episode's outcome in the closed-loop video grid."""


def outcome_of(o: TaskOutcome) -> str:
    """``success``, ``fell`` or ``fail``: the word a grid tile shows for an episode."""
    return "success" if o.success else "fell" if o.fell else "fail"


def _label_tile(tile: np.ndarray, text: str, colour: tuple[int, int, int]) -> np.ndarray:
    """``tile`` ``(T, H, W, 3)`` with a ``colour`` border and ``text`` (lines split at newlines, about 6 px per
    character in Pillow's built-in font) on a dark strip along its top."""
    from PIL import Image, ImageDraw  # Pillow draws the text; MuJoCo's overlay needs a live renderer

    out = tile.copy()
    h, w = out.shape[1:3]
    b = max(1, min(h, w) // 40)
    strip = min(h, 11 * (text.count("\n") + 1))
    img = Image.new("RGB", (w, strip), (0, 0, 0))
    ImageDraw.Draw(img).multiline_text((b + 1, 0), text, fill=(255, 255, 255), spacing=1)
    out[:, :strip] = (0.35 * out[:, :strip] + 0.65 * np.asarray(img)).astype(np.uint8)
    out[:, :b], out[:, -b:], out[:, :, :b], out[:, :, -b:] = colour, colour, colour, colour
    return out


def video_grid(clips: Sequence[np.ndarray], columns: int = 4, labels: Sequence[str] | None = None,
               colours: Sequence[tuple[int, int, int]] | None = None) -> np.ndarray:
    """Tile equally sized ``(T_i, H, W, 3)`` clips into one ``(max T, rows H, columns W, 3)`` clip; a clip that
    ended holds its last frame. With ``labels`` (and ``colours``), each tile carries its text on a strip along
    the top and a border of its colour (e.g. task, height bucket and outcome, :data:`OUTCOME_COLOURS`)."""
    if not clips:
        raise ValueError("video_grid needs at least one clip")
    if labels is not None and len(labels) != len(clips):
        raise ValueError(f"video_grid got {len(labels)} labels for {len(clips)} clips")
    t = max(len(c) for c in clips)
    h, w = clips[0].shape[1:3]
    cols = min(columns, len(clips))
    rows = math.ceil(len(clips) / cols)
    grid = np.zeros((t, rows * h, cols * w, 3), np.uint8)
    for i, c in enumerate(clips):
        r, q = divmod(i, cols)
        idx = np.minimum(np.arange(t), len(c) - 1)
        tile = c[idx]
        if labels is not None:
            tile = _label_tile(tile, labels[i], colours[i] if colours is not None else (0, 0, 0))
        grid[:, r * h:(r + 1) * h, q * w:(q + 1) * w] = tile
    return grid


def describe(actor: Any) -> dict[str, Any]:
    """What a result file says of an actor: its own ``describe()`` (a :class:`PolicyActor`'s sampling), else
    whether it is a suite's reference actor (given by name) or another callable."""
    if hasattr(actor, "describe"):
        return dict(actor.describe())
    return {"kind": "reference" if isinstance(actor, str) else "actor"}


def evaluate(suite: TaskSuite, actors: Mapping[str, Any], episodes_per_cell: int, seed: int = 0,
             out_dir: Path | None = None, video_per_task: int = 0, fps: float = 30.0,
             tasks: Sequence[str] | None = None, chunk: int = 8,
             notes: Mapping[str, Mapping[str, Any]] | None = None) -> dict[str, Any]:
    """Run every actor on the same unseen layouts of every task and summarise.

    Args:
        suite: The task suite.
        actors: Name -> actor (a callable, or a name in ``suite.reference_actors``).
        episodes_per_cell: Episodes per task and bucket.
        seed: Layout seed (the same seed gives the same layouts for every actor).
        out_dir: Where ``closed_loop.json`` and ``<actor>_grid.mp4`` go (None: nothing written).
        video_per_task: Episodes per task with camera frames in the grid.
        fps: Frame rate of the grid video (Hz).
        tasks: Only these tasks (default: all of the suite's).
        chunk: Layouts per ``suite.rollout`` call: progress advances after each (8, the G1 suite's batch).
        notes: Name -> further facts about an actor for ``settings.actors`` (e.g. its checkpoint); what an
            actor's own ``describe()`` says (a :class:`PolicyActor`'s sampling) is recorded beside them.

    Returns:
        ``{"settings": ..., "actors": {name: {task: {bucket: cell}}}, "videos": {name: path}}``.
    """
    names = list(tasks or suite.tasks())
    buckets = suite.buckets()
    layouts = {t: suite.layouts(t, episodes_per_cell * len(buckets), seed) for t in names}
    result: dict[str, Any] = {"settings": {"episodes_per_cell": episodes_per_cell, "seed": seed, "tasks": names,
                                           "buckets": list(buckets), "suite": suite.config.type,
                                           "actors": {n: {**describe(a), **dict((notes or {}).get(n, {}))}
                                                      for n, a in actors.items()}},
                              "actors": {}, "episodes": {}, "videos": {}}
    for name, actor in actors.items():
        outcomes: list[TaskOutcome] = []
        with progress.task(f"closed loop: {name}", total=sum(len(v) for v in layouts.values())) as bar:
            for t in names:
                for s in range(0, len(layouts[t]), chunk):   # in slices, so that progress shows
                    got = suite.rollout(actor, t, layouts[t][s:s + chunk], video=max(0, video_per_task - s))
                    outcomes.extend(got)
                    bar.advance(len(got))
        result["actors"][name] = summarize(outcomes, buckets)
        result["episodes"][name] = [{"task": o.task, "layout": o.layout_id, "bucket": o.bucket, "success": o.success,
                                     "fell": o.fell, "time_to_success_s": o.time_to_success, **dict(o.info)}
                                    for o in outcomes]
        filmed = [o for o in outcomes if o.frames is not None]
        if out_dir is not None and filmed:
            from trajbooster.core.video import write_mp4

            grid = video_grid([o.frames for o in filmed], labels=[f"{o.task}\n{o.bucket} {outcome_of(o)}" for o in filmed],
                              colours=[OUTCOME_COLOURS[outcome_of(o)] for o in filmed])
            path = write_mp4(Path(out_dir) / f"{name}_grid.mp4", grid, fps)
            result["videos"][name] = str(path)
    if out_dir is not None:
        Path(out_dir).mkdir(parents=True, exist_ok=True)
        (Path(out_dir) / "closed_loop.json").write_text(json.dumps(result, indent=1))
    return result


def table_rows(result: Mapping[str, Any]) -> list[list[str]]:
    """Header and one row per actor and task: success % [95 % interval] and n per bucket, then the falls."""
    buckets = ["all", *result["settings"]["buckets"]]
    rows = [["actor", "task", *buckets, "falls"]]
    for name, per_task in result["actors"].items():
        for task, cells in per_task.items():
            rows.append([name, task, *(f"{100 * cells[b]['success_rate']:.0f}% [{100 * cells[b]['ci95'][0]:.0f}-"
                                       f"{100 * cells[b]['ci95'][1]:.0f}] n{cells[b]['n']}" for b in buckets),
                         str(cells["all"]["falls"])])
    return rows


def format_table(result: Mapping[str, Any]) -> str:
    """Plain-text table of :func:`table_rows`, columns padded."""
    rows = table_rows(result)
    widths = [max(len(r[i]) for r in rows) for i in range(len(rows[0]))]
    return "\n".join("  ".join(c.ljust(w) for c, w in zip(r, widths, strict=True)).rstrip() for r in rows)
