"""A writer of AgiBot-World Beta-shaped episodes for tests, written from the published facts, not from the sample generator.

Each quirk of the real files is in one episode (see ``write_beta_episode``): the dataset list and shapes of a
published ``proprio_stats.h5`` dump (size-0 "not recorded" datasets stored as float32 ``(0,)``, action index
arrays shorter than the state, an empty ``action/end/index``), xyzw flange quaternions with the grasp centre on
the flange z axis, the Beta gripper state (35 mm open, a larger value more closed) beside the commanded 0..1
closure, exclusive subtask ends sharing boundaries with the last ending at N, a Beta task_info entry (no
``task_id``, no ``key_frame``), an AV1 head video, camera parameter files, and for dexterous hands the
``[N, 12]`` joint state and fisheye wrist camera names.
"""

from __future__ import annotations

import fractions
import json
from dataclasses import dataclass
from pathlib import Path

import h5py
import numpy as np

FPS = 30
EMPTY = ("action/effector/force", "action/joint/effort", "action/joint/velocity", "action/robot/angular",
         "action/robot/orientation", "action/robot/position", "state/effector/force", "state/end/angular",
         "state/end/velocity", "state/end/wrench", "state/head/effort", "state/head/velocity",
         "state/joint/effort", "state/joint/velocity", "state/robot/orientation", "state/robot/orientation_drift",
         "state/robot/position", "state/robot/position_drift", "state/waist/effort", "state/waist/velocity")


@dataclass(frozen=True)
class BetaEpisode:
    """What was written, for the tests' independent expectations."""

    task: str
    episode: str
    n: int
    flange_pos: np.ndarray  # (n, 2, 3)
    flange_rot: np.ndarray  # (n, 2, 3, 3)
    command: np.ndarray  # (n, 2) commanded closure 0..1
    state_mm: np.ndarray  # (n, 2) or (n, 12)
    segments: list[tuple[int, int]]  # exclusive ends, as in the file
    head_frames: np.ndarray | None  # (n, H, W, 3) frames fed to the encoder


def _rot_y(a: np.ndarray) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    r = np.zeros(a.shape + (3, 3))
    r[..., 0, 0], r[..., 0, 2], r[..., 1, 1], r[..., 2, 0], r[..., 2, 2] = c, s, 1.0, -s, c
    return r


def _xyzw(rot: np.ndarray) -> np.ndarray:
    from scipy.spatial.transform import Rotation

    return Rotation.from_matrix(rot.reshape(-1, 3, 3)).as_quat().reshape(rot.shape[:-2] + (4,))  # scipy: xyzw


def encode_av1(path: Path, frames: np.ndarray) -> None:
    """AV1 yuv420p at 30 fps (libaom, one thread)."""
    import av

    path.parent.mkdir(parents=True, exist_ok=True)
    with av.open(str(path), "w") as c:
        s = c.add_stream("libaom-av1", rate=fractions.Fraction(FPS))
        s.width, s.height, s.pix_fmt = frames.shape[2], frames.shape[1], "yuv420p"
        s.options = {"cpu-used": "8", "threads": "1", "row-mt": "0", "crf": "40"}
        for f in frames:
            c.mux(s.encode(av.VideoFrame.from_ndarray(f, format="rgb24")))
        c.mux(s.encode())


