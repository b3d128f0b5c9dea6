"""MuJoCo model of the G1, built from the same URDF as the Pinocchio model at run time (MjSpec).

What the builder adds to the bare URDF import (REFERENCE section 8):

* a free joint on the pelvis (without it URDF import fuses the pelvis into the world), a floor and a light;
* sites ``imu`` (pelvis), ``left_ee``/``right_ee`` (wrist_yaw_link + 0.05 m along x), ``left_foot``/``right_foot``
  (sole centres), with gyro / accelerometer sensors on the IMU, end-effector orientation sensors
  (``<site>_quat``) and the whole-body CoM velocity (``com_vel``);
* joint armature (default 0.01, what trained G1 policies saw) and effort limits (ankle 50 Nm option);
* selectable foot contact geometry: ``box`` (one 0.208 x 0.075 x 0.02 m box per sole, default), ``hull``
  (foot mesh with ``maxhullvert``) or ``spheres`` (the URDF's four 5 mm spheres);
* collisions: ``feet`` (default: only the feet touch the floor and each other; torso and pelvis touch only the
  floor, for fall detection) or ``all`` (every link mesh collides; the overlapping knee / ankle-roll pair is
  excluded). Visual meshes are kept (group 1) for rendering; collision geoms are in group 3 (hidden).
* one actuator per joint, a PD "position" actuator ``force = kp (ctrl - q) - kd qd`` clipped to the effort
  limit. For the legs this is exactly the PD torque clipped to effort limits that trained policies used; a
  feed-forward torque ``tau`` is passed as ``ctrl = q* + tau / kp`` (see :mod:`trajbooster_g1.sim`).

The compiled model is cached per process and per option set (:func:`compiled_model`): building from URDF
takes about a second.
"""

from __future__ import annotations

import functools
from typing import Literal

import mujoco
import numpy as np
from pydantic import BaseModel, ConfigDict, Field, field_validator

from trajbooster_g1.robot import assets, names

FOOT_BOX_SIZE = (0.208, 0.075, 0.02)
"""Full size of the per-foot contact box (m): length x width x thickness."""
FOOT_BOX_CENTER = (0.035, 0.0, -0.025)
"""Box centre in the ankle_roll_link frame (m): under the URDF's contact spheres, bottom at z = -0.035."""
COLLISION_GROUP = 3
VISUAL_GROUP = 1


class MjModelOptions(BaseModel):
    """How to build the MuJoCo model. Frozen and hashable: it is the cache key of :func:`compiled_model`.

    Attributes:
        foot_contact: ``"box"`` (default), ``"hull"`` or ``"spheres"``.
        maxhullvert: Vertex limit of the foot mesh hull for ``"hull"`` contact (16-64 works).
        collisions: ``"feet"`` (default, fast) or ``"all"`` link meshes.
        armature: Joint armature (kg m^2) of every actuated joint.
        ankle_effort: Ankle effort limit (Nm); None keeps the URDF's 35 Nm. Trained policies used 50.
        timestep: Physics time step (s).
        integrator: MuJoCo integrator name.
        gains: Overrides ``(joint name, kp, kd)`` of the default PD gains.
        floor_friction: Sliding friction of the floor.
        fixed_base: Weld the pelvis to the world at the standing height instead of a free joint (for
            arm-only studies and demos; observations then report the fixed pelvis pose).
    """

    model_config = ConfigDict(extra="forbid", frozen=True)

    foot_contact: Literal["box", "hull", "spheres"] = "box"
    maxhullvert: int = Field(32, ge=4, le=1000)
    collisions: Literal["feet", "all"] = "feet"
    armature: float = Field(0.01, ge=0.0)
    ankle_effort: float | None = Field(50.0, gt=0.0)
    timestep: float = Field(0.005, gt=0.0, le=0.05)
    integrator: Literal["implicitfast", "Euler", "RK4", "implicit"] = "implicitfast"
    gains: tuple[tuple[str, float, float], ...] = ()
    floor_friction: float = Field(1.0, gt=0.0)
    fixed_base: bool = False

    @field_validator("gains")
    @classmethod
    def _known_joints(cls, v: tuple[tuple[str, float, float], ...]) -> tuple[tuple[str, float, float], ...]:
        known = set(names.ALL_JOINTS)
        for g in v:
            if g[0] not in known:
                raise ValueError(f"unknown joint {g[0]!r}; joints are {names.ALL_JOINTS}")
            if g[1] <= 0 or g[2] < 0:
                raise ValueError(f"joint {g[0]!r}: kp must be > 0 and kd >= 0, got {g[1:]}")
        return v


