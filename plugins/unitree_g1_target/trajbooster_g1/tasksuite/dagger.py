"""Corrective demonstrations (DAgger): a policy's own states, labelled with the demonstration's actions.

A policy trained only on demonstrations sees only states the demonstrator visited. In closed loop its first
error takes it to states no demonstration covers, and there the joint state no longer says where the carton
is, so only the image can. DAgger (Ross, Gordon and Bagnell, 2011) runs the policy, asks an expert what it
should have done in the states the policy reached, and trains on the union of both.

The expert is the scripted demonstration of the same layout, read by time: the label of frame ``f`` is the
demonstration's action row ``f`` (so a chunk from ``f`` is the demonstration's rows ``f..f+H``). The actions
are absolute joint targets and base commands, so this label pulls the joints from wherever the policy took
them back onto the demonstrated motion at the same phase. A corrective episode is the rollout's head-camera
frames and states up to a fall (after it nothing the robot does is a demonstration) or the demonstration's
end, whichever comes first.

The corrective episodes are written as a LeRobot dataset, then joined after the demonstrations with
LeRobot's own ``aggregate_datasets`` (no re-encoding of the demonstrations' video); the sidecar
:data:`DAGGER_FILE` says where the corrective episodes begin, so held-out splits take demonstrations only.
"""

from __future__ import annotations

import json
import shutil
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from trajbooster.core import progress
from trajbooster.core.config import ExportConfig
from trajbooster.core.errors import EpisodeError
from trajbooster.core.exporter import write_lerobot_dataset
from trajbooster.core.types import TargetEpisode
from trajbooster.core.video import ArrayVideo
from trajbooster_g1.tasksuite.dataset import LAYOUTS_FILE
from trajbooster_g1.tasksuite.layout import SCENE_NAMES, TaskLayout
from trajbooster_g1.tasksuite.rollout import ACTION_LAYOUT, STATE_LAYOUT, Rollout

DAGGER_FILE = "meta/trajbooster_dagger.json"
"""Sidecar of a DAgger dataset: ``demo_episodes`` (the corrective episodes start at this index), the
demonstration dataset, the round, the demonstration episodes rolled out, and per corrective episode its frames
and whether the policy fell or succeeded (with totals)."""


def read_demos(root: Path) -> list[dict[str, Any]]:
    """Every episode of a ``g1-make-task-demos`` dataset: ``index``, ``episode_id``, ``layout``, ``action``
    ``(T, A)`` and ``fps``, in episode order.

    Raises:
        EpisodeError: the dataset lacks its layouts sidecar or an episode's layout, naming the file and episode.
    """
    import pyarrow.parquet as pq

    root = Path(root)
    info = json.loads((root / "meta" / "info.json").read_text())
    side = root / LAYOUTS_FILE
    if not side.is_file():
        raise EpisodeError("not a g1-make-task-demos dataset: its layouts sidecar is missing", file=str(side))
    layouts = json.loads(side.read_text())["layouts"]
    manifest = json.loads((root / "meta" / "trajbooster_episodes.json").read_text())
    table = pq.read_table(root / "data", columns=["episode_index", "frame_index", "action"]).to_pandas()
    out = []
    for index, (rec, (_, rows)) in enumerate(zip(manifest, table.groupby("episode_index", sort=True), strict=True)):
        eid = rec["episode_id"]
        if eid not in layouts:
            raise EpisodeError("episode has no layout in the sidecar", file=str(side), episode=eid, field="layouts")
        rows = rows.sort_values("frame_index")
        out.append({"index": index, "episode_id": eid, "layout": TaskLayout(**layouts[eid]),
                    "action": np.stack(rows["action"].to_numpy()).astype(np.float32), "fps": float(info["fps"])})
    return out


def corrective_episode(demo: dict[str, Any], frames: np.ndarray, states: np.ndarray, stop: int,
                       round_id: int = 1) -> TargetEpisode:
    """A corrective TargetEpisode: the rollout's ``frames`` and ``states`` up to ``stop``, labelled with the
    demonstration's action rows at the same frames.

    Wrist targets and errors are not defined for it (its label is a joint action, not a wrist target):
    ``ee_*`` are NaN and the errors 0, which the manifest reports as such.
    """
    act = demo["action"]
    t = int(min(stop, len(act), len(states), len(frames)))
    if t < 2:
        raise EpisodeError(f"rollout stopped after {t} frame(s)", episode=demo["episode_id"], field="frames")
    nan = np.full((t, 2, 3), np.nan)
    eid = f"{demo['episode_id']}_dagger{round_id}"
    return TargetEpisode(
        episode_id=eid, task_id=f"g1_{demo['layout'].task}", instruction=demo["layout"].instruction,
        fps=demo["fps"], timestamps=np.arange(t) / demo["fps"], state=states[:t].astype(np.float32),
        action=act[:t], state_layout=STATE_LAYOUT, action_layout=ACTION_LAYOUT, ee_target_pos=nan,
        ee_target_quat=np.full((t, 2, 4), np.nan), ee_pos=nan, ee_quat=np.full((t, 2, 4), np.nan),
        pos_err=np.zeros((t, 2)), rot_err=np.zeros((t, 2)), valid=np.ones(t, bool),
        cameras={"head": ArrayVideo(np.ascontiguousarray(frames[:t]), f"{eid}/head")},
        extras={"scene": demo["layout"].scene})


