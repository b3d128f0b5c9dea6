"""Layout-conditioned replay in the G1 task suite: how far does knowing the scene get, and can the camera tell it?

Issue #22's flow-matching policies score 0 % in closed loop although their image encoder can localise the
carton to about 2 cm from the first frame (``benchmarks/frame0_probe.py``). This study separates the two halves
of the problem, with the simplest models instead of the policy. The scripted demonstrator's keyframe times do
not depend on the layout, so its demonstrations are time-aligned and every frame's action is a smooth function
of where the carton and the goal are. Actors, all on the same unseen layouts as ``benchmarks/closed_loop.py``:

- ``nearest`` (oracle): the demonstration of the nearest training layout (same task and hand), replayed.
- ``ridge`` (oracle): per task and hand, a ridge regression of every frame's action on the carton's start and
  the goal's position, evaluated at the true layout and replayed.
- ``probe``: ``ridge`` at the layout that the policy's image encoder (``gr00t_flow``'s ``small`` backbone with a
  linear read-out, trained here on the training demonstrations' first frames) reads off the head camera's
  first frame. It sees only the camera image; the state is not read.

The oracles bound what interpolating the demonstrations can give when the scene is known exactly; ``probe``
is what a camera-only estimate of the scene gives on top of that. All are open loop after frame 0.

    python benchmarks/layout_replay.py --train-per-task 150 --episodes-per-cell 10

The demonstrations (physics only, plus each one's first frame) are cached in ``--work``; writes
``benchmarks/results/layout_replay.json``.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

os.environ.setdefault("HF_HUB_OFFLINE", "1")
os.environ.setdefault("MUJOCO_GL", "egl")
sys.path.insert(0, str(Path(__file__).resolve().parent))

import numpy as np  # noqa: E402
from _results import write_json  # noqa: E402

from trajbooster_g1.tasksuite.layout import SCENE_NAMES  # noqa: E402

RESULTS = Path(__file__).resolve().parent / "results"


def demonstrations(work: Path, per_task: int, seed: int, image_size: int) -> dict:
    """The scripted demonstrator's successful training episodes: actions, layouts and first frames (cached)."""
    import mujoco

    from trajbooster.core import progress
    from trajbooster.core.plugins import get_registry
    from trajbooster_g1.demos.scene import HEAD_CAMERA
    from trajbooster_g1.tasksuite.demonstrator import demonstrate, make_model, render_frames
    from trajbooster_g1.tasksuite.layout import TASKS, TaskLayout, draw_layouts
    from trajbooster_g1.tasksuite.scene import task_model

    cache = work / f"demos_{per_task}_{seed}_{image_size}.npz"
    if cache.is_file():
        z = np.load(cache, allow_pickle=False)
        lays = [TaskLayout(**d) for d in json.loads(str(z["layouts"]))]
        return {"layouts": lays, "actions": [z[f"a{i}"] for i in range(len(lays))], "frame0": z["frame0"],
                "tried": int(z["tried"])}
    reg = get_registry()
    model = make_model(reg)
    hands = reg.create("ee_mapper", {"type": "dex3"})
    todo = [lay for t in TASKS for lay in draw_layouts(t, per_task, seed, "train")]
    kept = []
    with progress.task("demonstrating in physics", total=len(todo)) as bar:
        for s in range(0, len(todo), 8):
            kept += [r for r in demonstrate(todo[s:s + 8], model, hands) if r.judgement.success]
            bar.advance(len(todo[s:s + 8]))
    renderer = mujoco.Renderer(task_model((image_size, image_size)), image_size, image_size)
    frame0 = np.stack([render_frames(r, renderer, HEAD_CAMERA, np.zeros(1))[0] for r in kept])
    renderer.close()
    work.mkdir(parents=True, exist_ok=True)
    arrays = {f"a{i}": r.episode.action.astype(np.float32) for i, r in enumerate(kept)}
    np.savez(cache, layouts=json.dumps([r.layout.to_dict() for r in kept]), frame0=frame0, tried=len(todo), **arrays)
    return {"layouts": [r.layout for r in kept], "actions": [r.episode.action for r in kept], "frame0": frame0,
            "tried": len(todo)}


def pad_to(a: np.ndarray, length: int) -> np.ndarray:
    """``a`` ``(T, A)`` cut or extended (last row held) to ``length`` rows."""
    return a[np.minimum(np.arange(length), len(a) - 1)]


