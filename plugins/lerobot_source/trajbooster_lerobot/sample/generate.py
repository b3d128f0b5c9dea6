"""Write the bundled sample: a LeRobot v3 dataset of two SO-101 arms simulated in MuJoCo.

Each episode is a seeded script in joint space (both arms reach from a home pose to a random pose over the
table, close the gripper, and move on to a second pose while still holding), tracked by position servos in
MuJoCo at 500 Hz and recorded at :data:`FPS`. Columns, as LeRobot's SO-101 driver names them (bimanual
prefix ``left_`` / ``right_``):

* ``observation.state`` (12): measured joint positions; the five arm joints in degrees, ``*_gripper.pos``
  the jaw opening in percent (``100`` = jaw at :data:`JAW_OPEN` rad = open, ``0`` = jaw at 0 rad = closed);
* ``action`` (12): the commanded joint positions, same units;
* ``observation.ee_pose`` (12): the simulated ``gripper_frame_link`` pose of each arm in its own base frame
  (``base_link``), per arm ``x, y, z`` (m) and a rotation vector ``rx, ry, rz`` (rad), read from MuJoCo;
* ``observation.images.front``: the ``front`` camera, 96 x 128.

Regenerate with ``trajbooster lerobot-make-sample`` (it overwrites the packaged copy unless ``--out`` is
given); the result is deterministic up to the video encoder.
"""

from __future__ import annotations

import shutil
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from trajbooster_lerobot.sample.scene import ARM_JOINTS, GRIPPER_JOINT, SIDES

FPS = 30
IMAGE_HW = (96, 128)
JAW_OPEN = 1.5
"""Jaw angle (rad) written as ``gripper.pos = 100``; 0 rad is written as 0 (closed)."""
HOME = np.array([0.0, -1.2, 1.3, 0.9, 0.0])
"""Home pose of the five arm joints, rad (gripper above the table near the base)."""
REPO_ID = "trajbooster/so_arm_pair_sample"
SAMPLE_DIR = Path(__file__).resolve().parents[1] / "sample_data" / "so_arm_pair"
TASKS = ("reach forward with both arms and close the grippers",
         "pick up the red cube with both arms")


@dataclass(frozen=True)
class EpisodeScript:
    """Joint-space waypoints of one episode (rad), the times they are reached (s) and the task."""

    times: np.ndarray        # (K,)
    arm: np.ndarray          # (K, 2, 5)
    jaw: np.ndarray          # (K, 2)
    task: str


def episode_script(index: int, duration: float) -> EpisodeScript:
    """The seeded script of episode ``index``: home, reach (open), grasp (close), lift (closed)."""
    rng = np.random.default_rng(1000 + index)
    t = np.array([0.0, 0.3, 0.45, 0.6, 1.0]) * duration
    reach = HOME + np.stack([rng.uniform([-0.4, 0.5, -0.9, -0.3, -0.5], [0.4, 0.9, -0.5, 0.1, 0.5])
                             for _ in SIDES])
    reach[1, 0] *= -1  # mirrored pan: the right arm swings the other way
    lift = reach + np.stack([rng.uniform([-0.2, -0.5, 0.0, -0.2, -0.3], [0.2, -0.3, 0.2, 0.0, 0.3])
                             for _ in SIDES])
    arm = np.stack([np.stack([HOME, HOME]), reach, reach, lift, lift])
    jaw = np.array([[JAW_OPEN * 0.3] * 2, [JAW_OPEN] * 2, [0.1] * 2, [0.1] * 2, [0.1] * 2])
    return EpisodeScript(t, arm, jaw, TASKS[index % len(TASKS)])


def _min_jerk(times: np.ndarray, values: np.ndarray, t: float) -> np.ndarray:
    k = int(np.clip(np.searchsorted(times, t, side="right") - 1, 0, len(times) - 2))
    s = np.clip((t - times[k]) / (times[k + 1] - times[k]), 0.0, 1.0)
    w = 10 * s**3 - 15 * s**4 + 6 * s**5
    return values[k] + w * (values[k + 1] - values[k])


def _to_columns(arm: np.ndarray, jaw: np.ndarray) -> np.ndarray:
    """(2, 5) rad + (2,) rad -> the 12 recorded values (degrees, percent)."""
    out = []
    for h in range(2):
        out += list(np.degrees(arm[h])) + [100.0 * jaw[h] / JAW_OPEN]
    return np.asarray(out, np.float32)


def column_names() -> list[str]:
    """Channel names of ``observation.state`` and ``action``."""
    return [f"{s}_{j}.pos" for s in SIDES for j in (*ARM_JOINTS, GRIPPER_JOINT)]


def pose_names() -> list[str]:
    """Channel names of ``observation.ee_pose``."""
    return [f"{s}_{c}" for s in SIDES for c in ("x", "y", "z", "rx", "ry", "rz")]