def collect(actor: Any, demos: Sequence[dict[str, Any]], suite: Any, summary: dict[str, Any],
            round_id: int = 1) -> Iterator[TargetEpisode]:
    """Roll ``actor`` out on the demonstrations' layouts, ``suite.config.batch`` at a time, and yield the
    labelled episodes as each batch finishes (one batch's frames in memory).

    ``summary`` is filled as it goes: per episode the frames kept, whether it fell or succeeded; totals.
    """
    c = suite.config
    rollout = Rollout(suite.model, c.image_size, c.camera_key, c.execute, c.fps)
    summary.update({"episodes": {}, "fell": 0, "succeeded": 0, "frames": 0})
    with progress.task("rolling out the policy on demonstration layouts", total=len(demos)) as bar:
        for s in range(0, len(demos), c.batch):
            part = list(demos[s:s + c.batch])
            duration = max(len(d["action"]) for d in part) / c.fps
            outcomes = rollout.run(actor, [d["layout"] for d in part], duration, record=True)
            for d, o, st, stop in zip(part, outcomes, rollout.states, rollout.stopped, strict=True):
                ep = corrective_episode(d, o.frames, st, int(stop), round_id)
                summary["episodes"][ep.episode_id] = {"frames": ep.num_frames, "fell": bool(o.fell),
                                                      "success": bool(o.success)}
                summary["fell"] += int(o.fell)
                summary["succeeded"] += int(o.success)
                summary["frames"] += ep.num_frames
                yield ep
            bar.advance(len(part))


def make_dagger_dataset(demos_root: Path, actor: Any, out: Path, episodes: Sequence[int] | None = None,
                        suite: Any = None, round_id: int = 1, registry: Any = None) -> dict[str, Any]:
    """Demonstrations plus the actor's corrective episodes on the layouts of ``episodes``, as one dataset.

    Args:
        demos_root: A ``g1-make-task-demos`` dataset.
        actor: The policy as an actor (:class:`trajbooster.core.closed_loop.PolicyActor`).
        out: The joined dataset (replaced if it exists); the corrective episodes alone go to
            ``<out>.corrective``.
        episodes: Demonstration episode indices whose layouts are rolled out (the policy's training episodes;
            never held-out ones). None: all.
        suite: The ``g1_tasks`` suite (built with defaults if None).
        round_id: DAgger round, in the corrective episodes' ids.

    Returns:
        The sidecar's content (also written to :data:`DAGGER_FILE`).
    """
    from lerobot.datasets.aggregate import aggregate_datasets

    from trajbooster.core.plugins import get_registry

    reg = registry or get_registry()
    suite = suite or reg.create("task_suite", {"type": "g1_tasks"})
    demos_root, out = Path(demos_root), Path(out)
    demos = read_demos(demos_root)
    if episodes is not None:
        keep = set(int(e) for e in episodes)
        demos = [d for d in demos if d["index"] in keep]
    summary: dict[str, Any] = {}
    info = json.loads((demos_root / "meta" / "info.json").read_text())
    size = tuple(info["features"]["observation.images.ego_view"]["shape"][:2])
    corrective = out.with_name(out.name + ".corrective")
    # the corrective episodes carry the scene column when the demonstrations do (older datasets lack it), so that
    # the two datasets have the same features and aggregate
    extras = {"scene": list(SCENE_NAMES)} if "observation.scene" in info["features"] else {}
    cfg = ExportConfig(repo_id="trajbooster/g1_task_corrective", cameras={"head": "ego_view"}, image_size=size,
                       robot_type=info.get("robot_type") or "unitree_g1", observation_extras=extras)
    write_lerobot_dataset(collect(actor, demos, suite, summary, round_id), corrective, cfg)
    if out.exists():
        shutil.rmtree(out)
    aggregate_datasets(["demos", "corrective"], "trajbooster/g1_task_dagger", roots=[demos_root, corrective],
                       aggr_root=out)
    for name in ("modality.json", LAYOUTS_FILE.split("/")[-1]):
        shutil.copy(demos_root / "meta" / name, out / "meta" / name)
    manifest = [*json.loads((demos_root / "meta" / "trajbooster_episodes.json").read_text()),
                *json.loads((corrective / "meta" / "trajbooster_episodes.json").read_text())]
    (out / "meta" / "trajbooster_episodes.json").write_text(json.dumps(manifest, indent=1))
    side = {"demo_episodes": int(info["total_episodes"]), "demonstrations": str(demos_root), "round": round_id,
            "rolled_out": [d["index"] for d in demos], **summary}
    (out / DAGGER_FILE).write_text(json.dumps(side, indent=1))
    return side
