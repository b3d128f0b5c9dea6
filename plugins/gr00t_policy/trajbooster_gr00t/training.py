"""One training stage (``ppt`` or ``post_train``) with accelerate, checkpoints, resume and loss curves.

The same call runs on one CPU, one GPU or many (``accelerate launch`` / torchrun set up the processes;
each takes ``batch_size`` samples per step). Layout of ``output_dir``::

    checkpoint/        final policy (model.safetensors + policy.json), loadable by ``load``
    last/              latest resumable state (policy files + train_state.pt)
    loss.csv, loss.png loss curve (step, loss averaged over ``log_every`` steps, learning rate)
"""

from __future__ import annotations

import csv
import logging
import math
import shutil
import time
from collections import deque
from pathlib import Path
from typing import TYPE_CHECKING

import torch

from trajbooster.core import progress
from trajbooster.core.errors import EpisodeError
from trajbooster.core.types import TrainReport
from trajbooster_gr00t import checkpoint
from trajbooster_gr00t.config import StageConfig
from trajbooster_gr00t.data import DataSpec, check_dims, has_feature, open_lerobot, read_spec
from trajbooster_gr00t.plots import plot_loss
from trajbooster_gr00t.threads import torch_threads
from trajbooster_gr00t.train_data import ShuffledBatches, TrainSamples, first

if TYPE_CHECKING:
    # the structural type of trajbooster_gr00t.backend.Gr00tFlowPolicy: importing the backend would be a circle
    from trajbooster_gr00t.trainable import TrainablePolicy as Gr00tFlowPolicy

log = logging.getLogger(__name__)
STAGES = ("ppt", "post_train")


def lr_factor(step: int, total: int, warmup_ratio: float, min_ratio: float) -> float:
    """Linear warm-up then cosine decay from 1 to ``min_ratio`` (multiplier of the peak lr)."""
    warm = int(warmup_ratio * total)
    if step < warm:
        return (step + 1) / warm
    progress_ = (step - warm) / max(1, total - warm)
    return min_ratio + (1.0 - min_ratio) * 0.5 * (1.0 + math.cos(math.pi * min(1.0, progress_)))


def _loader(ds: TrainSamples, cfg: StageConfig, seed: int) -> torch.utils.data.DataLoader:
    sampler = ShuffledBatches(len(ds), cfg.batch_size, seed, drop_last=len(ds) >= cfg.batch_size)
    return torch.utils.data.DataLoader(ds, batch_sampler=sampler, collate_fn=first, num_workers=cfg.num_workers,
                                       persistent_workers=cfg.num_workers > 0)


def _batches(loader, step: int):
    """Batches from optimiser step ``step`` on: epoch ``step // len(loader)``, skipping the batches already run."""
    sampler: ShuffledBatches = loader.batch_sampler
    epoch, skip = divmod(step, max(1, len(sampler)))
    while True:
        sampler.epoch, sampler.skip = epoch, skip
        yield from loader
        epoch, skip = epoch + 1, 0


def _optimizer(params, cfg: StageConfig) -> torch.optim.Optimizer:
    impl = {"fused": {"fused": True}, "foreach": {"foreach": True}, "for_loop": {"foreach": False}}[cfg.optimizer]
    return torch.optim.AdamW(params, lr=cfg.lr, betas=cfg.betas, weight_decay=cfg.weight_decay, **impl)


def _save(policy: Gr00tFlowPolicy, model, path: Path) -> None:
    checkpoint.write(path, model, {"config": policy.config.model_dump(mode="json"), "spec": policy.spec.to_json()})


def drop_state(state_n: torch.Tensor, p: float) -> torch.Tensor:
    """``state_n`` ``(B, S)`` (normalised) with each row zeroed with probability ``p`` (``state_dropout``)."""
    if p <= 0.0:
        return state_n
    keep = (torch.rand(state_n.shape[0], 1, device=state_n.device) >= p).to(state_n.dtype)
    return state_n * keep


def run_stage(policy: Gr00tFlowPolicy, dataset_root: Path, stage: str, output_dir: Path,
              init_from: Path | None) -> TrainReport:
    """Train ``policy`` in place for one stage; see the module docstring for what is written.

    Args:
        policy: The backend (its config holds the stage settings).
        dataset_root: LeRobot v3 dataset.
        stage: ``"ppt"`` or ``"post_train"``.
        output_dir: Output folder; a ``last/`` state there is resumed.
        init_from: Checkpoint whose weights start the stage (ignored when resuming).
    """
    with torch_threads(policy.config.threads):
        return _run_stage(policy, dataset_root, stage, output_dir, init_from)


