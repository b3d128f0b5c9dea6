"""The physics scene of the task suite: the G1 with colliding Dex-3 hands, a support box and a free object.

One model serves every layout: the support is a shelf board (a mocap box 4 cm thick) moved to the layout's
height, so the hands can pass below it, the object is a free body placed on reset, and the goal
is a visual disc (mocap) the head camera sees. What collides with what (MuJoCo contype / conaffinity bits):

* floor (bit 1) with the feet, torso and pelvis (as in the bare G1 model) and with the object;
* object (bits 1 and 4) with the floor, the support and the hand links (palm, fingers, wrist);
* support (bit 4) with the object and the hands (a hand pressing into a table is stopped by it);
* hand links do not collide with each other or with the rest of the robot.

The object is a box (a carton): a cylinder standing on a box gets one contact point in MuJoCo and topples
by itself. Friction 1.2 on the object and fingers (rubber on painted metal is about 1), elliptic cones,
condim 4 (torsional friction) and MuJoCo's multi-point convex contacts (on by default since 3.x), so a two-finger-and-thumb grasp holds the
0.12 kg carton against gravity and rotation.
"""

from __future__ import annotations

import functools

import mujoco
import numpy as np

from trajbooster_g1.demos.scene import MESH_CELL, camera_spec
from trajbooster_g1.robot.mj_model import COLLISION_GROUP
from trajbooster_g1.tasksuite.layout import OBJECT_HALF, OBJECT_MASS, TaskLayout

SUPPORT_HALF = (0.225, 0.5, 0.02)
"""Shelf board half sizes (m): 45 cm deep, 1 m wide, 4 cm thick."""
SUPPORT_X = 0.465
"""Support centre ahead of the pelvis (m): its front edge 24 cm ahead, clear of the knees in a squat."""
GOAL_RADIUS = 0.05
"""Radius of the goal disc (m); also the success radius of a placement."""
FRICTION = 1.2
"""Sliding friction of the object and the hand links."""
HAND_BIT, FLOOR_BIT = 4, 1
GRASP_LINKS = ("thumb_2", "index_1", "middle_1")
"""Dex-3 links whose origins' mean is a hand's grasp centre (:meth:`SceneState.grasp_centres`)."""
START_JOINTS = {f"{side}_{j}_joint": v for side in ("left", "right")
                for j, v in (("elbow", -1.0), ("wrist_pitch", -0.6))}
"""Start pose of every task episode (rad, others as the G1 default): forearms raised and fingers up in front of
the chest, so the hands (x <= 0.15 m, z 0.95-1.3 m) start behind the shelf's front edge at any height. The
default pose holds the fingers forward at 0.85-0.9 m, inside a shelf at that height; a start with the forearms
lowered (fingers down) left the arm IK stuck 14-21 cm short of fingers-forward grasp poses."""


@functools.lru_cache(maxsize=4)
def task_model(image_size: tuple[int, int] = (128, 128), mesh_cell: float | None = MESH_CELL) -> mujoco.MjModel:
    """The compiled task-scene model, cached per process (treat it as read-only).

    Args:
        image_size: Largest ``(H, W)`` offscreen frame it must render.
        mesh_cell: Simplify the robot meshes on this grid (m) for faster software rendering; None keeps them.
    """
    spec = camera_spec(image_size, mesh_cell)
    spec.option.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    for g in spec.geoms:
        body = g.parent.name
        if g.group == COLLISION_GROUP and ("_hand_" in body or "_wrist_" in body):
            g.contype, g.conaffinity = HAND_BIT, 0
            g.friction = [FRICTION, 0.02, 0.001]
            g.condim = 4
    support = spec.worldbody.add_body(name="support", mocap=True, pos=[SUPPORT_X, 0.0, 0.5 - SUPPORT_HALF[2]])
    support.add_geom(name="support", type=mujoco.mjtGeom.mjGEOM_BOX, size=list(SUPPORT_HALF),
                     rgba=[0.55, 0.4, 0.28, 1.0], contype=HAND_BIT, conaffinity=HAND_BIT, friction=[0.8, 0.01, 0.001])
    goal = spec.worldbody.add_body(name="goal", mocap=True, pos=[0.4, 0.0, 0.5])
    goal.add_geom(name="goal", type=mujoco.mjtGeom.mjGEOM_CYLINDER, size=[GOAL_RADIUS, 0.001, 0.0],
                  rgba=[0.15, 0.35, 0.95, 1.0], contype=0, conaffinity=0)
    obj = spec.worldbody.add_body(name="object", pos=[0.4, -0.2, 0.6])
    obj.add_freejoint(name="object_free")
    obj.add_geom(name="object", type=mujoco.mjtGeom.mjGEOM_BOX, size=list(OBJECT_HALF),
                 mass=OBJECT_MASS, rgba=[0.85, 0.15, 0.15, 1.0], contype=FLOOR_BIT | HAND_BIT,
                 conaffinity=FLOOR_BIT | HAND_BIT, friction=[FRICTION, 0.02, 0.001], condim=4)
    return spec.compile()


