"""Generator of the bundled sample dataset in the exact Agibot-World raw layout.

``generate(out, seed)`` writes ``task_info/``, ``proprio_stats/``, ``observations/`` and ``parameters/`` for
the tasks of :data:`~trajbooster_agibot.sample.tasks.TASKS`, shaped like a real AgiBot-World Beta download
(see the sample's README): size-0 "not recorded" datasets, action index arrays shorter than the state,
exclusive subtask ends, the Beta gripper state (35 mm open .. larger = more closed) beside the commanded
0..1 closure, AV1 head video, fisheye wrist cameras in the dexterous-hand episode, camera parameter files.
The same seed gives the same arrays and task JSON, and (one encoder thread) the same video. Flange poses
are those the MuJoCo model reaches (checked against the script to 1e-6 m); the grasp centre is
:data:`~.arm.TCP_OFFSET` m along the flange z axis, the reader's default offset.
"""

from __future__ import annotations

import fractions
import json
import logging
from pathlib import Path

import h5py
import numpy as np

from trajbooster.core import progress
from trajbooster.core.rotations import matrix_to_quat, wxyz_to_xyzw
from trajbooster.core.seeding import derive_seed
from trajbooster_agibot.camera_params import EXTRINSIC_SUFFIX, INTRINSIC_SUFFIX, camera_dirs
from trajbooster_agibot.layout import proprio_path, task_info_path, video_path
from trajbooster_agibot.sample import arm
from trajbooster_agibot.sample.scene import CAMERAS, FISHEYE_HW, SceneRenderer
from trajbooster_agibot.sample.tasks import OPEN_MM, TASKS, EpisodeScript, TaskSpec, min_jerk

log = logging.getLogger(__name__)
FPS = 30.0
IMAGE_HW = (480, 640)
DEX_CLOSED_RAD = 1.5
"""Finger flexion of a closed dexterous hand in the sample (matches the reader's default)."""
T0_NS = 1_735_689_600_000_000_000
"""First timestamp of the first episode, ns."""
STATE_OPEN_MM, STATE_CLOSED_MM = 35.0, 120.0
"""Beta gripper state of open and fully closed jaws, mm (a larger value is more closed on Beta)."""
VIDEO_STEMS = {False: {"head": "head_color", "hand_left": "hand_left_color", "hand_right": "hand_right_color"},
               True: {"head": "head_color", "hand_left": "hand_left_fisheye_color",
                      "hand_right": "hand_right_fisheye_color"}}
"""Video file stem per camera, for gripper (False) and dexterous-hand (True) episodes, as in Beta."""
NOT_RECORDED = ("/state/effector/force", "/state/end/angular", "/state/end/velocity", "/state/end/wrench",
                "/state/head/effort", "/state/head/velocity", "/state/joint/effort", "/state/joint/velocity",
                "/state/robot/orientation", "/state/robot/orientation_drift", "/state/robot/position",
                "/state/robot/position_drift", "/state/waist/effort", "/state/waist/velocity",
                "/action/effector/force", "/action/joint/effort", "/action/joint/velocity", "/action/robot/angular",
                "/action/robot/orientation", "/action/robot/position")
"""Datasets a real Beta file stores with shape (0,), float32."""


def _tracks(script: EpisodeScript, t: np.ndarray) -> dict[str, np.ndarray]:
    pos, rot, opening, joints = [], [], [], []
    for h in range(2):
        tcp, pitch, yaw, op = min_jerk(script.keys[h], t)
        r = arm.approach_rotation(pitch, yaw)
        flange = tcp - r[:, :, 0] * arm.TCP_OFFSET
        shoulder = np.tile([0.0, arm.SHOULDER_Y if h == 0 else -arm.SHOULDER_Y, script.shoulder_z], (len(t), 1))
        joints.append(arm.solve(shoulder, flange, r, h))
        pos.append(flange)
        rot.append(r)
        opening.append(op)
    return {"flange": np.stack(pos, 1), "rot": np.stack(rot, 1), "opening": np.stack(opening, 1),
            "joints": np.stack(joints, 1)}


def _object_track(script: EpisodeScript, t: np.ndarray, tcp: np.ndarray) -> np.ndarray:
    obj = np.empty((len(t), 3))
    cur = np.asarray(script.obj_start, float)
    held, offset = None, np.zeros(3)
    for i, ti in enumerate(t):
        hand = next((h for a, b, h in script.holds if a <= ti < b), None)
        if hand != held:
            if hand is not None:
                offset = cur - tcp[i, hand]
            held = hand
        if held is not None:
            cur = tcp[i, held] + offset
        obj[i] = cur
    return obj


