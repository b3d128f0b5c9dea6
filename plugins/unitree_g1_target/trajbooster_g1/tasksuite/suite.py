"""Component ``g1_tasks``: the G1 physics task suite (:class:`~trajbooster.core.interfaces.TaskSuite`)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from trajbooster.core.interfaces import TaskSuite
from trajbooster.core.types import TaskOutcome
from trajbooster_g1.tasksuite.config import G1TasksConfig
from trajbooster_g1.tasksuite.layout import HEIGHT_BUCKETS, TASKS, TaskLayout, bucket_of, draw_layouts
from trajbooster_g1.tasksuite.script import nominal_duration


class G1Tasks(TaskSuite):
    """Pick and place at support heights 0.35-1.10 m and a hand-over, with colliding Dex-3 hands."""

    reference_actors = ("scripted",)
    capabilities = frozenset({"video"})

    def __init__(self, config: G1TasksConfig, registry=None):
        super().__init__(config)
        from trajbooster_g1.tasksuite.demonstrator import make_model

        self.registry = registry
        self.model = make_model(registry, config.retarget)
        self._hands = None

    @property
    def hands(self) -> Any:
        """The ``dex3`` closure mapper of the scripted demonstrator."""
        if self._hands is None:
            from trajbooster.core.plugins import get_registry

            self._hands = (self.registry or get_registry()).create("ee_mapper", {"type": "dex3"})
        return self._hands

    def tasks(self) -> dict[str, str]:
        return dict(TASKS)

    def buckets(self) -> tuple[str, ...]:
        return tuple(bucket_of(lo) for lo, _ in HEIGHT_BUCKETS)

    def layouts(self, task: str, count: int, seed: int) -> list[TaskLayout]:
        return draw_layouts(task, count, seed, "eval")

    def duration(self, task: str) -> float:
        """Seconds an actor gets: ``duration_s``, or the scripted episode's nominal length plus ``extra_time``."""
        if self.config.duration_s is not None:
            return float(self.config.duration_s)
        return nominal_duration(task) + self.config.extra_time

    def rollout(self, actor: Any, task: str, layouts: Sequence[TaskLayout], video: int = 0) -> list[TaskOutcome]:
        c = self.config
        out: list[TaskOutcome] = []
        for s in range(0, len(layouts), c.batch):
            part = list(layouts[s:s + c.batch])
            want = max(0, video - s)
            if actor == "scripted":
                out.extend(self._scripted(part, want))
            elif isinstance(actor, str):
                raise ValueError(f"unknown reference actor {actor!r}; this suite has {list(self.reference_actors)}")
            else:
                from trajbooster_g1.tasksuite.rollout import Rollout

                out.extend(Rollout(self.model, c.image_size, c.camera_key, c.execute, c.fps).run(
                    actor, part, self.duration(task), video=want))
        return out

    def _scripted(self, layouts: list[TaskLayout], video: int) -> list[TaskOutcome]:
        import mujoco
        import numpy as np

        from trajbooster_g1.demos.scene import HEAD_CAMERA
        from trajbooster_g1.tasksuite.demonstrator import demonstrate, render_frames
        from trajbooster_g1.tasksuite.scene import task_model

        c = self.config
        results = demonstrate(layouts, self.model, self.hands, fps=c.fps, batch=c.batch)
        renderer = mujoco.Renderer(task_model((c.image_size, c.image_size)), c.image_size, c.image_size) \
            if video else None
        out = []
        for i, r in enumerate(results):
            j = r.judgement
            frames = None
            if renderer is not None and i < video:
                frames = render_frames(r, renderer, HEAD_CAMERA, np.asarray(r.episode.timestamps))
            out.append(TaskOutcome(task=r.layout.task, layout_id=str(r.layout.seed), bucket=r.layout.bucket,
                                   success=j.success, fell=j.fell, time_to_success=j.time_to_success,
                                   duration=float(r.episode.timestamps[-1]),
                                   info={"goal_dist_m": j.goal_dist, "lifted": float(j.lifted),
                                         "closest_hand_m": r.closest_hand}, frames=frames))
        if renderer is not None:
            renderer.close()
        return out
