"""Checks for :class:`~trajbooster.core.interfaces.TaskSuite` components (what needs no trained policy)."""

from __future__ import annotations

from trajbooster.testing.base import check, ensure


@check("task_suite")
def check_task_suite_tasks(suite) -> None:
    """``tasks()`` maps non-empty names to non-empty instructions; ``buckets()`` are unique, non-empty labels."""
    tasks = suite.tasks()
    ensure(isinstance(tasks, dict) and tasks, "tasks() must return a non-empty {name: instruction} dict")
    for name, text in tasks.items():
        ensure(isinstance(name, str) and name and isinstance(text, str) and text.strip(),
               f"task {name!r}: name and instruction must be non-empty strings, got {text!r}")
    buckets = tuple(suite.buckets())
    ensure(buckets and len(set(buckets)) == len(buckets) and all(isinstance(b, str) and b for b in buckets),
           f"buckets() must be unique non-empty strings, got {buckets!r}")


@check("task_suite")
def check_task_suite_layouts(suite) -> None:
    """``layouts`` returns ``count`` layouts, the same ones for the same seed and other ones for another seed,
    each with a ``bucket`` among ``buckets()`` and a distinct ``seed``; with ``count`` a multiple of the number
    of buckets every bucket gets its share (so per-bucket success rates have equal sample sizes)."""
    buckets = tuple(suite.buckets())
    for task in suite.tasks():
        n = 2 * len(buckets)
        a, b, c = suite.layouts(task, n, 0), suite.layouts(task, n, 0), suite.layouts(task, n, 1)
        ensure(len(a) == n, f"task {task!r}: layouts(count={n}) returned {len(a)}")
        ensure(a == b, f"task {task!r}: layouts with the same seed differ")
        ensure(a != c, f"task {task!r}: layouts with seeds 0 and 1 are equal")
        seeds = [lay.seed for lay in a]
        ensure(len(set(seeds)) == n, f"task {task!r}: layout seeds repeat ({seeds})")
        for lay in a:
            ensure(lay.bucket in buckets, f"task {task!r}: layout bucket {lay.bucket!r} not in {buckets}")
        if n % len(buckets) == 0:
            counts = {bk: sum(lay.bucket == bk for lay in a) for bk in buckets}
            ensure(len(set(counts.values())) == 1, f"task {task!r}: buckets are unevenly filled {counts}")


@check("task_suite")
def check_task_suite_reference_actor_names(suite) -> None:
    """An unknown reference actor name is refused with an error naming the known ones."""
    task = next(iter(suite.tasks()))
    lay = suite.layouts(task, 1, 0)
    try:
        suite.rollout("no_such_actor", task, lay)
    except (ValueError, KeyError) as exc:
        for name in suite.reference_actors:
            ensure(name in str(exc), f"the error should list the reference actors, got: {exc}")
        return
    ensure(False, "rollout('no_such_actor') did not raise")