ENCODERS = {
    "h264": ("libx264", {"crf": "30", "preset": "medium", "threads": "1", "g": "60"}),
    # Real AgiBot-World videos are AV1 yuv420p; libaom with one thread and no row-mt is deterministic.
    "av1": ("libaom-av1", {"crf": "45", "cpu-used": "8", "threads": "1", "row-mt": "0", "g": "60"}),
}


def _encode(path: Path, frames: list[np.ndarray], fps: float, codec: str = "h264") -> None:
    import av

    name, options = ENCODERS[codec]
    path.parent.mkdir(parents=True, exist_ok=True)
    with av.open(str(path), mode="w") as container:
        stream = container.add_stream(name, rate=fractions.Fraction(fps).limit_denominator(1000))
        stream.width, stream.height = frames[0].shape[1], frames[0].shape[0]
        stream.pix_fmt = "yuv420p"
        stream.thread_count = 1
        stream.options = dict(options)
        for f in frames:
            container.mux(stream.encode(av.VideoFrame.from_ndarray(f, format="rgb24")))
        container.mux(stream.encode())


def _write_h5(path: Path, arrays: dict[str, np.ndarray]) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    with h5py.File(path, "w", libver=("earliest", "v110"), track_order=True) as f:
        for key, value in arrays.items():
            f.create_dataset(key, data=value, track_times=False)


def _write_camera_parameters(out: Path, task: str, eid: str, scene: SceneRenderer, head_poses: list,
                             sizes: dict[str, tuple[int, int]]) -> None:
    """Intrinsics of every camera and per-frame extrinsics of the head, in AgiBot-World's file format."""
    folder = camera_dirs(out, task, eid)[0]
    folder.mkdir(parents=True, exist_ok=True)
    for cam, (h, w) in sizes.items():
        f = (h / 2) / np.tan(np.deg2rad(scene.fovy_deg(cam)) / 2)
        intr = {"fx": round(f, 4), "fy": round(f, 4), "ppx": w / 2, "ppy": h / 2, "width": w, "height": h,
                "k1": 0.0, "k2": 0.0, "p1": 0.0, "p2": 0.0, "k3": 0.0}
        (folder / f"{cam}{INTRINSIC_SUFFIX}").write_text(json.dumps({"intrinsic": intr}) + "\n")
    ext = [{"extrinsic": {"rotation_matrix": np.round(r, 6).tolist(), "translation_vector": np.round(t, 6).tolist()}}
           for r, t in head_poses]
    (folder / f"head{EXTRINSIC_SUFFIX}").write_text(json.dumps(ext) + "\n")


