"""A flow policy told the scene in its state: does the GR00T head act well when it knows where things are?

The fourth round of issue #22 found that ridge regression of the demonstrations' actions on five layout numbers
(carton x, y, z, goal x, y) succeeds in closed loop (87 % / 59 % at the true layout, 61 % / 31 % at the layout a
first-frame image probe reads off the camera), while every ``gr00t_flow`` policy scored 0 %. Offline, the flow
head given the image and the clock (``clock_s``) is less precise than the ridge on every action group. This study
gives the flow head the ridge's inputs in low-dimensional form: a copy of the demonstrations whose
``observation.state`` is the layout (five numbers, constant per episode) and the episode clock, so the head's
state encoder sees the scene directly instead of finding it in image tokens.

    python benchmarks/scene_policy.py derive runs/task_demos runs/task_demos_scene
    python benchmarks/task_policy.py --dataset runs/task_demos_scene --clock 9 --keypoints 4 \
        --vision-from runs/vision_probe_goal.safetensors --steps 6000 --work runs/tp_scene \
        --out benchmarks/results/task_policy_scene.json
    python benchmarks/scene_policy.py evaluate runs/tp_scene/seed0/checkpoint --episodes-per-cell 10

``evaluate`` runs it in closed loop on the unseen layouts of ``closed_loop.py`` with the state filled two ways:
``oracle`` (the true layout) and ``camera`` (the layout that ``layout_replay.py``'s first-frame probe reads off the
head camera at frame 0, kept for the episode); the images and the clock are the policy's own. Writes
``benchmarks/results/scene_policy.json``.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import sys
import time
from pathlib import Path

os.environ.setdefault("HF_HUB_OFFLINE", "1")
os.environ.setdefault("MUJOCO_GL", "egl")
sys.path.insert(0, str(Path(__file__).resolve().parent))

import numpy as np  # noqa: E402
from _results import write_json  # noqa: E402
from layout_replay import demonstrations, probe_split, score_actors, train_probe  # noqa: E402

from trajbooster_g1.tasksuite.layout import SCENE_NAMES, TaskLayout  # noqa: E402

RESULTS = Path(__file__).resolve().parent / "results"
STATS = ("min", "max", "mean", "std", "q01", "q10", "q50", "q90", "q99")


def _stats(x: np.ndarray) -> dict[str, list[float]]:
    qs = {f"q{q:02d}": np.quantile(x, q / 100, axis=0) for q in (1, 10, 50, 90, 99)}
    out = {"min": x.min(0), "max": x.max(0), "mean": x.mean(0), "std": x.std(0), **qs}
    return {k: np.asarray(v, float).tolist() for k, v in out.items()}


def derive(src: Path, dst: Path, as_column: bool = False) -> None:
    """Copy the LeRobot dataset ``src`` to ``dst`` with ``observation.state`` replaced by each episode's layout
    features (:data:`SCENE_NAMES`, m), or with ``as_column`` the state kept and the layout added as
    ``observation.scene`` (what ``trajbooster g1-make-task-demos`` now writes, for ``gr00t_flow``'s
    ``scene_key``); videos are linked, not copied."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    if dst.exists():
        sys.exit(f"scene_policy: {dst} exists; remove it first")
    key = "observation.scene" if as_column else "observation.state"
    layouts = json.loads((src / "meta" / "g1_task_layouts.json").read_text())["layouts"]
    manifest = json.loads((src / "meta" / "trajbooster_episodes.json").read_text())
    scene = np.array([TaskLayout(**layouts[r["episode_id"]]).scene for r in manifest], np.float32)  # (E, 5) by index
    dst.mkdir(parents=True)
    (dst / "videos").symlink_to((src / "videos").resolve(), target_is_directory=True)
    shutil.copytree(src / "meta", dst / "meta")
    rows = []
    for f in sorted((src / "data").rglob("*.parquet")):
        t = pq.read_table(f)
        ep = t.column("episode_index").to_numpy()
        rows.append(scene[ep])
        col = pa.FixedSizeListArray.from_arrays(pa.array(scene[ep].reshape(-1), pa.float32()), len(SCENE_NAMES))
        t = t.append_column(key, col) if as_column else t.set_column(t.schema.get_field_index(key), key, col)
        out = dst / f.relative_to(src)
        out.parent.mkdir(parents=True, exist_ok=True)
        pq.write_table(t.replace_schema_metadata(None), out)
    allrows = np.concatenate(rows)
    info = json.loads((dst / "meta" / "info.json").read_text())
    info["features"][key] = {"dtype": "float32", "shape": [len(SCENE_NAMES)], "names": list(SCENE_NAMES)}
    (dst / "meta" / "info.json").write_text(json.dumps(info, indent=4))
    stats = json.loads((dst / "meta" / "stats.json").read_text())
    stats[key] = {**_stats(allrows), "count": [len(allrows)]}
    (dst / "meta" / "stats.json").write_text(json.dumps(stats, indent=4))
    if not as_column:
        mod = json.loads((dst / "meta" / "modality.json").read_text())
        mod["state"] = {"scene": {"start": 0, "end": len(SCENE_NAMES), "absolute": True, "dtype": "float32",
                                  "original_key": "observation.state"}}
        (dst / "meta" / "modality.json").write_text(json.dumps(mod, indent=1))
    for f in sorted((dst / "meta" / "episodes").rglob("*.parquet")):
        t = pq.read_table(f)
        ep = t.column("episode_index").to_numpy()
        for k in STATS:
            name = f"stats/{key}/{k}"
            vals = scene[ep] if k != "std" else np.zeros_like(scene[ep])
            col = pa.array([list(map(float, v)) for v in vals], pa.list_(pa.float64()))
            t = t.append_column(name, col) if as_column else t.set_column(t.schema.get_field_index(name), name, col)
        if as_column:
            t = t.append_column(f"stats/{key}/count", pa.array([[int(n)] for n in
                                                                t.column("length").to_numpy()], pa.list_(pa.int64())))
        pq.write_table(t.replace_schema_metadata(None), f)
    print(f"wrote {dst}: {len(allrows)} frames of {len(scene)} episodes, {key} = {', '.join(SCENE_NAMES)}")


