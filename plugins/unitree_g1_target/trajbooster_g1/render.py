"""Offscreen rendering of G1 episodes to RGB frames (``MUJOCO_GL=egl`` for headless machines).

Two sources: a saved joint trajectory (npz, replayed kinematically) and a quick demo motion (the arms trace
circles with the IK while the hands open and close, simulated with the pelvis fixed).

Trajectory npz keys: ``joint_names`` ``(J,)`` str, ``positions`` ``(T, J)`` rad, ``fps`` scalar (Hz);
optional ``base_pos`` ``(T, 3)`` m and ``base_quat`` ``(T, 4)`` wxyz of the pelvis in the world.
"""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np

from trajbooster.core.errors import EpisodeError
from trajbooster_g1.dex3 import Dex3Mapper, Dex3MapperConfig
from trajbooster_g1.ik import DlsArmIK, DlsArmIKConfig
from trajbooster_g1.robot import names
from trajbooster_g1.robot.mj_model import MjModelOptions, compiled_model
from trajbooster_g1.sim import SimConfig, VecSim


class _Camera:
    def __init__(self, model: mujoco.MjModel, width: int, height: int, shadows: bool = False):
        self.shadows = shadows
        self.renderer = mujoco.Renderer(model, height, width)
        self.cam = mujoco.MjvCamera()
        self.cam.distance, self.cam.azimuth, self.cam.elevation = 2.4, 150.0, -15.0

    def frame(self, data: mujoco.MjData) -> np.ndarray:
        self.cam.lookat[:] = data.xpos[1] + np.array([0.0, 0.0, -0.2])
        self.renderer.update_scene(data, self.cam)
        # Shadows and reflections cost ~1 s per frame with software EGL (llvmpipe); plain shading is enough.
        self.renderer.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = self.shadows
        self.renderer.scene.flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = self.shadows
        return self.renderer.render().copy()


def load_trajectory(path: Path) -> dict[str, np.ndarray]:
    """Read and check a trajectory npz.

    Raises:
        EpisodeError: a key is missing or has the wrong shape; names the file and the field.
    """
    try:
        with np.load(path, allow_pickle=False) as z:
            data = {k: z[k] for k in z.files}
    except (OSError, ValueError) as exc:
        raise EpisodeError(f"cannot read npz: {exc}", file=str(path)) from None
    for key in ("joint_names", "positions", "fps"):
        if key not in data:
            raise EpisodeError("missing key", file=str(path), field=key)
    jn = [str(n) for n in data["joint_names"]]
    pos = data["positions"]
    if pos.ndim != 2 or pos.shape[1] != len(jn):
        raise EpisodeError(f"must be (T, {len(jn)}), got {pos.shape}", file=str(path), field="positions")
    unknown = set(jn) - set(names.ALL_JOINTS)
    if unknown:
        raise EpisodeError(f"unknown G1 joints {sorted(unknown)}", file=str(path), field="joint_names")
    t = len(pos)
    for key, dim in (("base_pos", 3), ("base_quat", 4)):
        if key in data and data[key].shape != (t, dim):
            raise EpisodeError(f"must be ({t}, {dim}), got {data[key].shape}", file=str(path), field=key)
    if not np.all(np.isfinite(pos)):
        raise EpisodeError("holds NaN or inf", file=str(path), field="positions")
    data["joint_names"] = np.array(jn)
    return data


def render_trajectory(traj: dict[str, np.ndarray], width: int = 640, height: int = 480) -> list[np.ndarray]:
    """Kinematic replay of a trajectory (see :func:`load_trajectory`): one frame per row."""
    model = compiled_model(MjModelOptions())
    data = mujoco.MjData(model)
    adr = [model.joint(str(n)).qposadr[0] for n in traj["joint_names"]]
    cam = _Camera(model, width, height)
    sim = VecSim(1)
    frames = []
    for t, row in enumerate(traj["positions"]):
        data.qpos[:] = sim.datas[0].qpos
        data.qpos[adr] = row
        data.qpos[:3] = traj["base_pos"][t] if "base_pos" in traj else [0, 0, sim.standing_height]
        data.qpos[3:7] = traj["base_quat"][t] if "base_quat" in traj else [1, 0, 0, 0]
        mujoco.mj_forward(model, data)
        frames.append(cam.frame(data))
    return frames


def demo_motion(seconds: float = 4.0, fps: float = 25.0, width: int = 640, height: int = 480
                ) -> tuple[list[np.ndarray], dict[str, np.ndarray]]:
    """Simulate the demo (pelvis fixed): wrists trace 8 cm circles in front of the chest, hands open/close.

    Returns:
        The frames and the recorded trajectory (npz layout of :func:`load_trajectory`).
    """
    sim = VecSim(1, SimConfig(model=MjModelOptions(fixed_base=True)))
    ik = DlsArmIK(DlsArmIKConfig())
    ik.reset(1)
    hands = Dex3Mapper(Dex3MapperConfig())
    cam = _Camera(sim.model, width, height)
    centre = np.array([[0.30, 0.20, 0.05], [0.30, -0.20, 0.05]])  # pelvis frame (m)
    quat = np.tile([np.cos(np.pi / 4), 0.0, np.sin(np.pi / 4), 0.0], (1, 2, 1))  # palms forward-down
    every = max(1, int(round(1.0 / (fps * sim.dt))))
    frames, rows = [], []
    obs = sim.observe()
    for k in range(int(seconds / sim.dt)):
        ph = 2 * np.pi * k * sim.dt / 2.0
        offset = 0.08 * np.array([0.0, np.cos(ph), np.sin(ph)])
        target = (centre + offset * np.array([[1.0], [-1.0]]))[None]
        q_arm = ik.step(target, quat)
        closure = 0.5 - 0.5 * np.cos(np.full((1, 2), ph))
        sim.set_targets(q_arm, ik.joint_names)
        sim.set_targets(hands.map(closure).positions, hands.joint_names)
        obs = sim.step()
        if k % every == 0:
            frames.append(cam.frame(sim.datas[0]))
            rows.append(obs.joint_pos[0].copy())
    traj = {"joint_names": np.array(sim.joint_names), "positions": np.array(rows), "fps": np.array(fps)}
    return frames, traj


def episode_trajectory(episode) -> dict:
    """The joint trajectory :func:`render_trajectory` takes, from a retargeted G1 TargetEpisode: its state's
    arm, hand and leg joints, the waist from ``extras`` when recorded, and the pelvis pose."""
    from trajbooster_g1.robot import names

    lay = episode.state_layout
    joint_names = [n for g in ("left_arm", "right_arm", "left_hand", "right_hand", "legs") for n in lay.group(g).names]
    pos = episode.state[:, lay.indices(joint_names)].astype(float)
    if "waist" in episode.extras:
        joint_names += list(names.WAIST_JOINTS)
        pos = np.concatenate([pos, np.asarray(episode.extras["waist"], float)], 1)
    pose = episode.state[:, lay.slice("base_pose")].astype(float)
    return {"joint_names": np.array(joint_names), "positions": pos, "fps": episode.fps,
            "base_pos": pose[:, :3], "base_quat": pose[:, 3:]}
