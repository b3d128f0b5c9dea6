"""A small correct task suite (a point mass pushed to a goal, physics-free) and broken variants of it."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

from tests.broken import Broken
from trajbooster.core.config import ComponentConfig
from trajbooster.core.interfaces import TaskSuite
from trajbooster.core.types import TaskOutcome


class ToySuiteConfig(ComponentConfig):
    type: Literal["toy_suite"] = "toy_suite"


@dataclass(frozen=True)
class ToyLayout:
    seed: int
    goal: float
    bucket: str


class ToySuite(TaskSuite):
    """Reach a goal on a line: the actor's chunk rows are positions; success when within 0.05 of the goal."""

    reference_actors = ("oracle",)

    def tasks(self) -> dict[str, str]:
        return {"reach": "Move to the goal"}

    def buckets(self) -> tuple[str, ...]:
        return ("near", "far")

    def layouts(self, task: str, count: int, seed: int) -> list[ToyLayout]:
        out = []
        for i in range(count):
            bucket = self.buckets()[i % 2]
            rng = np.random.default_rng([seed, i])
            goal = float(rng.uniform(0.1, 0.5) if bucket == "near" else rng.uniform(0.5, 1.0))
            out.append(ToyLayout(seed * 1000 + i, goal, bucket))
        return out

    def rollout(self, actor, task, layouts, video=0):
        if isinstance(actor, str) and actor not in self.reference_actors:
            raise ValueError(f"unknown reference actor {actor!r}; this suite has {list(self.reference_actors)}")
        out = []
        for lay in layouts:
            if actor == "oracle":
                pos = lay.goal
            else:
                obs = {"observation.state": np.zeros((1, 1), np.float32), "task": [self.tasks()[task]],
                       "frame_index": np.zeros(1, np.int64)}
                pos = float(np.asarray(actor(obs))[0, -1, 0])
            ok = abs(pos - lay.goal) < 0.05
            out.append(TaskOutcome(task, str(lay.seed), lay.bucket, ok, False, 0.0 if ok else None, 1.0))
        return out


class EmptyInstruction(ToySuite):
    def tasks(self) -> dict[str, str]:
        return {"reach": " "}


class UnseededLayouts(ToySuite):
    def layouts(self, task, count, seed):
        got = super().layouts(task, count, seed)
        return [ToyLayout(lay.seed, lay.goal + float(np.random.uniform(0, 1e-3)), lay.bucket) for lay in got]


class SilentActorName(ToySuite):
    def rollout(self, actor, task, layouts, video=0):
        if isinstance(actor, str) and actor not in self.reference_actors:
            return []
        return super().rollout(actor, task, layouts, video)


REFERENCE = lambda: ToySuite(ToySuiteConfig())  # noqa: E731
BROKEN = [
    Broken("check_task_suite_tasks", "blank instruction", lambda: EmptyInstruction(ToySuiteConfig())),
    Broken("check_task_suite_layouts", "layouts not fixed by the seed", lambda: UnseededLayouts(ToySuiteConfig())),
    Broken("check_task_suite_reference_actor_names", "unknown actor name ignored",
           lambda: SilentActorName(ToySuiteConfig())),
]
