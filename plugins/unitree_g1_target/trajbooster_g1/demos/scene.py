"""Demonstration scenes: the G1, a support box (table or shelf) and one object, with a head camera.

The scene is for rendering only: the support boxes and the object do not collide with anything, and the
object is a mocap body whose pose the renderer sets every frame (see :mod:`.render`). Frames are the target
workspace frame (= MuJoCo world): origin on the floor below the pelvis at the start, x forward, z up.

The head camera sits where the URDF's fixed ``d435_joint`` puts the RealSense D435 on the ``torso_link``
(0.0576, 0.0175, 0.4299 m, pitched 0.831 rad down). URDF import drops fixed-joint frames, so the camera is
added to the MjSpec on ``torso_link`` with that pose. A URDF sensor frame looks along its x axis with z up;
a MuJoCo camera looks along its -z axis with y up, so camera axes (x, y, z) = link axes (-y, z, -x).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import mujoco
import numpy as np
from scipy.spatial.transform import Rotation

from trajbooster_g1.robot import names
from trajbooster_g1.robot.mj_model import MjModelOptions, build_spec

HEAD_CAMERA = "head"
"""Name of the head (D435) camera in scene models."""
D435_POS = (0.0576235, 0.01753, 0.42987)
"""D435 position in ``torso_link`` (m), from the URDF's ``d435_joint``."""
D435_PITCH = 0.8307767239493009
"""D435 pitch in ``torso_link`` (rad, positive = looking down), from the URDF."""
HEAD_FOVY = 58.0
"""Vertical field of view of the head camera (deg); the D435 colour camera has about 42 x 69 deg."""
OBJECT_BODY = "object"
"""Name of the mocap body carrying the object."""
MESH_CELL = 0.008
"""Vertex-clustering cell of the rendering meshes (m). The URDF's STL meshes have ~19k faces each (461k in
all); software EGL (llvmpipe) is bound by vertex work, so clustering vertices on an 8 mm grid (46k faces)
cuts the render time ~4x with no visible change at 128-320 px."""


@dataclass(frozen=True)
class Box:
    """A static box (table top, shelf board or cabinet).

    Attributes:
        center: ``(3,)`` centre in the workspace frame (m).
        half: ``(3,)`` half sizes (m).
        rgba: Colour.
    """

    center: tuple[float, float, float]
    half: tuple[float, float, float]
    rgba: tuple[float, float, float, float] = (0.55, 0.4, 0.28, 1.0)

    @property
    def top(self) -> float:
        """Height of the top face above the floor (m)."""
        return float(self.center[2] + self.half[2])

    def covers(self, xy: np.ndarray) -> bool:
        """True when the point ``xy`` ``(2,)`` lies over the box's footprint."""
        return bool(np.all(np.abs(np.asarray(xy)[:2] - self.center[:2]) <= self.half[:2]))


@dataclass(frozen=True)
class SceneObject:
    """The manipulated object, upright.

    Attributes:
        kind: ``"cup"`` or ``"can"`` (cylinders) or ``"box"``.
        half: ``(3,)`` half sizes (m): radius, radius, half height for cylinders.
        start: ``(3,)`` initial centre in the workspace frame (m).
        rgba: Colour.
    """

    kind: str
    half: tuple[float, float, float]
    start: tuple[float, float, float]
    rgba: tuple[float, float, float, float] = (0.85, 0.2, 0.15, 1.0)


@dataclass(frozen=True)
class DemoScene:
    """Support boxes and one object in front of the G1.

    Attributes:
        supports: Static boxes.
        obj: The object.
    """

    supports: tuple[Box, ...]
    obj: SceneObject

    def surface_below(self, xy: np.ndarray, height: float | None = None) -> float:
        """Height of the highest support top under ``xy`` (0 = the floor), m; with ``height``, only tops at or
        below it count (a shelf board above the point is not under it)."""
        tops = [b.top for b in self.supports if b.covers(xy) and (height is None or b.top <= height)]
        return max(tops, default=0.0)


