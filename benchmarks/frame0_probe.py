"""Can the policy's image encoder find the carton in the first frame? A supervised probe.

At frame 0 every G1 task-suite demonstration starts in the same reset state, so only the head camera says
where the carton is; the closed-loop policies of issue #22 are off there by twice the training mean's
error. This trains the ``small`` backbone's image encoder (the policy's, same settings) plus a linear read-out
to regress the carton's start position (x, y, z, m, from the dataset's layouts sidecar) from each
demonstration's first frame, on the training episodes, and scores it on the held-out ones against
predicting the training mean. If the probe localises the carton to about a centimetre, the encoder and the
image size are not what the policy lacks; if it cannot, they are.

    python benchmarks/frame0_probe.py --dataset runs/task_demos [--image 64] [--keypoints 4]

Writes ``benchmarks/results/frame0_probe.json``.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

os.environ.setdefault("HF_HUB_OFFLINE", "1")
sys.path.insert(0, str(Path(__file__).resolve().parent))

from _results import write_json  # noqa: E402
from task_policy import split_episodes  # noqa: E402


def first_frames(root: Path, size: int, goal: bool = False):
    """``(E, 3, size, size)`` first frames, ``(E, 3)`` carton start positions (``(E, 5)`` with the goal's x, y
    when ``goal``) and task names, in episode order."""
    import numpy as np
    import torch
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    from trajbooster_gr00t.augment import ImageTransform

    to_policy = ImageTransform((size, size), train=False)   # the policy's evaluation crop and resize

    ds = LeRobotDataset(root.name, root=root, video_backend="pyav")
    layouts = json.loads((root / "meta" / "g1_task_layouts.json").read_text())["layouts"]
    manifest = json.loads((root / "meta" / "trajbooster_episodes.json").read_text())
    frames, pos, tasks = [], [], []
    for e, rec in enumerate(manifest):
        item = ds[int(ds.meta.episodes["dataset_from_index"][e])]
        frames.append(to_policy(item["observation.images.ego_view"].float()))
        lay = layouts[rec["episode_id"]]
        pos.append([*lay["obj"], *lay["goal"][:2]] if goal else lay["obj"])
        tasks.append(rec["task_id"])
    return torch.stack(frames), torch.tensor(np.asarray(pos), dtype=torch.float32), tasks


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--dataset", type=Path, required=True, help="a g1-make-task-demos dataset")
    ap.add_argument("--image", type=int, default=64, help="image size (px, square), as the policy's")
    ap.add_argument("--keypoints", type=int, default=4, help="small backbone keypoint tokens (0: pooled grid only)")
    ap.add_argument("--steps", type=int, default=1500)
    ap.add_argument("--heldout", type=float, default=0.1)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--goal", action="store_true", help="also regress the goal's x, y (the policy has to place)")
    ap.add_argument("--save-vision", type=Path, help="write the trained encoder's weights (safetensors) here, for "
                    "benchmarks/task_policy.py --vision-from")
    ap.add_argument("--out", type=Path, default=Path(__file__).resolve().parent / "results" / "frame0_probe.json")
    args = ap.parse_args()

    import torch
    from torch import nn

    from trajbooster.core.plugins import get_registry

    torch.manual_seed(args.seed)
    t0 = time.perf_counter()
    x, y, tasks = first_frames(args.dataset, args.image, args.goal)
    train, test = split_episodes(dict(enumerate(tasks)), args.heldout)   # the policy's split
    policy = get_registry().create("policy", {"type": "gr00t_flow", "image_size": [args.image, args.image],
                                              "backbone": {"type": "small", "keypoints": args.keypoints}})
    vision = policy.build_model().backbone.vision        # exactly the policy's image encoder
    mean, std = y[train].mean(0), y[train].std(0)
    head = nn.Linear(vision.proj.out_features, y.shape[1])
    model = nn.ModuleDict({"vision": vision, "head": head})
    opt = torch.optim.AdamW(model.parameters(), lr=1e-3, weight_decay=1e-4)

    def predict(rows):
        tok = vision(x[rows][:, None])                  # (B, tokens, 64)
        return head(tok.mean(1)) * std + mean

    xt = torch.tensor(train)
    for _ in range(args.steps):
        batch = xt[torch.randint(len(xt), (32,))]
        loss = (((predict(batch) - y[batch]) / std) ** 2).mean()
        opt.zero_grad()
        loss.backward()
        opt.step()
    with torch.no_grad():
        err = (predict(torch.tensor(test)) - y[test]).abs()
        fit = (predict(xt) - y[train]).abs()
    base = (mean - y[test]).abs()
    res = {"settings": {**{k: str(v) if isinstance(v, Path) else v for k, v in vars(args).items()},
                        "command": " ".join(["python", "benchmarks/frame0_probe.py", *sys.argv[1:]])},
           "train_episodes": len(train), "heldout_episodes": len(test),
           "heldout_mae_cm": (100 * err.mean(0)).tolist(), "train_mae_cm": (100 * fit.mean(0)).tolist(),
           "mean_baseline_mae_cm": (100 * base.mean(0)).tolist(), "seconds": time.perf_counter() - t0}
    cols = ["x", "y", "z", "goal x", "goal y"][: y.shape[1]]
    res["columns"] = cols
    print(f"{'carton start, MAE cm':24} " + " ".join(f"{c:>6}" for c in cols))
    for name, key in (("probe, held-out", "heldout_mae_cm"), ("probe, training", "train_mae_cm"),
                      ("training mean, held-out", "mean_baseline_mae_cm")):
        print(f"{name:24} " + " ".join(f"{v:6.2f}" for v in res[key]))
    if args.save_vision is not None:
        from safetensors.torch import save_file

        save_file({k: v.contiguous() for k, v in vision.state_dict().items()}, str(args.save_vision))
        res["vision_weights"] = str(args.save_vision)
    write_json(res, args.out)


if __name__ == "__main__":
    main()
