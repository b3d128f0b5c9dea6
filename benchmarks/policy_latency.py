"""Latency of one 16-step action chunk of the gr00t_flow policy (tiny preset, one CPU core, batch 1).

Measures ``predict()`` end to end (image preprocessing, backbone, 4 Euler steps of the DiT head,
un-normalisation) after a warm-up, plus two baselines from the same run: the backbone alone and one DiT
forward (one Euler step), so ``chunk / (backbone + 4 * step)`` shows the per-chunk overhead. Both wall
time and the thread's CPU time are recorded: on a shared machine the wall time includes waiting for a
core (the 1-minute load average is stored alongside).

Usage::

    python benchmarks/policy_latency.py              # quick: 100 chunks
    python benchmarks/policy_latency.py --chunks 500 --batch 8 --preset tiny --device cpu

Writes ``benchmarks/results/policy_latency.json`` with ``chunk_ms_p50`` and ``chunk_ms_p95``.
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

import numpy as np
import torch
from _results import write_json

os.environ.setdefault("HF_HUB_OFFLINE", "1")
RESULTS = Path(__file__).parent / "results" / "policy_latency.json"


def _spec(state_dim: int, action_dim: int):
    from trajbooster_gr00t.data import DataSpec
    from trajbooster_gr00t.normalize import MinMax

    def mm(d):
        return MinMax(-np.ones(d), np.ones(d), np.zeros(d))

    return DataSpec(tuple(f"s{i}" for i in range(state_dim)), tuple(f"a{i}" for i in range(action_dim)),
                    {"all": (0, action_dim)}, mm(state_dim), mm(action_dim), 20.0)


def _times(fn, n: int, warmup: int, cpu: list | None = None) -> np.ndarray:
    """Wall-clock ms of ``n`` calls after ``warmup``; appends this thread's CPU ms per call to ``cpu``."""
    for _ in range(warmup):
        fn()
    out = np.empty(n)
    for i in range(n):
        t, c = time.perf_counter(), time.thread_time()
        fn()
        if torch.cuda.is_available():
            torch.cuda.synchronize()
        out[i] = (time.perf_counter() - t) * 1e3
        if cpu is not None:
            cpu.append((time.thread_time() - c) * 1e3)
    return out


def main() -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--preset", default="tiny", choices=["tiny", "n1_5"])
    ap.add_argument("--chunks", type=int, default=100, help="timed chunks (>= 50)")
    ap.add_argument("--warmup", type=int, default=10)
    ap.add_argument("--batch", type=int, default=1)
    ap.add_argument("--threads", type=int, default=1, help="torch CPU threads (1 = one core)")
    ap.add_argument("--device", default="cpu", choices=["cpu", "cuda"])
    ap.add_argument("--image", type=int, nargs=2, default=(224, 224), help="camera frame (H, W) fed to predict")
    ap.add_argument("--state-dim", type=int, default=40)
    ap.add_argument("--action-dim", type=int, default=32)
    ap.add_argument("--out", type=Path, default=RESULTS)
    args = ap.parse_args()
    torch.set_num_threads(args.threads)

    from trajbooster.core.plugins import get_registry

    pol = get_registry().create("policy", {"type": "gr00t_flow", "preset": args.preset, "device": args.device})
    pol.setup(_spec(args.state_dim, args.action_dim))
    rng = np.random.default_rng(0)
    b = args.batch
    obs = {"observation.state": rng.uniform(-1, 1, (b, args.state_dim)).astype(np.float32),
           "observation.images.ego_view": rng.integers(0, 255, (b, *args.image, 3), dtype=np.uint8),
           "task": ["pick up the red cup and place it on the plate"] * b}
    load_before = os.getloadavg()[0]
    chunk_cpu: list[float] = []
    chunk = _times(lambda: pol.predict(obs, seed=0), args.chunks, args.warmup, chunk_cpu)

    model = pol.model.eval()
    images = pol.images_from_observation(obs, b)
    vl_ms = _times(lambda: model._encode(images, obs["task"]), args.chunks, args.warmup)
    with torch.no_grad():
        vl = model.head.process_backbone_output(model._encode(images, obs["task"]))
        head = model.head
        emb = pol.embodiment(b)
        state = pol.norm_state(torch.as_tensor(obs["observation.state"], device=pol.device))[:, None]
        x = torch.randn(b, pol.action_horizon, head.action_dim, device=pol.device)
        ts = torch.full((b,), 500, device=pol.device)

        def one_step():
            s = head.state_encoder(state, emb)
            a = head.action_encoder(x, ts, emb) + head.position_embedding.weight[None, : x.shape[1]]
            fut = head.future_tokens.weight[None].expand(b, -1, -1)
            out = head.model(hidden_states=torch.cat([s, fut, a], 1), encoder_hidden_states=vl["backbone_features"],
                             timestep=ts)
            return head.action_decoder(out, emb)

        step_ms = _times(one_step, args.chunks, args.warmup)
    params = sum(p.numel() for p in model.parameters())
    res = {
        "chunk_ms_p50": float(np.percentile(chunk, 50)),
        "chunk_ms_p95": float(np.percentile(chunk, 95)),
        "chunk_cpu_ms_p50": float(np.percentile(chunk_cpu, 50)),
        "chunk_cpu_ms_p95": float(np.percentile(chunk_cpu, 95)),
        "backbone_ms_p50": float(np.percentile(vl_ms, 50)),
        "head_step_ms_p50": float(np.percentile(step_ms, 50)),
        "overhead_ratio": float(np.percentile(chunk, 50) / (np.percentile(vl_ms, 50)
                                                           + pol.config.num_inference_steps * np.percentile(step_ms, 50))),
        "parameters": float(params),
        "load_average_1min": float(max(load_before, os.getloadavg()[0])),
        "cpu_count": float(os.cpu_count() or 0),
        "preset": args.preset, "batch": b, "threads": args.threads, "device": args.device,
        "denoising_steps": pol.config.num_inference_steps, "horizon": pol.action_horizon, "chunks": args.chunks,
        "image_hw": list(args.image),
    }
    print(f"{'metric':<20}{'value':>12}")
    for k in ("chunk_ms_p50", "chunk_ms_p95", "chunk_cpu_ms_p50", "chunk_cpu_ms_p95", "backbone_ms_p50",
              "head_step_ms_p50", "overhead_ratio", "parameters", "load_average_1min"):
        print(f"{k:<20}{res[k]:>12.3f}")
    print(f"preset {args.preset}, batch {b}, {args.threads} thread(s), {args.device}, "
          f"{pol.config.num_inference_steps} Euler steps, horizon {pol.action_horizon}; target p50 <= 20 ms. "
          f"chunk_ms is wall clock; chunk_cpu_ms is this thread's CPU time, which excludes waiting for a core "
          f"when the machine is shared (1-min load {res['load_average_1min']:.1f} on {os.cpu_count()} cores)")
    write_json(res, args.out)
    return res


if __name__ == "__main__":
    main()