def render_view(renderer: mujoco.Renderer, data: mujoco.MjData, camera: str) -> np.ndarray:
    """``(H, W, 3)`` uint8 frame of ``camera`` with visual geoms only and no shadows, reflections or skybox:
    under software EGL (llvmpipe) shadows cost 15x the rest (0.30 s against 0.019 s per 128 px frame)."""
    opt = mujoco.MjvOption()
    opt.geomgroup[:] = 0
    opt.geomgroup[0] = opt.geomgroup[1] = 1
    renderer.update_scene(data, camera=camera, scene_option=opt)
    for flag in (mujoco.mjtRndFlag.mjRND_SHADOW, mujoco.mjtRndFlag.mjRND_REFLECTION, mujoco.mjtRndFlag.mjRND_SKYBOX):
        renderer.scene.flags[flag] = 0
    return renderer.render().copy()


class SceneState:
    """Addresses of the scene's bodies in a :func:`task_model` model."""

    def __init__(self, model: mujoco.MjModel):
        """Find the scene's bodies in ``model`` (a :func:`task_model`)."""
        self.model = model
        self.obj_q = int(model.joint("object_free").qposadr[0])
        self.obj_v = int(model.joint("object_free").dofadr[0])
        self.support_mocap = int(model.body("support").mocapid[0])
        self.goal_mocap = int(model.body("goal").mocapid[0])
        self.finger_bodies = {side: [int(model.body(f"{side}_hand_{f}_link").id) for f in GRASP_LINKS]
                              for side in ("left", "right")}

    def place(self, data: mujoco.MjData, layout: TaskLayout) -> None:
        """Put the support, the goal disc and the object (at rest) where ``layout`` says; then forward."""
        self.place_static(data, layout)
        data.qpos[self.obj_q:self.obj_q + 3] = layout.obj
        data.qpos[self.obj_q + 3:self.obj_q + 7] = (1.0, 0.0, 0.0, 0.0)
        data.qvel[self.obj_v:self.obj_v + 6] = 0.0
        mujoco.mj_forward(self.model, data)

    def place_static(self, data: mujoco.MjData, layout: TaskLayout) -> None:
        """Put the support and the goal disc (mocap bodies) where ``layout`` says."""
        data.mocap_pos[self.support_mocap] = (SUPPORT_X, 0.0, layout.surface - SUPPORT_HALF[2])
        data.mocap_pos[self.goal_mocap] = (layout.goal[0], layout.goal[1], layout.surface + 0.001)

    def grasp_centres(self, data: mujoco.MjData) -> np.ndarray:
        """``(2, 3)`` grasp centre of the left and right hand (m): the mean of the distal thumb, index and
        middle link origins, where a carton sits when the hand closes on it."""
        return np.array([data.xpos[ids].mean(axis=0) for ids in self.finger_bodies.values()])

    def hand_gap(self, data: mujoco.MjData) -> float:
        """Distance (m) from the object's centre to the nearer grasp centre, at ``data``'s kinematics."""
        obj = data.qpos[self.obj_q:self.obj_q + 3]
        return float(np.linalg.norm(self.grasp_centres(data) - obj, axis=1).min())

    def closest_approach(self, qpos: np.ndarray) -> float:
        """Nearest any grasp centre came to the object's centre (m) over recorded configurations ``(S, nq)``."""
        d = mujoco.MjData(self.model)
        best = np.inf
        for q in qpos:
            d.qpos[:] = q
            mujoco.mj_kinematics(self.model, d)
            best = min(best, self.hand_gap(d))
        return best

    def object_pose(self, data: mujoco.MjData) -> np.ndarray:
        """``(7,)`` object position (m) and wxyz orientation."""
        return data.qpos[self.obj_q:self.obj_q + 7].copy()
