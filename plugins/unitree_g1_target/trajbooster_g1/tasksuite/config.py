"""Settings of the G1 task suite (imported at plugin registration; the suite itself loads when built)."""

from __future__ import annotations

from typing import Any, Literal

from pydantic import Field

from trajbooster.core.config import ComponentConfig


class G1TasksConfig(ComponentConfig):
    """Settings of the G1 task suite."""

    type: Literal["g1_tasks"] = "g1_tasks"
    image_size: int = Field(128, ge=16, description="head-camera frame size (px, square); the demonstrations' size")
    camera_key: str = Field("ego_view", description="camera name in the policy's observation keys "
                                                    "(observation.images.<camera_key>), as the exporter wrote it")
    execute: int = Field(8, ge=1, description="chunk rows played before the actor is asked again (frames); "
                                              "half a 16-frame chunk, as GR00T deployments do")
    extra_time: float = Field(1.5, ge=0, description="seconds an actor gets beyond the scripted episode's length")
    duration_s: float | None = Field(None, gt=0, description="fixed episode length for actors (s); None: the "
                                                             "scripted length plus extra_time")
    batch: int = Field(8, ge=1, description="environments simulated side by side")
    fps: float = Field(30.0, gt=0, description="frame rate of the actions and the demonstrations (Hz)")
    retarget: dict[str, Any] = Field(default_factory=dict,
                                     description="overrides of the demonstrator's g1_hierarchical settings")
