"""MuJoCo scene of the sample robot (a simple wheeled dual-arm torso, written here, not the G1).

The torso sits at a fixed lift per episode; both arms are 7-hinge chains (see :mod:`.arm`) whose joint
angles are set directly and rendered after ``mj_forward``; the object is a mocap body. The head camera
looks forward, pitched down; a wrist camera above each gripper looks along it. Rendering is offscreen (set ``MUJOCO_GL=egl``) without shadows or multisampling (3x faster with llvmpipe).
"""

from __future__ import annotations

import numpy as np

from trajbooster_agibot.sample.arm import FOREARM, SHOULDER_Y, TCP_OFFSET, UPPER_ARM
from trajbooster_agibot.sample.tasks import EpisodeScript

HEAD_ABOVE_SHOULDER = 0.32
"""Head camera height above the shoulders, m."""
HEAD_FOVY = 75.0
"""Head camera vertical field of view, degrees."""
WRIST_FOVY = 80.0
"""Wrist cameras' vertical field of view, degrees (above the gripper, looking along it, tilted down)."""
CAMERAS = ("head", "hand_left", "hand_right")
"""Rendered cameras, named as the reader's camera names."""
FISHEYE_HW = (768, 960)
"""Image size of the real robot's fisheye cameras (the dexterous-hand wrist cameras), px."""
SIDES = ("l", "r")


def _arm(side: int) -> str:
    s = SIDES[side]
    y = SHOULDER_Y if side == 0 else -SHOULDER_Y
    hinges = "".join(f'<joint name="{s}_{n}" type="hinge" axis="{a}"/>' for n, a in
                     (("sh_z", "0 0 1"), ("sh_y", "0 1 0"), ("sh_x", "1 0 0")))
    wrist = "".join(f'<joint name="{s}_{n}" type="hinge" axis="{a}"/>' for n, a in
                    (("wr_z", "0 0 1"), ("wr_y", "0 1 0"), ("wr_x", "1 0 0")))
    fingers = "".join(
        f'<body name="{s}_finger{k}" pos="0.06 0 0"><joint name="{s}_slide{k}" type="slide" axis="0 {sgn} 0"/>'
        f'<geom type="box" size="{TCP_OFFSET / 2 + 0.005:.3f} 0.006 0.012" pos="{TCP_OFFSET / 2 - 0.03:.3f} 0 0" '
        f'rgba="0.2 0.2 0.25 1"/></body>'
        for k, sgn in ((0, 1), (1, -1)))
    return f"""
      <body name="{s}_upper" pos="0 {y} 0">{hinges}
        <geom type="capsule" fromto="0 0 0 {UPPER_ARM} 0 0" size="0.04" rgba="0.85 0.85 0.9 1"/>
        <body name="{s}_fore" pos="{UPPER_ARM} 0 0"><joint name="{s}_elbow" type="hinge" axis="0 1 0"/>
          <geom type="capsule" fromto="0 0 0 {FOREARM} 0 0" size="0.035" rgba="0.85 0.85 0.9 1"/>
          <body name="{s}_wrist" pos="{FOREARM} 0 0">{wrist}
            <site name="{s}_flange" size="0.01" group="4"/>
            <camera name="hand_{"left" if side == 0 else "right"}" pos="-0.02 0 0.07" fovy="{WRIST_FOVY}"
              xyaxes="0 -1 0 0.26 0 0.97"/>
            <site name="{s}_tcp" pos="{TCP_OFFSET} 0 0" size="0.005" group="4"/>
            <geom type="box" size="0.03 0.055 0.03" pos="0.02 0 0" rgba="0.3 0.3 0.35 1"/>
            {fingers}
          </body>
        </body>
      </body>"""


def scene_xml(script: EpisodeScript) -> str:
    """MJCF text of the robot, its support boards and the object for one episode."""
    p = script.head_pitch
    boards = "".join(
        f'<geom type="box" pos="{c[0]} {c[1]} {c[2]}" size="{h[0]} {h[1]} {h[2]}" rgba="0.55 0.4 0.25 1"/>'
        f'<geom type="box" pos="{c[0]} {c[1]} {c[2] / 2}" size="{h[0] * 0.9} 0.02 {c[2] / 2}" rgba="0.45 0.33 0.2 1"/>'
        for c, h in script.boards)
    ox, oy, oz = script.obj_size
    return f"""<mujoco model="agibot_sample">
  <visual><global offwidth="{FISHEYE_HW[1]}" offheight="{FISHEYE_HW[0]}"/><quality shadowsize="0" offsamples="0"/><headlight ambient="0.45 0.45 0.45" diffuse="0.5 0.5 0.5"/></visual>
  <asset><texture name="grid" type="2d" builtin="checker" width="64" height="64" rgb1="0.75 0.75 0.72"
    rgb2="0.6 0.6 0.58"/><material name="floor" texture="grid" texrepeat="8 8"/></asset>
  <worldbody>
    <light directional="true" dir="-0.3 0.2 -1" castshadow="false" diffuse="0.5 0.5 0.5"/>
    <geom type="plane" size="4 4 0.1" material="floor"/>
    <geom type="box" pos="-0.05 0 0.12" size="0.3 0.25 0.12" rgba="0.25 0.25 0.3 1"/>
    <geom type="cylinder" fromto="-0.1 0 0.24 -0.1 0 {script.shoulder_z - 0.1:.3f}" size="0.06" rgba="0.4 0.4 0.45 1"/>
    {boards}
    <body name="torso" pos="0 0 {script.shoulder_z:.4f}">
      <geom type="box" pos="-0.05 0 -0.08" size="0.09 0.2 0.14" rgba="0.9 0.9 0.92 1"/>
      <geom type="sphere" pos="-0.02 0 {HEAD_ABOVE_SHOULDER:.3f}" size="0.11" rgba="0.92 0.92 0.95 1"/>
      <camera name="head" pos="0.09 0 {HEAD_ABOVE_SHOULDER:.3f}" fovy="{HEAD_FOVY}"
        xyaxes="0 -1 0 {np.sin(p):.6f} 0 {np.cos(p):.6f}"/>
      {_arm(0)}{_arm(1)}
    </body>
    <body name="object" mocap="true" pos="{script.obj_start[0]} {script.obj_start[1]} {script.obj_start[2]}">
      <geom type="box" size="{ox} {oy} {oz}" rgba="0.85 0.2 0.15 1" contype="0" conaffinity="0"/>
    </body>
  </worldbody>
</mujoco>"""


