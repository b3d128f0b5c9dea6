"""Does a policy read its camera? Held-out chunk error with each frame's own image against another episode's.

For each checkpoint, at frames 0, 30 and 60 of every held-out episode of a task-demonstration dataset (the
``heldout_episodes`` of a ``benchmarks/task_policy.py`` result): the mean absolute error (rad) of the
predicted 16-step arm-joint chunk against the recorded one, once with the frame's own head-camera image and
once with the image of another held-out episode at the same frame (same state and instruction), beside the
error of the training episodes' mean chunk at that frame. At frame 0 every demonstration is in the same reset
state, so only the image can tell where the carton is: a policy whose error does not change when the image is
swapped does not use it. Writes ``benchmarks/results/policy_uses_vision.json``.

    python benchmarks/policy_uses_vision.py --dataset runs/task_demos \\
        --policy post_only=runs/tp/seed0/checkpoint:benchmarks/results/task_policy.json
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

os.environ.setdefault("HF_HUB_OFFLINE", "1")
sys.path.insert(0, str(Path(__file__).resolve().parent))

import numpy as np  # noqa: E402
from _results import write_json  # noqa: E402

FRAMES = (0, 30, 60)
ARM = slice(0, 14)   # the 14 arm joints lead the task demonstrations' action


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--dataset", type=Path, required=True)
    ap.add_argument("--policy", action="append", required=True, metavar="NAME=CHECKPOINT:RESULT_JSON")
    ap.add_argument("--out", type=Path, default=Path(__file__).resolve().parent / "results" / "policy_uses_vision.json")
    args = ap.parse_args()
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    from trajbooster.core.plugins import get_registry

    ds = LeRobotDataset(args.dataset.name, root=args.dataset, video_backend="pyav")
    start, length = ds.meta.episodes["dataset_from_index"], ds.meta.episodes["length"]

    def chunk(e: int, f0: int) -> np.ndarray:
        rows = [int(start[e]) + min(f0 + k, int(length[e]) - 1) for k in range(16)]
        return np.stack([ds.hf_dataset[r]["action"].numpy() for r in rows])

    def obs(item: dict, image_item: dict) -> dict:
        img = (image_item["observation.images.ego_view"].numpy().transpose(1, 2, 0) * 255).round().astype(np.uint8)
        return {"observation.state": item["observation.state"].numpy()[None], "task": [item["task"]],
                "observation.images.ego_view": img[None]}

    out: dict = {"dataset": str(args.dataset), "frames": list(FRAMES), "policies": {}}
    print(f"{'policy':12} {'frame':>5} {'own image':>10} {'other image':>12} {'train mean':>11}   (arm MAE, rad)")
    for spec in args.policy:
        name, _, rest = spec.partition("=")
        ckpt, _, result = rest.partition(":")
        settings = json.loads(Path(result).read_text())["settings"]
        test, train = settings["heldout_episodes"], settings["post_train"]["episodes"]
        pol = get_registry().create("policy", {"type": "gr00t_flow"})
        pol.load(Path(ckpt))
        rows = {}
        for f0 in FRAMES:
            mean = np.mean([chunk(e, f0) for e in train], axis=0)
            own, other, base = [], [], []
            for j, e in enumerate(test):
                item = ds[int(start[e]) + f0]
                swap = ds[int(start[test[(j + len(test) // 2) % len(test)]]) + f0]
                gt = chunk(e, f0)
                own.append(np.abs(pol.predict(obs(item, item), seed=0)[0] - gt)[:, ARM].mean())
                other.append(np.abs(pol.predict(obs(item, swap), seed=0)[0] - gt)[:, ARM].mean())
                base.append(np.abs(mean - gt)[:, ARM].mean())
            rows[str(f0)] = {"own_image": float(np.mean(own)), "other_image": float(np.mean(other)),
                             "train_mean_chunk": float(np.mean(base)), "episodes": len(test)}
            r = rows[str(f0)]
            print(f"{name:12} {f0:5d} {r['own_image']:10.3f} {r['other_image']:12.3f} {r['train_mean_chunk']:11.3f}")
        out["policies"][name] = {"checkpoint": ckpt, "by_frame": rows}
    out["command"] = " ".join(["python", "benchmarks/policy_uses_vision.py", *sys.argv[1:]])
    write_json(out, args.out)


if __name__ == "__main__":
    main()
