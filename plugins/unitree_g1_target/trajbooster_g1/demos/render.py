"""Render retargeted G1 episodes: the head (D435) camera for demonstrations, a chase camera for reports.

Both replay the episode kinematically (:class:`~trajbooster_g1.demos.replay.Replayer`) in a scene model
(:func:`~trajbooster_g1.demos.scene.build_scene_model`). The object is a *scripted attachment*, not simulated
grasp physics: when a hand's closure (from its measured Dex-3 joints, :class:`~trajbooster_g1.dex3.Dex3Mapper`
inverse) rises above 0.5 with its grasp point within :data:`ATTACH_RADIUS` of the object, the object is rigidly
attached to that wrist with their relative pose at that moment; when the closure falls below 0.5 the object is
set down upright on the support surface below it (not on a board above it). Shadows and reflections are off
(they cost ~1 s per frame with software EGL).
"""

from __future__ import annotations

import mujoco
import numpy as np

from trajbooster.core.types import JointTrajectory, TargetEpisode
from trajbooster_g1.demos.replay import Replayer
from trajbooster_g1.demos.scene import HEAD_CAMERA, OBJECT_BODY, DemoScene, build_scene_model
from trajbooster_g1.demos.tasks import GRASP_OFFSET
from trajbooster_g1.dex3 import Dex3Mapper, Dex3MapperConfig
from trajbooster_g1.robot import names

ATTACH_RADIUS = 0.08
"""Largest distance (m) between a closing hand's grasp point and the object centre for a grasp."""
RELEASE_TOLERANCE = 0.05
"""A released object lands on the highest support whose top is at most this far (m) above its bottom."""


def hand_closure(ep: TargetEpisode) -> np.ndarray:
    """``(T, 2)`` closure in [0, 1] of the measured hand joints (Dex-3 default open/closed poses)."""
    cols = ep.state_layout.indices(names.HAND_JOINTS)
    return Dex3Mapper(Dex3MapperConfig()).inverse(JointTrajectory(names.HAND_JOINTS, ep.state[:, cols]))


class ObjectTracker:
    """Pose of the scene's object through an episode (scripted attachment, see the module docstring).

    Args:
        scene: The scene; the object starts at ``scene.obj.start``, upright.
    """

    def __init__(self, scene: DemoScene):
        self.scene = scene
        self.pos = np.asarray(scene.obj.start, float).copy()
        self.quat = np.array([1.0, 0.0, 0.0, 0.0])
        self.held: int | None = None
        self.rel_pos = np.zeros(3)
        self.rel_quat = np.array([1.0, 0.0, 0.0, 0.0])
        self.grasps = 0

    def update(self, ee_pos: np.ndarray, ee_mat: np.ndarray, closure: np.ndarray) -> None:
        """Advance one frame given both wrists ``(2, 3)``, ``(2, 3, 3)`` (world) and closure ``(2,)``."""
        ee_quat = np.zeros((2, 4))
        for h in range(2):
            mujoco.mju_mat2Quat(ee_quat[h], ee_mat[h].ravel())
        if self.held is not None and closure[self.held] < 0.5:
            self._release()
        if self.held is None:
            for h in range(2):
                grasp = ee_pos[h] + ee_mat[h] @ np.asarray(GRASP_OFFSET[h])
                if closure[h] > 0.5 and np.linalg.norm(grasp - self.pos) < ATTACH_RADIUS:
                    self.held, self.grasps = h, self.grasps + 1
                    self.rel_pos = ee_mat[h].T @ (self.pos - ee_pos[h])
                    inv = np.zeros(4)
                    mujoco.mju_negQuat(inv, ee_quat[h])
                    mujoco.mju_mulQuat(self.rel_quat, inv, self.quat)
                    break
        if self.held is not None:
            h = self.held
            self.pos = ee_pos[h] + ee_mat[h] @ self.rel_pos
            mujoco.mju_mulQuat(self.quat, ee_quat[h], self.rel_quat)

    def _release(self) -> None:
        w, x, y, z = self.quat
        yaw = np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
        self.quat = np.array([np.cos(yaw / 2), 0.0, 0.0, np.sin(yaw / 2)])
        # the highest top under the object's bottom (give or take RELEASE_TOLERANCE), not a board above it
        bottom = self.pos[2] - self.scene.obj.half[2]
        self.pos[2] = self.scene.surface_below(self.pos[:2], bottom + RELEASE_TOLERANCE) + self.scene.obj.half[2]
        self.held = None