class SceneRenderer:
    """Renders the cameras of one episode's scene.

    Args:
        script: The episode (scene layout, torso height, head pitch).
        height: Image height, px.
        width: Image width, px.
    """

    def __init__(self, script: EpisodeScript, height: int, width: int):
        import mujoco

        self.mj = mujoco
        self.model = mujoco.MjModel.from_xml_string(scene_xml(script))
        self.data = mujoco.MjData(self.model)
        self.renderer = mujoco.Renderer(self.model, height, width)
        self._renderers = {(height, width): self.renderer}
        jid = {self.model.joint(i).name: i for i in range(self.model.njnt)}
        names = ("sh_z", "sh_y", "sh_x", "elbow", "wr_z", "wr_y", "wr_x")
        self.arm_adr = [np.array([self.model.jnt_qposadr[jid[f"{s}_{n}"]] for n in names]) for s in SIDES]
        self.slide_adr = [np.array([self.model.jnt_qposadr[jid[f"{s}_slide{k}"]] for k in (0, 1)]) for s in SIDES]
        self.flange_site = [self.model.site(f"{s}_flange").id for s in SIDES]
        self.tcp_site = [self.model.site(f"{s}_tcp").id for s in SIDES]

    def set_state(self, joints: np.ndarray, opening_mm: np.ndarray, obj_pos: np.ndarray) -> None:
        """Pose the robot: ``(2, 7)`` arm angles (rad), ``(2,)`` gripper openings (mm), object centre (m)."""
        for h in range(2):
            self.data.qpos[self.arm_adr[h]] = joints[h]
            self.data.qpos[self.slide_adr[h]] = opening_mm[h] * 0.5e-3
        self.data.mocap_pos[0] = obj_pos
        self.mj.mj_forward(self.model, self.data)

    def site_positions(self) -> tuple[np.ndarray, np.ndarray]:
        """``(2, 3)`` flange and ``(2, 3)`` TCP positions in the base frame after :meth:`set_state`."""
        return (np.stack([self.data.site_xpos[i].copy() for i in self.flange_site]),
                np.stack([self.data.site_xpos[i].copy() for i in self.tcp_site]))

    def flange_rotations(self) -> np.ndarray:
        """``(2, 3, 3)`` flange rotations in the base frame after :meth:`set_state`."""
        return np.stack([self.data.site_xmat[i].reshape(3, 3).copy() for i in self.flange_site])

    def render(self, camera: str = "head", hw: tuple[int, int] | None = None) -> np.ndarray:
        """``(H, W, 3)`` uint8 image of ``camera`` (one of :data:`CAMERAS`), at ``hw`` (default: the
        renderer's size; at most :data:`FISHEYE_HW`)."""
        r = self.renderer if hw is None else self._renderers.get(hw)
        if r is None:
            r = self._renderers[hw] = self.mj.Renderer(self.model, *hw)
        r.update_scene(self.data, camera)
        return r.render().copy()

    def camera_pose(self, camera: str) -> tuple[np.ndarray, np.ndarray]:
        """``(3, 3)`` rotation and ``(3,)`` position of ``camera`` in the base frame, OpenCV axes (x right,
        y down, z forward), after :meth:`set_state`."""
        cid = self.model.camera(camera).id
        rot = self.data.cam_xmat[cid].reshape(3, 3) @ np.diag([1.0, -1.0, -1.0])  # MuJoCo looks along -z, y up
        return rot, self.data.cam_xpos[cid].copy()

    def fovy_deg(self, camera: str) -> float:
        """Vertical field of view of ``camera``, degrees."""
        return float(self.model.cam_fovy[self.model.camera(camera).id])

    def close(self) -> None:
        """Free the GL contexts."""
        for r in self._renderers.values():
            r.close()