def features() -> dict:
    """LeRobot feature spec of the sample."""
    h, w = IMAGE_HW
    return {
        "observation.state": {"dtype": "float32", "shape": (12,), "names": column_names()},
        "action": {"dtype": "float32", "shape": (12,), "names": column_names()},
        "observation.ee_pose": {"dtype": "float32", "shape": (12,), "names": pose_names()},
        "observation.images.front": {"dtype": "video", "shape": (h, w, 3), "names": ["height", "width", "channels"]},
    }


def simulate(script: EpisodeScript, num_frames: int, render: bool = True) -> dict[str, np.ndarray]:
    """Run one episode; returns per-frame ``state``, ``action``, ``ee_pose`` (T, 12) and ``front`` images."""
    import mujoco
    from scipy.spatial.transform import Rotation

    from trajbooster_lerobot.sample.scene import BASES, build_model

    model = build_model()
    data = mujoco.MjData(model)
    qadr = {(s, j): model.jnt_qposadr[model.joint(f"{s}_{j}").id] for s in SIDES for j in (*ARM_JOINTS, GRIPPER_JOINT)}
    act = {(s, j): model.actuator(f"{s}_{j}").id for s in SIDES for j in (*ARM_JOINTS, GRIPPER_JOINT)}
    arm0, jaw0 = script.arm[0], script.jaw[0]
    for h, s in enumerate(SIDES):
        for k, j in enumerate(ARM_JOINTS):
            data.qpos[qadr[s, j]] = arm0[h, k]
        data.qpos[qadr[s, GRIPPER_JOINT]] = jaw0[h]
    mujoco.mj_forward(model, data)
    renderer = mujoco.Renderer(model, *IMAGE_HW) if render else None
    substeps = round(1.0 / FPS / model.opt.timestep)
    out: dict[str, list] = {"state": [], "action": [], "ee_pose": [], "front": []}
    sites = [model.site(f"{s}_ee").id for s in SIDES]
    for i in range(num_frames):
        t = i / FPS
        mujoco.mj_forward(model, data)  # mj_step leaves positions of bodies and sites from before its update
        arm_cmd = _min_jerk(script.times, script.arm, t)
        jaw_cmd = _min_jerk(script.times, script.jaw, t)
        arm_meas = np.array([[data.qpos[qadr[s, j]] for j in ARM_JOINTS] for s in SIDES])
        jaw_meas = np.array([data.qpos[qadr[s, GRIPPER_JOINT]] for s in SIDES])
        out["state"].append(_to_columns(arm_meas, jaw_meas))
        out["action"].append(_to_columns(arm_cmd, jaw_cmd))
        pose = []
        for h, s in enumerate(SIDES):
            p = data.site_xpos[sites[h]] - np.asarray(BASES[s])  # bases carry no rotation
            rv = Rotation.from_matrix(data.site_xmat[sites[h]].reshape(3, 3)).as_rotvec()
            pose += [*p, *rv]
        out["ee_pose"].append(np.asarray(pose, np.float32))
        if renderer is not None:
            renderer.update_scene(data, "front")
            out["front"].append(renderer.render().copy())
        for h, s in enumerate(SIDES):
            for k, j in enumerate(ARM_JOINTS):
                data.ctrl[act[s, j]] = arm_cmd[h, k]
            data.ctrl[act[s, GRIPPER_JOINT]] = jaw_cmd[h]
        mujoco.mj_step(model, data, nstep=substeps)
    if renderer is not None:
        renderer.close()
    return {k: np.stack(v) for k, v in out.items() if v}


def write_sample(out: Path = SAMPLE_DIR, num_episodes: int = 2, duration: float = 3.0) -> Path:
    """Simulate ``num_episodes`` episodes of ``duration`` s and write them as a LeRobot v3 dataset at ``out``
    (replaced when it exists). Returns ``out``."""
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    out = Path(out)
    tmp = out.with_name(out.name + ".tmp")
    shutil.rmtree(tmp, ignore_errors=True)
    ds = LeRobotDataset.create(REPO_ID, fps=FPS, features=features(), root=tmp, robot_type="bi_so101_follower",
                               use_videos=True, vcodec="libsvtav1")
    num_frames = int(round(duration * FPS))
    for e in range(num_episodes):
        script = episode_script(e, duration)
        rec = simulate(script, num_frames)
        for i in range(num_frames):
            ds.add_frame({"observation.state": rec["state"][i], "action": rec["action"][i],
                          "observation.ee_pose": rec["ee_pose"][i], "observation.images.front": rec["front"][i],
                          "task": script.task})
        ds.save_episode()
    ds.finalize()
    shutil.rmtree(out, ignore_errors=True)
    tmp.rename(out)
    return out