def joint_gains(options: MjModelOptions) -> dict[str, tuple[float, float]]:
    """``{joint: (kp, kd)}`` for all 43 joints after overrides."""
    gains = {n: names.pd_gains(n) for n in names.ALL_JOINTS}
    for n, kp, kd in options.gains:
        gains[n] = (float(kp), float(kd))
    return gains


def effort_limits(options: MjModelOptions) -> dict[str, float]:
    """``{joint: effort limit (Nm)}`` after the ankle option."""
    info = assets.joint_info()
    eff = {n: info[n].effort for n in names.ALL_JOINTS}
    if options.ankle_effort is not None:
        for n in eff:
            if "_ankle_" in n:
                eff[n] = float(options.ankle_effort)
    return eff


def build_spec(options: MjModelOptions | None = None) -> mujoco.MjSpec:
    """An uncompiled MjSpec of the G1 scene (robot, floor, light, sites, sensors, actuators)."""
    options = options or MjModelOptions()
    xml = assets.urdf_text_resolved()
    # Keep visual geoms (URDF import drops non-colliding geoms unless told otherwise).
    head, sep, tail = xml.partition(">\n")
    xml = head + sep + '<mujoco><compiler discardvisual="false" strippath="false"/></mujoco>\n' + tail
    spec = mujoco.MjSpec.from_string(xml)
    spec.modelname = "g1_29dof_dex3"
    spec.option.timestep = options.timestep
    spec.option.integrator = getattr(mujoco.mjtIntegrator, f"mjINT_{options.integrator.upper()}")

    pelvis = spec.body(names.PELVIS_BODY)
    if options.fixed_base:
        spec.compiler.fusestatic = False  # keep the (jointless) pelvis as a body of its own
    else:
        pelvis.add_freejoint(name="floating_base")
    pelvis.pos = [0.0, 0.0, names.NOMINAL_PELVIS_HEIGHT]

    _set_collisions(spec, options)
    _add_sites_and_sensors(spec)
    _add_world(spec, options)
    _add_actuators(spec, options)
    return spec


def _set_collisions(spec: mujoco.MjSpec, options: MjModelOptions) -> None:
    feet = set(names.FOOT_BODIES)
    floor_only = {names.TORSO_BODY, names.PELVIS_BODY}
    for g in list(spec.geoms):
        body = g.parent.name
        if g.contype == 0 and g.conaffinity == 0:  # visual geom from the URDF
            g.group = VISUAL_GROUP
            continue
        g.group = COLLISION_GROUP
        if body in feet:
            if options.foot_contact != "spheres":
                spec.delete(g)
                continue
            g.contype, g.conaffinity = 1, 1
        elif options.collisions == "all":
            g.contype, g.conaffinity = 1, 1
        elif body in floor_only:
            g.contype, g.conaffinity = 2, 0  # touches the floor only (fall detection)
        else:
            g.contype, g.conaffinity = 0, 0
    for body in names.FOOT_BODIES:
        b = spec.body(body)
        if options.foot_contact == "box":
            b.add_geom(name=f"{body}_sole", type=mujoco.mjtGeom.mjGEOM_BOX, pos=list(FOOT_BOX_CENTER),
                       size=[s / 2 for s in FOOT_BOX_SIZE], contype=1, conaffinity=1, group=COLLISION_GROUP,
                       rgba=[0.8, 0.3, 0.3, 0.5])
        elif options.foot_contact == "hull":
            mesh = spec.add_mesh(name=f"{body}_hull", file=str(assets.mesh_dir() / f"{body}.STL"))
            mesh.maxhullvert = options.maxhullvert
            b.add_geom(name=f"{body}_sole", type=mujoco.mjtGeom.mjGEOM_MESH, meshname=mesh.name,
                       contype=1, conaffinity=1, group=COLLISION_GROUP)
    if options.collisions == "all":
        for side in names.SIDES:
            spec.add_exclude(bodyname1=f"{side}_knee_link", bodyname2=f"{side}_ankle_roll_link")