def _episode(spec: TaskSpec, k: int, dexterous: bool, seed: int, t0_ns: int, out: Path, eid: str,
             render: bool) -> dict:
    rng = np.random.default_rng(derive_seed(seed, "agibot-sample", spec.task_id, k))
    script = spec.script(rng)
    n = int(round(script.duration * FPS))
    jitter = rng.integers(-1_500_000, 1_500_001, size=n)
    jitter[0] = 0
    ts_ns = t0_ns + np.round(np.arange(n) * 1e9 / FPS).astype(np.int64) + jitter
    t = (ts_ns - ts_ns[0]) * 1e-9
    tr = _tracks(script, t)
    scene = SceneRenderer(script, *IMAGE_HW) if render else None
    frames: dict[str, list[np.ndarray]] = {c: [] for c in CAMERAS}
    sizes = {c: FISHEYE_HW if dexterous and c != "head" else IMAGE_HW for c in CAMERAS}
    head_poses = []
    tcp = tr["flange"] + tr["rot"][:, :, :, 0] * arm.TCP_OFFSET
    obj = _object_track(script, t, tcp)
    if scene is not None:
        for i in range(n):
            scene.set_state(tr["joints"][i], tr["opening"][i], obj[i])
            head_poses.append(scene.camera_pose("head"))
            if i in (0, n // 2, n - 1):  # the model reaches what the file says
                flange, _ = scene.site_positions()
                err = float(np.abs(flange - tr["flange"][i]).max())
                rerr = float(np.abs(scene.flange_rotations() - tr["rot"][i]).max())
                if err > 1e-6 or rerr > 1e-6:
                    raise RuntimeError(f"sample arm FK mismatch {err:.2e} m / {rerr:.2e} at frame {i} of {eid}")
            for cam in CAMERAS:
                frames[cam].append(scene.render(cam, sizes[cam]))
        _write_camera_parameters(out, spec.task_id, eid, scene, head_poses, sizes)
        scene.close()
        for cam in CAMERAS:
            _encode(video_path(out, spec.task_id, eid, VIDEO_STEMS[dexterous][cam]), frames[cam], FPS,
                    "av1" if cam == "head" else "h264")
    flange_rot = tr["rot"] @ arm.FLANGE_AXES  # the files' flange: approach along z
    quat_xyzw = wxyz_to_xyzw(matrix_to_quat(flange_rot))
    # Commanded closure (0 open .. 1 closed): fully closed once the jaws reach the object; the measured
    # state stops at the object's width, in Beta's direction (35 mm open, larger = more closed).
    command = np.clip((OPEN_MM - tr["opening"]) / (OPEN_MM - 45.0), 0.0, 1.0)
    measured = np.clip(1.0 - tr["opening"] / OPEN_MM, 0.0, 1.0)
    if dexterous:
        hand = np.zeros((n, 2, 6))
        hand[:, :, :5] = command[:, :, None] * DEX_CLOSED_RAD
        hand[:, :, 5] = 0.3  # thumb rotation held
        effector = hand.reshape(n, 12)
    else:
        effector = STATE_OPEN_MM + measured * (STATE_CLOSED_MM - STATE_OPEN_MM)
    lead = np.minimum(np.arange(n) + 3, n - 1)  # commands lead the measured state by 0.1 s
    lift = script.shoulder_z - 0.95
    every = np.arange(0, n, 10)
    late = np.arange(min(4 + k, n - 1), n)  # the arm controller starts sending a few frames in
    arrays = {
        "/timestamp": ts_ns,
        "/state/end/position": tr["flange"],
        "/state/end/orientation": quat_xyzw,
        "/state/effector/position": effector,
        "/state/joint/position": tr["joints"].reshape(n, 14),
        "/state/joint/current_value": np.round(tr["joints"].reshape(n, 14) * 0.8, 4),
        "/state/head/position": np.tile([0.0, script.head_pitch], (n, 1)),
        "/state/waist/position": np.tile([0.0, lift], (n, 1)),
        "/action/effector/position": (hand.reshape(n, 12) if dexterous else command)[lead],
        "/action/effector/index": np.arange(n),
        "/action/end/position": tr["flange"][lead],
        "/action/end/orientation": quat_xyzw[lead],
        # one episode of each task has an empty end index, as some real ones do
        "/action/end/index": late if k else np.zeros(0, np.int64),
        "/action/head/position": np.tile([0.0, script.head_pitch], (n, 1)),
        "/action/head/index": np.arange(n),
        "/action/joint/position": tr["joints"].reshape(n, 14)[lead],
        "/action/joint/index": late,
        "/action/robot/velocity": np.zeros((len(every), 2)),
        "/action/robot/index": every,
        "/action/waist/position": np.tile([0.0, lift], (n, 1)),
        "/action/waist/index": np.arange(n),
    }
    arrays.update({key: np.zeros(0, np.float32) for key in NOT_RECORDED})
    _write_h5(proprio_path(out, spec.task_id, eid), dict(sorted(arrays.items())))
    # end_frame is exclusive and consecutive segments share their boundary frame, as in AgiBot-World
    steps = [{"start_frame": int(np.searchsorted(t, a)), "end_frame": int(np.searchsorted(t, b)),
              "action_text": text, "skill": skill} for a, b, text, skill in script.steps]
    return {"episode_id": int(eid), "label_info": {"action_config": steps}, "task_name": spec.name,
            "init_scene_text": script.scene_text}


def generate(out: str | Path, seed: int = 0, task_ids: list[str] | None = None, render: bool = True) -> Path:
    """Write the sample dataset under ``out`` (created; existing files are overwritten).

    Args:
        out: Root folder.
        seed: Generator seed.
        task_ids: Generate only these tasks (all of :data:`TASKS` when None).
        render: Render and encode the head and wrist videos (MuJoCo, ``MUJOCO_GL=egl``).

    Returns:
        The root written.
    """
    out = Path(out)
    specs = [s for s in TASKS if task_ids is None or s.task_id in task_ids]
    total = sum(s.gripper_episodes + s.dexterous_episodes for s in specs)
    with progress.task("agibot sample", total=total) as bar:
        for ti, spec in enumerate(TASKS):
            if spec not in specs:
                continue
            entries = []
            kinds = [False] * spec.gripper_episodes + [True] * spec.dexterous_episodes
            for k, dex in enumerate(kinds):
                eid = f"{spec.task_id}{k:04d}"
                t0 = T0_NS + (ti * 100 + k) * 60_000_000_000
                entries.append(_episode(spec, k, dex, seed, t0, out, eid, render))
                bar.advance()
            path = task_info_path(out, spec.task_id)
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_text(json.dumps(entries, indent=2) + "\n")
    log.info("wrote %d episodes of %d tasks to %s", total, len(specs), out)
    return out
