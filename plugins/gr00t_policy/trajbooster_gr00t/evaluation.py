"""Offline evaluation on held-out episodes, beside simple bars computed from the training episodes only.

* ``mse``: mean squared error of predicted vs recorded 16-step chunks in the normalised ``[-1, 1]`` action
  space, over real (non-padded) steps, every ``eval_stride``-th frame, with the prediction clipped to the
  data's range as at deployment, and over the action channels that vary in the training episodes
  (constant ones, e.g. a held joint, would only flatter every predictor); ``mse/<group>`` per action
  group of ``meta/modality.json``; ``mae_physical/<group>`` the mean absolute error in physical units
  (rad, m/s, m), which a wrong normalisation cannot hide.
* ``mse_mean_of_k``: the same for the mean of ``eval_samples`` chunks sampled from different noise.
* Bars (:mod:`trajbooster_gr00t.baselines`), from the *training* episodes (every episode of the dataset not
  evaluated, unless given): ``mean_baseline_mse`` (predict the mean action), ``copy_state_mse`` (hold the
  current joints), ``repeat_previous_mse`` (hold the previous action) and ``nearest_neighbour_mse``
  (the chunk after the training frame with the nearest state). A policy that does not beat them has
  learned nothing a lookup would not give.
* ``dtw``: the paper's Table III metric, offline: per episode, chunks predicted from the recorded
  observation at frames ``0, H, 2H, ...`` are concatenated into a joint trajectory (arm and hand groups,
  physical units, rad) and aligned with the recorded one by dynamic time warping (``dtaidistance``, exact
  DTW, of which FastDTW is an approximation); reported as the accumulated Euclidean distance along the
  warping path divided by the path length, averaged over episodes.
* ``scene_mae/<name>``, for a policy with ``scene_key``: the read-out's absolute error (physical units) on each
  held-out episode's first frame; the actions are predicted from that estimate, as at deployment.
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
from trajbooster_gr00t.baselines import BARS, Bars, read_frames
from trajbooster_gr00t.data import ChunkDataset, check_dims, num_episodes, open_lerobot, read_spec

if TYPE_CHECKING:
    # the structural type of trajbooster_gr00t.backend.Gr00tFlowPolicy: importing the backend would be a circle
    from trajbooster_gr00t.trainable import TrainablePolicy as Gr00tFlowPolicy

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


class _Score:
    """Squared error (normalised space) and absolute error (physical units) summed per action channel."""

    def __init__(self, dim: int):
        self.sq, self.abs = np.zeros(dim), np.zeros(dim)

    def add(self, pred_n: np.ndarray, gt_n: np.ndarray, gt_phys: np.ndarray, valid: np.ndarray, spec) -> None:
        pred_n = np.clip(pred_n, -1.0, 1.0)  # what the robot would get: unnormalize clips the same way
        w = valid[..., None]
        self.sq += (((pred_n - gt_n) ** 2) * w).sum(axis=(0, 1))
        phys = spec.action.unnormalize(torch.as_tensor(pred_n)).numpy()
        self.abs += (np.abs(phys - gt_phys) * w).sum(axis=(0, 1))

    def mse(self, cols: np.ndarray, count: float) -> float:
        return float(self.sq[cols].sum() / (count * max(len(cols), 1)))


def evaluate(policy: Gr00tFlowPolicy, root: Path, episodes: Sequence[int] | None = None,
             train_episodes: Sequence[int] | None = None) -> dict[str, float]:
    """Metrics of ``policy`` on ``episodes`` of the dataset at ``root`` (all when None), and the bars
    computed from ``train_episodes`` (default: every other episode of the dataset)."""
    model, spec = policy._require()
    cfg = policy.config
    data_spec = read_spec(root, cfg.cameras, spec.scene_key)
    check_dims(spec, data_spec, str(root))
    total = num_episodes(root)
    eps = list(episodes) if episodes is not None else list(range(total))
    train_eps = list(train_episodes) if train_episodes is not None else [e for e in range(total) if e not in eps]
    horizon = cfg.action_horizon
    bars = Bars(spec, read_frames(root, train_eps, data_spec.fps), horizon) if train_eps else None
    ds = ChunkDataset(open_lerobot(root, horizon, data_spec.fps, eps), cfg.cameras,
                      ImageTransform(cfg.image_size, train=False), scene_key=spec.scene_key)
    items = defaultdict(list)
    recorded: dict[tuple[int, int], np.ndarray] = {}  # every frame's own action, for the repeat-previous bar
    with progress.task("gr00t evaluate: reading", total=len(ds)) as bar:
        for i in range(len(ds)):
            it = ds[i]
            f = int(it["frame_index"])
            recorded[(int(it["episode_index"]), f)] = it["action"][0].double().numpy()
            if f % cfg.eval_stride == 0 or f % horizon == 0:
                items[int(it["episode_index"])].append(it)
            bar.advance(1)
    k = max(1, cfg.eval_samples)
    scores = {name: _Score(spec.action.dim) for name in ("policy", "policy_mean_of_k", *BARS)}
    count, dtws, scene_err = 0.0, [], []
    jcols = joint_columns(spec.action_groups, spec.action.dim)
    with progress.task("gr00t evaluate: predicting", total=len(items)) as bar:
        for ep, rows in sorted(items.items()):
            preds, means = [], []
            scene_n = _episode_scene(policy, rows, scene_err) if spec.scene is not None else None
            for b in range(0, len(rows), 64):
                chunk = rows[b:b + 64]
                images = torch.stack([r["images"] for r in chunk]).to(policy.device)
                state = torch.stack([r["state"] for r in chunk]).to(policy.device)
                texts = [r["task"] for r in chunk]
                frames = torch.tensor([int(r["frame_index"]) for r in chunk])
                scene = scene_n.expand(len(chunk), -1) if scene_n is not None else None
                samples = [policy.predict_normalized(images, texts, state, seed=cfg.seed + s,
                                                     frame_index=frames, scene_n=scene).double().cpu()
                           for s in range(k)]
                preds.append(samples[0])
                means.append(torch.stack(samples).mean(dim=0))
            pred, pred_k = torch.cat(preds).numpy(), torch.cat(means).numpy()
            raw = torch.stack([r["action"] for r in rows]).double()
            pad = torch.stack([r["action_is_pad"] for r in rows]).numpy()
            gt_n = spec.action.normalize(raw).numpy()
            frames = torch.tensor([int(r["frame_index"]) for r in rows])
            use = (frames % cfg.eval_stride == 0).numpy()
            valid = (~pad[use]).astype(np.float64)
            args = (gt_n[use], raw.numpy()[use], valid, spec)
            scores["policy"].add(pred[use], *args)
            if k > 1:
                scores["policy_mean_of_k"].add(pred_k[use], *args)
            if bars is not None:
                state = torch.stack([r["state"] for r in rows]).double().numpy()[use]
                prev = np.array([recorded.get((ep, int(f) - 1), np.full(spec.action.dim, np.nan))
                                 for f in frames[use].tolist()])
                scores["mean"].add(bars.mean(state.shape[0]), *args)
                scores["copy_state"].add(bars.copy_state(state), *args)
                scores["repeat_previous"].add(bars.repeat_previous(state, prev), *args)
                scores["nearest_neighbour"].add(bars.nearest_neighbour(state), *args)
            count += float(valid.sum())
            dtws.append(_episode_dtw(spec, torch.as_tensor(pred), raw.float(), torch.as_tensor(pad), frames,
                                     horizon, jcols))
            bar.advance(1)
    if count == 0:
        raise ValueError(f"no frames to evaluate in episodes {eps} of {root}")
    constant = bars.constant if bars is not None else np.zeros(spec.action.dim, bool)
    scored = np.flatnonzero(~constant)
    out = {"mse": scores["policy"].mse(scored, count), "eval_samples": float(k)}
    if k > 1:
        out["mse_mean_of_k"] = scores["policy_mean_of_k"].mse(scored, count)
    if bars is not None:
        for name, key in zip(BARS, ("mean_baseline_mse", "copy_state_mse", "repeat_previous_mse",
                                    "nearest_neighbour_mse"), strict=True):
            out[key] = scores[name].mse(scored, count)
    for name, (s, e) in spec.action_groups.items():
        cols = np.array([c for c in range(s, e) if not constant[c]], dtype=np.int64)
        if cols.size:
            out[f"mse/{name}"] = scores["policy"].mse(cols, count)
        out[f"mae_physical/{name}"] = float(scores["policy"].abs[s:e].sum() / (count * (e - s)))
    out["dtw"] = float(np.mean(dtws))
    if scene_err:
        err = np.mean(scene_err, axis=0)
        out.update({f"scene_mae/{name}": float(v) for name, v in zip(spec.scene_names, err, strict=True)})
    out["num_episodes"] = float(len(items))
    out["num_steps"] = float(count)
    out["scored_action_dims"] = float(scored.size)
    out["constant_action_dims"] = float(constant.sum())
    out["bar_episodes"] = float(len(train_eps))
    return out


def _episode_scene(policy: Gr00tFlowPolicy, rows: list[dict], errors: list[np.ndarray]) -> torch.Tensor:
    """The read-out of an episode's first frame ``(1, D)``, normalised, as at deployment; appends its absolute
    error in physical units to ``errors``.

    Raises:
        ValueError: the episode's first frame is not among the evaluated rows.
    """
    model, spec = policy._require()
    first = next((r for r in rows if int(r["frame_index"]) == 0), None)
    if first is None:
        raise ValueError(f"episode {int(rows[0]['episode_index'])} has no frame 0 to read its scene from")
    model.eval()
    with torch.no_grad():
        est = model.read_scene(first["images"][None].to(policy.device), [first["task"]])
    errors.append((spec.scene.unnormalize(est.double().cpu()) - first["scene"].double()).abs()[0].numpy())
    return est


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