class LayoutModels:
    """Per ``(task, hand)``: the training layouts' features and action trajectories, with a ridge fit.

    Args:
        layouts, actions: The training demonstrations.
        ridge: Ridge penalty on the standardised features (the demonstrations span +-5-7 cm per feature, so
            a small penalty only guards against near-collinear columns).
    """

    def __init__(self, layouts, actions, ridge: float = 1e-3):
        self.groups: dict[tuple[str, int], dict] = {}
        for key in sorted({(lay.task, lay.hand) for lay in layouts}):
            idx = [i for i, lay in enumerate(layouts) if (lay.task, lay.hand) == key]
            length = max(len(actions[i]) for i in idx)
            y = np.stack([pad_to(actions[i], length) for i in idx])           # (n, T, A)
            f = np.stack([layouts[i].scene for i in idx])          # (n, 5)
            mu, sd = f.mean(0), f.std(0) + 1e-9
            x = np.c_[np.ones(len(idx)), (f - mu) / sd]
            reg = ridge * np.eye(x.shape[1])
            reg[0, 0] = 0.0
            w = np.linalg.solve(x.T @ x + reg, x.T @ y.reshape(len(idx), -1))  # (6, T*A)
            self.groups[key] = {"f": f, "y": y, "mu": mu, "sd": sd, "w": w}

    def ridge(self, task: str, hand: int, feat: np.ndarray) -> np.ndarray:
        g = self.groups[(task, hand)]
        x = np.r_[1.0, (feat - g["mu"]) / g["sd"]]
        return (x @ g["w"]).reshape(g["y"].shape[1:]).astype(np.float32)

    def nearest(self, task: str, hand: int, feat: np.ndarray) -> np.ndarray:
        g = self.groups[(task, hand)]
        return g["y"][int(np.argmin(((g["f"] - feat) ** 2).sum(1)))].astype(np.float32)


class ReplayActor:
    """Replays one action trajectory per environment (rows from the observation's ``frame_index``).

    ``plan(observation)`` gives the trajectories at the first query (e.g. from the first camera image); later
    queries replay them. Blind to the state."""

    state_names = None

    def __init__(self, plan, action_names, horizon: int = 16):
        self.plan, self.action_names, self.horizon, self.trajectories = plan, tuple(action_names), horizon, None

    def __call__(self, observation) -> np.ndarray:
        if self.trajectories is None:
            self.trajectories = self.plan(observation)
        frames = np.asarray(observation["frame_index"])
        return np.stack([t[np.minimum(int(k) + np.arange(self.horizon), len(t) - 1)]
                         for t, k in zip(self.trajectories, frames, strict=True)])


def train_probe(frame0: np.ndarray, feats: np.ndarray, train: np.ndarray, test: np.ndarray, image: int,
                steps: int, seed: int):
    """The ``small`` backbone's image encoder (4 keypoint tokens) plus a linear read-out, regressing the layout
    features from first frames; returns ``(predict(uint8 images) -> (N, 5) m, held-out MAE per feature, m)``."""
    import torch
    from torch import nn

    from trajbooster.core.plugins import get_registry
    from trajbooster_gr00t.augment import ImageTransform

    torch.manual_seed(seed)
    to_policy = ImageTransform((image, image), train=False)

    def prepare(imgs: np.ndarray) -> torch.Tensor:
        return to_policy(torch.from_numpy(np.ascontiguousarray(imgs)).permute(0, 3, 1, 2).float() / 255.0)

    x = prepare(frame0)
    y = torch.tensor(feats, dtype=torch.float32)
    policy = get_registry().create("policy", {"type": "gr00t_flow", "image_size": [image, image],
                                              "backbone": {"type": "small", "keypoints": 4}})
    vision = policy.build_model().backbone.vision
    head = nn.Linear(vision.proj.out_features, y.shape[1])
    mean, std = y[train].mean(0), y[train].std(0)
    opt = torch.optim.AdamW([*vision.parameters(), *head.parameters()], lr=1e-3, weight_decay=1e-4)

    def forward(imgs: torch.Tensor) -> torch.Tensor:
        return head(vision(imgs[:, None]).mean(1)) * std + mean

    xt = torch.tensor(train)
    for _ in range(steps):
        b = xt[torch.randint(len(xt), (32,))]
        loss = (((forward(x[b]) - y[b]) / std) ** 2).mean()
        opt.zero_grad()
        loss.backward()
        opt.step()
    vision.eval()
    with torch.no_grad():
        mae = (forward(x[torch.tensor(test)]) - y[test]).abs().mean(0).numpy()

    def predict(imgs: np.ndarray) -> np.ndarray:
        with torch.no_grad():
            return forward(prepare(imgs)).numpy().astype(float)
    return predict, mae