def _chase_camera(data: mujoco.MjData, pelvis: int) -> mujoco.MjvCamera:
    cam = mujoco.MjvCamera()
    cam.distance, cam.azimuth, cam.elevation = 2.3, 145.0, -18.0
    cam.lookat[:] = data.xpos[pelvis] + np.array([0.2, 0.0, -0.1])
    return cam


def render_episode(ep: TargetEpisode, height: int, width: int, scene: DemoScene | None = None,
                   camera: str = "chase", model: mujoco.MjModel | None = None) -> np.ndarray:
    """Replay ``ep`` and render every frame.

    Args:
        ep: A retargeted episode with the ``g1_hierarchical`` state layout.
        height: Frame height (px).
        width: Frame width (px).
        scene: Support boxes and object to show; None shows the robot on the floor.
        camera: ``"chase"`` (follows the pelvis from the front left) or ``"head"`` (the D435 on the torso).
        model: A prebuilt :func:`build_scene_model` model for ``scene`` (built when None).

    Returns:
        ``(T, height, width, 3)`` uint8 RGB frames.

    Raises:
        EpisodeError: the episode's state lacks the joints or pelvis pose to replay.
        ValueError: unknown camera.
    """
    if camera not in ("chase", HEAD_CAMERA):
        raise ValueError(f"unknown camera {camera!r}; cameras are ['chase', '{HEAD_CAMERA}']")
    model = model or build_scene_model(scene, (height, width))
    replay = Replayer(model)
    qpos = replay.qpos(ep)
    data = mujoco.MjData(model)
    tracker = ObjectTracker(scene) if scene is not None else None
    closure = hand_closure(ep) if scene is not None else None
    mocap = int(model.body(OBJECT_BODY).mocapid[0]) if scene is not None else -1
    pelvis = model.body(names.PELVIS_BODY).id
    sites = replay.sites
    frames = np.empty((ep.num_frames, height, width, 3), np.uint8)
    with mujoco.Renderer(model, height, width) as renderer:
        for t in range(ep.num_frames):
            data.qpos[:] = qpos[t]
            mujoco.mj_kinematics(model, data)
            if tracker is not None:
                tracker.update(data.site_xpos[sites], data.site_xmat[sites].reshape(2, 3, 3), closure[t])
                data.mocap_pos[mocap], data.mocap_quat[mocap] = tracker.pos, tracker.quat
                mujoco.mj_kinematics(model, data)
            mujoco.mj_comPos(model, data)
            mujoco.mj_camlight(model, data)  # camera and light poses (mj_kinematics leaves them stale)
            cam = _chase_camera(data, pelvis) if camera == "chase" else HEAD_CAMERA
            renderer.update_scene(data, cam)
            renderer.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = False
            renderer.scene.flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = False
            frames[t] = renderer.render()
    return frames


def render_target_episode(ep: TargetEpisode, height: int, width: int, scene: DemoScene | None = None) -> np.ndarray:
    """Chase-camera replay of a retargeted episode, for the run report's side-by-side video.

    Reads the state groups ``left_arm``, ``right_arm``, ``left_hand``, ``right_hand``, ``legs`` and
    ``base_pose``; the waist is fitted to the recorded wrist poses (:mod:`.replay`).

    Args:
        ep: The episode.
        height: Frame height (px).
        width: Frame width (px).
        scene: Optional support boxes and object.

    Returns:
        ``(T, height, width, 3)`` uint8 RGB frames.
    """
    return render_episode(ep, height, width, scene, camera="chase")