def _run_stage(policy: Gr00tFlowPolicy, dataset_root: Path, stage: str, output_dir: Path,
               init_from: Path | None) -> TrainReport:
    from accelerate import Accelerator

    if stage not in STAGES:
        raise ValueError(f"unknown stage {stage!r}; stages: {', '.join(STAGES)}")
    cfg: StageConfig = getattr(policy.config, stage)
    pc = policy.config
    scene_key = pc.scene_key
    if scene_key and stage == "ppt" and not has_feature(dataset_root, scene_key):
        # retargeted triplets rarely carry scene labels: PPT then trains without them (the scene slots stay 0)
        log.warning("%s has no %r: the ppt stage trains without the scene read-out", dataset_root, scene_key)
        scene_key = None
    spec: DataSpec = read_spec(dataset_root, pc.cameras, scene_key)
    last = output_dir / "last"
    resume = (last / checkpoint.TRAIN_STATE).is_file()
    if resume:
        state = checkpoint.read_train_state(last)
        if state.get("stage", stage) != stage:  # resuming another stage's state would train 0 or wrong steps
            raise ValueError(f"{output_dir} holds the training state of stage {state['stage']!r}, not {stage!r}: "
                             f"give each stage its own output folder")
        policy.load(last)
        log.info("resuming %s from %s", stage, last)
    elif init_from is not None:
        policy.load(init_from)
        # the head's slots mean the checkpoint's channels: data with other channels would reuse them silently
        check_dims(policy.spec, spec, str(dataset_root))
        log.info("%s starts from %s", stage, init_from)
    elif stage == "post_train":
        log.warning("post_train without init_from: training from scratch (the no-PPT baseline)")
    policy.setup(spec)  # statistics of the dataset being trained on
    model = policy.model
    frozen = model.freeze(cfg.freeze)
    params = [p for p in model.parameters() if p.requires_grad]
    if not params:
        raise ValueError(f"{stage}.freeze {list(cfg.freeze)} leaves no trainable parameters")
    opt = _optimizer(params, cfg)
    sched = torch.optim.lr_scheduler.LambdaLR(
        opt, lambda s: lr_factor(s, cfg.steps, cfg.warmup_ratio, cfg.min_lr_ratio))
    step = 0
    if resume:
        opt.load_state_dict(state["optimizer"])
        sched.load_state_dict(state["scheduler"])
        step = int(state["step"])
        torch.set_rng_state(state["rng"])
    else:
        torch.manual_seed(pc.seed)

    acc = Accelerator(cpu=policy.device.type == "cpu", mixed_precision=pc.mixed_precision)
    lr_ds = open_lerobot(dataset_root, pc.action_horizon, spec.fps, cfg.episodes)
    t_data = time.perf_counter()
    ds = TrainSamples(lr_ds, pc.cameras, pc.image_size, augment=cfg.augment, cache=cfg.cache, cache_mb=cfg.cache_mb,
                      scene_key=scene_key)
    if scene_key and len(ds.first_rows) == 0:
        raise EpisodeError(f"scene_key {scene_key!r}: no training episode has its first frame (frame_index 0), "
                           "which the read-out learns from", file=str(dataset_root))
    data_s = time.perf_counter() - t_data
    loader = _loader(ds, cfg, pc.seed + acc.process_index)
    model, opt, sched = acc.prepare(model, opt, sched)
    policy.device = acc.device
    output_dir.mkdir(parents=True, exist_ok=True)
    csv_path, png_path = output_dir / "loss.csv", output_dir / "loss.png"
    if not resume or not csv_path.exists():
        csv_path.write_text("step,loss,lr\n")
    start_step, window, last_loss = step, [], float("nan")
    scene_window: deque[float] = deque(maxlen=cfg.log_every)   # the read-out's recent losses
    t0, c0, seen = time.perf_counter(), time.process_time(), 0
    batches = _batches(loader, step)
    with progress.task(f"gr00t {stage}", total=cfg.steps) as bar:
        bar.advance(step)
        while step < cfg.steps:
            batch = next(batches)
            model.train()
            for m in frozen:
                m.eval()
            state_n = drop_state(policy.norm_state(batch["state"].to(acc.device)), policy.config.state_dropout)
            scene = None
            if scene_key:   # teacher forcing: the true scene in the state, the read-out learning it on first frames
                state_n = policy.add_scene(state_n, policy.norm_scene(batch["scene"].to(acc.device)))
                scene = _first_frames(ds, pc.scene_batch, pc.seed, step, policy, acc.device)
            state_n = policy.add_clock(state_n, batch["frame_index"])
            action_n, mask = policy.norm_action(batch["action"].to(acc.device), batch["action_is_pad"].to(acc.device))
            images = batch["images"].to(acc.device)
            with acc.autocast():
                flow_loss, scene_loss = model(images, list(batch["task"]), state_n, action_n, mask,
                                              policy.embodiment(len(batch["task"])), scene=scene)
                loss = flow_loss + pc.scene_loss_weight * scene_loss if scene_key else flow_loss
            opt.zero_grad(set_to_none=True)
            acc.backward(loss)
            if cfg.grad_clip is not None:
                acc.clip_grad_norm_(params, cfg.grad_clip)
            opt.step()
            sched.step()
            step += 1
            seen += len(batch["task"]) * acc.num_processes
            window.append(float(flow_loss.detach()))
            if scene_key:
                scene_window.append(float(scene_loss.detach()))
            bar.advance(1, loss=round(window[-1], 4))
            if step % cfg.log_every == 0 or step == cfg.steps:
                last_loss = sum(window) / len(window)
                if acc.is_main_process:
                    with csv_path.open("a", newline="") as f:
                        csv.writer(f).writerow([step, f"{last_loss:.6g}", f"{sched.get_last_lr()[0]:.6g}"])
                window = []
            if acc.is_main_process and (step == cfg.steps or (cfg.save_every and step % cfg.save_every == 0)):
                unwrapped = acc.unwrap_model(model)
                _save(policy, unwrapped, last)
                checkpoint.write_train_state(last, {"optimizer": opt.state_dict(), "scheduler": sched.state_dict(),
                                                    "step": step, "rng": torch.get_rng_state(), "stage": stage})
    elapsed, cpu = time.perf_counter() - t0, time.process_time() - c0
    acc.wait_for_everyone()
    policy.model = acc.unwrap_model(model)
    final = output_dir / "checkpoint"
    if acc.is_main_process:
        if final.exists():
            shutil.rmtree(final)
        _save(policy, policy.model, final)
        plot_loss(csv_path, png_path, title=f"gr00t_flow {stage}")
    if math.isnan(last_loss):
        last_loss = _last_logged(csv_path)
    ran = step - start_step
    metrics = {"samples_per_s": seen / elapsed if ran else 0.0, "seconds": elapsed, "total_steps": float(step),
               "cpu_seconds": cpu, "threads": float(torch.get_num_threads()), "data_setup_seconds": data_s, "cached_frames": float(ds.cached_rows), "training_frames": float(len(ds)),
               "cache_mib": ds.cache_bytes / 2**20}
    if scene_window:
        metrics["scene_loss"] = sum(scene_window) / len(scene_window)
    return TrainReport(checkpoint=str(final), steps=ran, final_loss=last_loss, metrics=metrics,
                       artifacts={"loss_csv": str(csv_path), "loss_png": str(png_path), "resume_state": str(last)})


def _first_frames(ds: TrainSamples, n: int, seed: int, step: int, policy: Gr00tFlowPolicy, device):
    """``n`` augmented first frames, their instructions and normalised scene, drawn from ``(seed, step)`` alone
    (so a resumed run draws the same ones)."""
    gen = torch.Generator().manual_seed((seed * 1_000_003 + step) & 0x7FFFFFFF)
    picks = ds.first_rows[torch.randint(len(ds.first_rows), (n,), generator=gen)]
    b = ds.__getitems__((picks.tolist(), int(torch.randint(0, 2**31 - 1, (1,), generator=gen))))
    return b["images"].to(device), list(b["task"]), policy.norm_scene(b["scene"].to(device))


def _last_logged(csv_path: Path) -> float:
    rows = csv_path.read_text().strip().splitlines()[1:]
    return float(rows[-1].split(",")[1]) if rows else float("nan")