def probe_split(n: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """``(test, train)`` sorted indices of ``n`` demonstrations: a seeded random tenth is held out for the probe."""
    order = np.random.default_rng(seed).permutation(n)
    return np.sort(order[: n // 10]), np.sort(order[n // 10:])


def score_actors(suite, names, make_actor, episodes_per_cell: int, seed: int, res: dict) -> None:
    """Run each named actor on the suite's unseen layouts (``episodes_per_cell`` per task and height bucket, seeded
    as ``closed_loop.py``) and store its summary and episodes under ``res["actors"]`` and ``res["episodes"]``.

    Args:
        make_actor: ``(name, layouts) -> actor`` for one batch of layouts.
    """
    from trajbooster.core import progress
    from trajbooster.core.cli import progress_display
    from trajbooster.core.closed_loop import summarize
    from trajbooster_g1.tasksuite.rollout import Rollout

    c = suite.config
    evaluation = {t: suite.layouts(t, episodes_per_cell * len(suite.buckets()), seed) for t in suite.tasks()}
    roll = Rollout(suite.model, c.image_size, c.camera_key, c.execute, c.fps)
    for name in names:
        outcomes = []
        with progress_display(), progress.task(f"closed loop: {name}",
                                               total=sum(len(v) for v in evaluation.values())) as bar:
            for task, layouts in evaluation.items():
                for s in range(0, len(layouts), c.batch):
                    part = layouts[s:s + c.batch]
                    outcomes += roll.run(make_actor(name, part), part, suite.duration(task))
                    bar.advance(len(part))
        res["actors"][name] = summarize(outcomes, suite.buckets())
        res["episodes"][name] = [{"task": o.task, "layout": o.layout_id, "bucket": o.bucket, "success": o.success,
                                  "fell": o.fell, **dict(o.info)} for o in outcomes]
        print(f"{name:8} " + "  ".join(f"{t}: {100 * v['all']['success_rate']:.0f}% ({v['all']['falls']} falls; "
                                       + " ".join(f"{100 * v[b]['success_rate']:.0f}" for b in suite.buckets()) + ")"
                                       for t, v in res["actors"][name].items()), flush=True)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--train-per-task", type=int, default=150, help="training layouts demonstrated per task")
    ap.add_argument("--episodes-per-cell", type=int, default=10, help="evaluation episodes per task and height bucket")
    ap.add_argument("--seed", type=int, default=0, help="training and evaluation layout seed")
    ap.add_argument("--probe-steps", type=int, default=1500)
    ap.add_argument("--image", type=int, default=64, help="the probe's image size (px), the policy's")
    ap.add_argument("--actors", default="nearest,ridge,probe")
    ap.add_argument("--work", type=Path, default=Path("runs/layout_replay"))
    ap.add_argument("--out", type=Path, default=RESULTS / "layout_replay.json")
    args = ap.parse_args()

    from trajbooster.core.cli import progress_display
    from trajbooster.core.plugins import get_registry
    from trajbooster_g1.tasksuite.rollout import ACTION_LAYOUT

    t0 = time.perf_counter()
    suite = get_registry().create("task_suite", {"type": "g1_tasks"})
    c = suite.config
    with progress_display():
        demos = demonstrations(args.work, args.train_per_task, args.seed, c.image_size)
    lays, acts = demos["layouts"], demos["actions"]
    models = LayoutModels(lays, acts)
    feats = np.stack([lay.scene for lay in lays])
    test, train = probe_split(len(lays), args.seed)
    res: dict = {"settings": {**{k: str(v) if isinstance(v, Path) else v for k, v in vars(args).items()},
                              "command": " ".join(["python", "benchmarks/layout_replay.py", *sys.argv[1:]])},
                 "demonstrations": {"tried": demos["tried"], "kept": len(lays)}, "actors": {}, "episodes": {}}
    names = args.actors.split(",")
    predict = None
    if "probe" in names:
        tp = time.perf_counter()
        predict, mae = train_probe(demos["frame0"], feats, train, test, args.image, args.probe_steps, args.seed)
        res["probe"] = {"heldout_mae_cm": dict(zip(SCENE_NAMES, (100 * mae).round(2).tolist(), strict=True)),
                        "heldout_episodes": len(test), "train_episodes": len(train),
                        "mean_baseline_mae_cm": dict(zip(SCENE_NAMES, (100 * np.abs(feats[test] - feats[train].mean(0))
                                                                    .mean(0)).round(2).tolist(), strict=True)),
                        "seconds": time.perf_counter() - tp}
        print("probe held-out MAE, cm:", res["probe"]["heldout_mae_cm"])

    def planner(name: str, part):
        if name in ("nearest", "ridge"):   # oracles: given the true layouts
            fit = getattr(models, name)
            return lambda ob: [fit(lay.task, lay.hand, lay.scene) for lay in part]
        tasks = {lay.instruction: lay.task for lay in part}

        def from_camera(ob):
            est = predict(np.asarray(ob[f"observation.images.{c.camera_key}"]))
            return [models.ridge(tasks[text], 0 if f[1] > 0 else 1, f) for text, f in zip(ob["task"], est, strict=True)]
        return from_camera

    score_actors(suite, names, lambda name, part: ReplayActor(planner(name, part), ACTION_LAYOUT.names),
                 args.episodes_per_cell, args.seed, res)
    res["settings"]["wall_s"] = time.perf_counter() - t0
    write_json(res, args.out)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