def write_beta_episode(root: Path, task: str = "327", episode: str = "648642", n: int = 90, *,
                       dexterous: bool = False, video_hw: tuple[int, int] | None = (48, 64),
                       seed: int = 0) -> BetaEpisode:
    """Write one Beta-shaped episode (and its task_info entry, appended) under ``root``."""
    rng = np.random.default_rng(seed)
    t = np.arange(n) / FPS
    ts = (1_740_000_000_000_000_000 + np.round(t * 1e9) + rng.integers(-1_000_000, 1_000_000, n)).astype(np.int64)
    ts[0] = 1_740_000_000_000_000_000
    # Flange: approach (flange z) pointing forward and down by pitch, hands apart in y, moving forward.
    pitch = np.stack([0.6 + 0.2 * np.sin(t), 0.7 - 0.1 * t / t[-1]], 1)
    base = _rot_y(np.full_like(pitch, np.pi / 2))  # flange z along base x at pitch 0
    rot = _rot_y(pitch) @ base
    pos = np.stack([np.stack([0.45 + 0.1 * t / t[-1], 0.25 + 0 * t, 0.9 - 0.1 * t / t[-1]], 1),
                    np.stack([0.5 + 0 * t, -0.28 + 0.02 * t, 0.95 + 0 * t], 1)], 1)
    command = np.zeros((n, 2))
    command[n // 3: 2 * n // 3, 0] = 1.0  # the left gripper is told to close, then to open
    command[n // 2:, 1] = np.linspace(0, 1, n - n // 2)
    lag = np.concatenate([command[:1].repeat(3, 0), command[:-3]])  # the jaws follow 0.1 s late
    if dexterous:
        state = np.zeros((n, 2, 6))
        state[:, :, :5] = lag[:, :, None] * 1.5
        state[:, :, 5] = 0.3
        state = state.reshape(n, 12)
        act_eff = state.copy()
    else:
        state = 35.0 + np.minimum(lag, 0.8) * 85.0  # stops on the object's width, larger = more closed
        act_eff = command
    late = np.arange(5, n)
    data = {
        "timestamp": ts,
        "state/end/position": pos, "state/end/orientation": _xyzw(rot),
        "state/effector/position": state,
        "state/joint/position": rng.normal(0, 0.3, (n, 14)), "state/joint/current_value": rng.normal(0, 1, (n, 14)),
        "state/head/position": np.tile([0.0, 0.35], (n, 1)), "state/waist/position": np.tile([0.3, 0.2], (n, 1)),
        "action/effector/position": act_eff, "action/effector/index": np.arange(n),
        "action/end/position": pos, "action/end/orientation": _xyzw(rot), "action/end/index": np.zeros(0, np.int64),
        "action/head/position": np.tile([0.0, 0.35], (n, 1)), "action/head/index": np.arange(n),
        "action/joint/position": rng.normal(0, 0.3, (n, 14)), "action/joint/index": late,
        "action/robot/velocity": np.zeros((n, 2)), "action/robot/index": np.arange(n),
        "action/waist/position": np.tile([0.3, 0.2], (n, 1)), "action/waist/index": late,
    }
    h5 = root / "proprio_stats" / task / episode / "proprio_stats.h5"
    h5.parent.mkdir(parents=True, exist_ok=True)
    with h5py.File(h5, "w") as f:
        for k, v in data.items():
            f.create_dataset(k, data=v)
        for k in EMPTY:
            f.create_dataset(k, shape=(0,), dtype=np.float32)
    third = n // 3
    segments = [(2, third), (third, 2 * third), (2 * third, n)]
    entry = {"episode_id": int(episode), "label_info": {"action_config": [
        {"start_frame": a, "end_frame": b, "action_text": f"step {i}", "skill": ["Pick", "Place", "Retract"][i]}
        for i, (a, b) in enumerate(segments)]},
        "task_name": "Pickup items in the supermarket",
        "init_scene_text": "The robot is positioned in front of the fruit stand."}
    info = root / "task_info" / f"task_{task}.json"
    info.parent.mkdir(parents=True, exist_ok=True)
    entries = json.loads(info.read_text()) if info.exists() else []
    info.write_text(json.dumps(entries + [entry], indent=2))
    frames = None
    videos = root / "observations" / task / episode / "videos"
    if video_hw is not None:
        h, w = video_hw
        frames = np.zeros((n, h, w, 3), np.uint8)
        for i in range(n):
            frames[i, :, :, 0] = 40
            frames[i, h // 4: h // 2, (i * 2) % w: (i * 2) % w + 8] = (230, 200, 30)
        encode_av1(videos / "head_color.mp4", frames)
        wrist = ("hand_left_fisheye_color", "hand_right_fisheye_color") if dexterous else \
            ("hand_left_color", "hand_right_color")
        for stem in wrist:
            encode_av1(videos / f"{stem}.mp4", frames)
    cam = root / "parameters" / task / episode / "parameters" / "camera"
    cam.mkdir(parents=True, exist_ok=True)
    (cam / "head_intrinsic_params.json").write_text(json.dumps(
        {"intrinsic": {"fx": 600.5, "fy": 601.0, "ppx": 320.0, "ppy": 240.5, "width": 640, "height": 480}}))
    (cam / "head_extrinsic_params_aligned.json").write_text(json.dumps(
        [{"extrinsic": {"rotation_matrix": np.eye(3).tolist(), "translation_vector": [0.1, 0.0, 1.2 + 0.001 * i]}}
         for i in range(n)]))
    return BetaEpisode(task, episode, n, pos, rot, command, state, segments, frames)
