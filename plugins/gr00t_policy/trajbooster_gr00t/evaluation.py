"""Offline evaluation on held-out episodes: normalised action MSE and DTW of joint trajectories.

* ``mse``: mean squared error of predicted vs recorded 16-step chunks in the normalised ``[-1, 1]`` action
  space, over real (non-padded) steps, for every ``eval_stride``-th frame; ``mse/<group>`` per action
  group of ``meta/modality.json`` (arms, hands, base commands, ...).
* ``mean_baseline_mse``: the same error for a constant prediction of the training data's mean action
  (stored in the checkpoint), the bar a useful policy must clear.
* ``dtw``: the paper's Table III metric, offline: per episode, chunks predicted from the recorded
  observation at frames ``0, H, 2H, ...`` are concatenated into a joint trajectory (arm and hand groups,
  physical units, rad) and aligned with the recorded one by dynamic time warping (``dtaidistance``, exact
  DTW, of which FastDTW is an approximation); reported as the accumulated Euclidean distance along the
  warping path divided by the path length, averaged over episodes.
"""

from __future__ import annotations

import logging
from collections import defaultdict
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import torch

from trajbooster.core import progress
from trajbooster_gr00t.augment import ImageTransform
from trajbooster_gr00t.data import ChunkDataset, check_dims, num_episodes, open_lerobot, read_spec

if TYPE_CHECKING:
    from trajbooster_gr00t.backend import Gr00tFlowPolicy

log = logging.getLogger(__name__)
JOINT_GROUP_WORDS = ("arm", "hand", "leg", "waist", "joint")


def joint_columns(groups: dict[str, tuple[int, int]], dim: int) -> np.ndarray:
    """Action columns of joint groups (names containing arm/hand/leg/waist/joint); all when none match."""
    cols = [i for name, (s, e) in groups.items() if any(w in name.lower() for w in JOINT_GROUP_WORDS)
            for i in range(s, e)]
    return np.array(sorted(cols) if cols else list(range(dim)), dtype=np.int64)


def dtw_distance(pred: np.ndarray, ref: np.ndarray) -> float:
    """Mean Euclidean distance along the DTW alignment of two ``(T, D)`` trajectories."""
    from dtaidistance import dtw_ndim

    a, b = np.ascontiguousarray(pred, dtype=np.double), np.ascontiguousarray(ref, dtype=np.double)
    path = dtw_ndim.warping_path(a, b)
    i, j = np.array(path).T
    return float(np.linalg.norm(a[i] - b[j], axis=1).mean())


def evaluate(policy: Gr00tFlowPolicy, root: Path, episodes: Sequence[int] | None = None) -> dict[str, float]:
    """Metrics of ``policy`` on episodes of the dataset at ``root`` (all episodes when None)."""
    model, spec = policy._require()
    cfg = policy.config
    data_spec = read_spec(root, cfg.cameras)
    check_dims(spec, data_spec, str(root))
    eps = list(episodes) if episodes is not None else list(range(num_episodes(root)))
    ds = ChunkDataset(open_lerobot(root, cfg.action_horizon, data_spec.fps, eps), cfg.cameras,
                      ImageTransform(cfg.image_size, train=False))
    horizon = cfg.action_horizon
    items = defaultdict(list)
    with progress.task("gr00t evaluate: reading", total=len(ds)) as bar:
        for i in range(len(ds)):
            it = ds[i]
            f = int(it["frame_index"])
            if f % cfg.eval_stride == 0 or f % horizon == 0:
                items[int(it["episode_index"])].append(it)
            bar.advance(1)
    mean_n = spec.action.normalize(torch.as_tensor(spec.action.mean, dtype=torch.float32))
    sq_sum = torch.zeros(spec.action.dim, dtype=torch.float64)
    base_sum = torch.zeros(spec.action.dim, dtype=torch.float64)
    count = 0.0
    dtws = []
    jcols = joint_columns(spec.action_groups, spec.action.dim)
    with progress.task("gr00t evaluate: predicting", total=len(items)) as bar:
        for _ep, rows in sorted(items.items()):
            preds, raws, pads = [], [], []
            for k in range(0, len(rows), 64):
                chunk = rows[k:k + 64]
                images = torch.stack([r["images"] for r in chunk]).to(policy.device)
                state = torch.stack([r["state"] for r in chunk]).to(policy.device)
                p = policy.predict_normalized(images, [r["task"] for r in chunk], state, seed=cfg.seed)
                preds.append(p.double().cpu())
                raws.append(torch.stack([r["action"] for r in chunk]))
                pads.append(torch.stack([r["action_is_pad"] for r in chunk]))
            pred, raw, pad = torch.cat(preds), torch.cat(raws), torch.cat(pads)
            gt = spec.action.normalize(raw).double()
            frames = torch.tensor([int(r["frame_index"]) for r in rows])
            use = (frames % cfg.eval_stride == 0)
            valid = (~pad[use]).unsqueeze(-1).double()
            sq_sum += (((pred[use] - gt[use]) ** 2) * valid).sum(dim=(0, 1))
            base_sum += (((mean_n.double() - gt[use]) ** 2) * valid).sum(dim=(0, 1))
            count += float(valid.sum())
            dtws.append(_episode_dtw(spec, pred, raw, pad, frames, horizon, jcols))
            bar.advance(1)
    if count == 0:
        raise ValueError(f"no frames to evaluate in episodes {eps} of {root}")
    out = {"mse": float(sq_sum.sum() / (count * spec.action.dim)),
           "mean_baseline_mse": float(base_sum.sum() / (count * spec.action.dim))}
    for name, (s, e) in spec.action_groups.items():
        out[f"mse/{name}"] = float(sq_sum[s:e].sum() / (count * (e - s)))
    out["dtw"] = float(np.mean(dtws))
    out["num_episodes"] = float(len(items))
    out["num_steps"] = float(count)
    return out


def _episode_dtw(spec, pred, raw, pad, frames, horizon, jcols) -> float:
    """DTW of the chunk-concatenated predicted joint trajectory vs the recorded one (physical units)."""
    starts = [i for i, f in enumerate(frames.tolist()) if f % horizon == 0]
    p_traj, g_traj = [], []
    for i in starts:
        keep = ~pad[i]
        p_traj.append(spec.action.unnormalize(pred[i][keep].float()))
        g_traj.append(raw[i][keep].float())
    p = torch.cat(p_traj).numpy()[:, jcols]
    g = torch.cat(g_traj).numpy()[:, jcols]
    return dtw_distance(p, g)