def _add_sites_and_sensors(spec: mujoco.MjSpec) -> None:
    pelvis = spec.body(names.PELVIS_BODY)
    pelvis.add_site(name=names.IMU_SITE, pos=list(names.IMU_OFFSET), size=[0.01, 0.01, 0.01])
    for site, body in zip(names.EE_SITES, names.EE_BODIES, strict=True):
        spec.body(body).add_site(name=site, pos=list(names.EE_OFFSET), size=[0.01, 0.01, 0.01],
                                 rgba=[0.1, 0.8, 0.1, 1])
    for side, body in zip(names.SIDES, names.FOOT_BODIES, strict=True):
        spec.body(body).add_site(name=f"{side}_foot", pos=[FOOT_BOX_CENTER[0], 0.0, -0.035],
                                 size=[0.01, 0.01, 0.01])
    spec.add_sensor(name="imu_gyro", type=mujoco.mjtSensor.mjSENS_GYRO,
                    objtype=mujoco.mjtObj.mjOBJ_SITE, objname=names.IMU_SITE)
    spec.add_sensor(name="imu_acc", type=mujoco.mjtSensor.mjSENS_ACCELEROMETER,
                    objtype=mujoco.mjtObj.mjOBJ_SITE, objname=names.IMU_SITE)
    # read by the vectorised observation (one array per step instead of per-environment calls)
    for site in names.EE_SITES:
        spec.add_sensor(name=f"{site}_quat", type=mujoco.mjtSensor.mjSENS_FRAMEQUAT,
                        objtype=mujoco.mjtObj.mjOBJ_SITE, objname=site)
    spec.add_sensor(name="com_vel", type=mujoco.mjtSensor.mjSENS_SUBTREELINVEL,
                    objtype=mujoco.mjtObj.mjOBJ_BODY, objname=names.PELVIS_BODY)


def _add_world(spec: mujoco.MjSpec, options: MjModelOptions) -> None:
    spec.add_texture(name="grid", type=mujoco.mjtTexture.mjTEXTURE_2D, builtin=mujoco.mjtBuiltin.mjBUILTIN_CHECKER,
                     rgb1=[0.25, 0.3, 0.35], rgb2=[0.35, 0.4, 0.45], width=512, height=512)
    spec.add_material(name="grid", texrepeat=[8, 8], reflectance=0.1,
                      textures=["", "grid"] + [""] * 8)
    spec.worldbody.add_geom(name="floor", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[0, 0, 0.05],
                            material="grid", contype=1, conaffinity=3,
                            friction=[options.floor_friction, 0.005, 0.0001])
    spec.worldbody.add_light(name="sun", pos=[0, 0, 4], dir=[0, 0, -1], type=mujoco.mjtLightType.mjLIGHT_DIRECTIONAL)
    spec.visual.global_.offwidth = 1280
    spec.visual.global_.offheight = 960


def _add_actuators(spec: mujoco.MjSpec, options: MjModelOptions) -> None:
    gains, effort = joint_gains(options), effort_limits(options)
    for j in spec.joints:
        if j.name in effort:
            j.armature = options.armature
    for n in names.ALL_JOINTS:
        kp, kd = gains[n]
        a = spec.add_actuator(name=n, target=n, trntype=mujoco.mjtTrn.mjTRN_JOINT)
        a.gaintype = mujoco.mjtGain.mjGAIN_FIXED
        a.biastype = mujoco.mjtBias.mjBIAS_AFFINE
        a.gainprm = [kp] + [0.0] * 9
        a.biasprm = [0.0, -kp, -kd] + [0.0] * 7
        a.ctrllimited = False
        a.forcelimited = True
        a.forcerange = [-effort[n], effort[n]]


def compiled_model(options: MjModelOptions | None = None) -> mujoco.MjModel:
    """The compiled MjModel for ``options`` (default options when None), cached per process. Treat it as
    read-only: it is shared by every environment built with the same options."""
    return _compiled(options or MjModelOptions())


@functools.cache
def _compiled(options: MjModelOptions) -> mujoco.MjModel:
    return build_spec(options).compile()


def actuator_gains(model: mujoco.MjModel) -> tuple[np.ndarray, np.ndarray]:
    """``(kp, kd)`` per actuator, shape ``(nu,)`` each, read back from the compiled model."""
    return model.actuator_gainprm[:, 0].copy(), -model.actuator_biasprm[:, 2].copy()