def head_camera_quat() -> np.ndarray:
    """``(4,)`` wxyz orientation of the MuJoCo head camera in ``torso_link``."""
    link = Rotation.from_euler("y", D435_PITCH)
    cam_in_link = Rotation.from_matrix(np.array([[0.0, 0.0, -1.0], [-1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]))
    x, y, z, w = (link * cam_in_link).as_quat()
    return np.array([w, x, y, z])


def decimate(vertices: np.ndarray, faces: np.ndarray, cell: float) -> tuple[np.ndarray, np.ndarray]:
    """Vertex-clustering mesh simplification: vertices in one grid cell merge into their mean.

    Args:
        vertices: ``(V, 3)`` float positions (m).
        faces: ``(F, 3)`` int vertex indices.
        cell: Grid cell size (m).

    Returns:
        ``(V', 3)`` vertices and ``(F', 3)`` faces; faces that collapse to an edge or point are dropped.
    """
    key = np.floor(np.asarray(vertices) / cell).astype(np.int64)
    _, inv = np.unique(key, axis=0, return_inverse=True)
    inv = inv.ravel()
    out = np.zeros((int(inv.max()) + 1, 3))
    np.add.at(out, inv, vertices)
    out /= np.bincount(inv)[:, None]
    f = inv[np.asarray(faces)]
    keep = (f[:, 0] != f[:, 1]) & (f[:, 1] != f[:, 2]) & (f[:, 0] != f[:, 2])
    return out, np.unique(f[keep], axis=0)


@functools.lru_cache(maxsize=128)
def _light_mesh(path: str, cell: float) -> tuple[tuple[float, ...], tuple[int, ...]]:
    import trimesh

    tm = trimesh.load(path, force="mesh", process=False)
    v, f = decimate(np.asarray(tm.vertices, float), np.asarray(tm.faces), cell)
    return tuple(v.ravel().tolist()), tuple(f.ravel().tolist())


def camera_spec(image_size: tuple[int, int], mesh_cell: float | None = MESH_CELL) -> mujoco.MjSpec:
    """The G1 MjSpec (default model options) with the head camera, an offscreen buffer of at least
    ``image_size`` ``(H, W)`` and, unless ``mesh_cell`` is None, the robot meshes simplified on that grid (m)."""
    spec = build_spec(MjModelOptions())
    if mesh_cell is not None:
        for mesh in spec.meshes:
            if mesh.file:
                vert, face = _light_mesh(mesh.file, float(mesh_cell))
                mesh.file = ""
                mesh.uservert, mesh.userface = list(vert), list(face)
    spec.visual.global_.offheight = max(int(image_size[0]), 960)
    spec.visual.global_.offwidth = max(int(image_size[1]), 1280)
    spec.body(names.TORSO_BODY).add_camera(name=HEAD_CAMERA, pos=list(D435_POS), quat=list(head_camera_quat()),
                                           fovy=HEAD_FOVY)
    return spec


def build_scene_model(scene: DemoScene | None, image_size: tuple[int, int] = (480, 640),
                      mesh_cell: float | None = MESH_CELL) -> mujoco.MjModel:
    """Compile the G1 model with the head camera, the scene's boxes and its object (a mocap body).

    Args:
        scene: Supports and object; None gives the robot and floor only (plus the camera).
        image_size: Largest ``(H, W)`` offscreen frame the model must allow.
        mesh_cell: Simplify the robot meshes on this grid (m, see :data:`MESH_CELL`); None keeps them.

    Returns:
        A compiled model, for rendering only. Support and object geoms are visual only
        (``contype = conaffinity = 0``).
    """
    spec = camera_spec(image_size, mesh_cell)
    if scene is not None:
        for i, b in enumerate(scene.supports):
            spec.worldbody.add_geom(name=f"support{i}", type=mujoco.mjtGeom.mjGEOM_BOX, pos=list(b.center),
                                    size=list(b.half), rgba=list(b.rgba), contype=0, conaffinity=0)
        o = scene.obj
        body = spec.worldbody.add_body(name=OBJECT_BODY, mocap=True, pos=list(o.start))
        if o.kind == "box":
            body.add_geom(type=mujoco.mjtGeom.mjGEOM_BOX, size=list(o.half), rgba=list(o.rgba),
                          contype=0, conaffinity=0)
        elif o.kind in ("cup", "can"):
            body.add_geom(type=mujoco.mjtGeom.mjGEOM_CYLINDER, size=[o.half[0], o.half[2], 0.0],
                          rgba=list(o.rgba), contype=0, conaffinity=0)
        else:
            raise ValueError(f"unknown object kind {o.kind!r}; kinds are ['box', 'can', 'cup']")
    return spec.compile()