class SceneStateActor:
    """A policy actor whose ``observation.state`` is a layout estimate made once, at the first query.

    Args:
        actor: The policy's actor (:class:`~trajbooster.core.closed_loop.PolicyActor`), for a ``gr00t_flow``
            policy trained on a :func:`derive` dataset.
        scene: ``observation -> (N, 5)`` layout features (m), called at the first query only.
    """

    state_names = None   # the rollout's full state is read and discarded

    def __init__(self, actor, scene):
        self.actor, self.scene, self.estimate = actor, scene, None

    @property
    def action_names(self):
        return self.actor.action_names

    def __call__(self, observation) -> np.ndarray:
        if self.estimate is None:
            self.estimate = np.asarray(self.scene(observation), np.float32)
        return self.actor({**observation, "observation.state": self.estimate})


def evaluate(args) -> None:
    from trajbooster.core.cli import progress_display
    from trajbooster.core.closed_loop import PolicyActor
    from trajbooster.core.plugins import get_registry

    t0 = time.perf_counter()
    reg = get_registry()
    suite = reg.create("task_suite", {"type": "g1_tasks"})
    c = suite.config
    policy = reg.create("policy", {"type": "gr00t_flow"})
    policy.load(args.checkpoint)
    if args.euler_steps:
        policy.config = policy.config.model_copy(update={"num_inference_steps": args.euler_steps})
        policy.model.head.num_inference_timesteps = args.euler_steps
    res: dict = {"settings": {**{k: str(v) if isinstance(v, Path) else v for k, v in vars(args).items()},
                              "command": " ".join(["python", "benchmarks/scene_policy.py", *sys.argv[1:]])},
                 "actors": {}, "episodes": {}}
    names = args.actors.split(",")
    predict = None
    if "camera" in names:
        with progress_display():
            demos = demonstrations(args.work, args.train_per_task, args.seed, c.image_size)
        feats = np.stack([lay.scene for lay in demos["layouts"]])
        test, train = probe_split(len(feats), args.seed)
        predict, mae = train_probe(demos["frame0"], feats, train, test, 64, args.probe_steps, args.seed)
        res["probe_heldout_mae_cm"] = dict(zip(SCENE_NAMES, (100 * mae).round(2).tolist(), strict=True))
        print("probe held-out MAE, cm:", res["probe_heldout_mae_cm"])

    def make_actor(name: str, part):
        if name == "oracle":
            scene = lambda ob: np.stack([lay.scene for lay in part])  # noqa: E731
        else:
            scene = lambda ob: predict(np.asarray(ob[f"observation.images.{c.camera_key}"]))  # noqa: E731
        return SceneStateActor(PolicyActor(policy, samples=args.samples), scene)

    score_actors(suite, names, make_actor, args.episodes_per_cell, args.seed, res)
    res["settings"]["wall_s"] = time.perf_counter() - t0
    write_json(res, args.out)
    print(f"wrote {args.out}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = ap.add_subparsers(dest="cmd", required=True)
    d = sub.add_parser("derive", help="copy a g1-make-task-demos dataset with the layout as its state")
    d.add_argument("src", type=Path)
    d.add_argument("dst", type=Path)
    d.add_argument("--as-column", action="store_true", help="keep the state; add the layout as observation.scene")
    e = sub.add_parser("evaluate", help="closed loop with the state from the true layout or the camera probe")
    e.add_argument("checkpoint", type=Path)
    e.add_argument("--episodes-per-cell", type=int, default=10)
    e.add_argument("--seed", type=int, default=0)
    e.add_argument("--actors", default="oracle,camera")
    e.add_argument("--samples", type=int, default=1, help="execute the mean of this many sampled chunks (seeds)")
    e.add_argument("--euler-steps", type=int, default=0, help="denoising steps at inference (0: the checkpoint's)")
    e.add_argument("--train-per-task", type=int, default=150, help="layout_replay.py's demonstrations (the probe's)")
    e.add_argument("--probe-steps", type=int, default=1500)
    e.add_argument("--work", type=Path, default=Path("runs/layout_replay"), help="layout_replay.py's cache")
    e.add_argument("--out", type=Path, default=RESULTS / "scene_policy.json")
    args = ap.parse_args()
    if args.cmd == "derive":
        derive(args.src, args.dst, args.as_column)
    else:
        evaluate(args)


if __name__ == "__main__":
    main()
