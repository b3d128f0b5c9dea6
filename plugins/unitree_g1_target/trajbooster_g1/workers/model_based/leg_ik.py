"""Joint-limit-aware whole-body leg IK for the model-based worker (Pinocchio), one warm-started step per call.

Per environment the solver keeps a Pinocchio configuration ``q`` (free-flyer pelvis + all joints). The
decision variables are the pelvis twist (6) and the 12 leg joints; the upper body (waist, arms, hands) is
copied from the measurement each step, so the CoM task sees where the arms really are.

Tasks (18 rows, weighted least squares, world frame unless said otherwise):

* left / right sole pose (6 + 6): position of the sole centre and orientation of the foot;
* CoM over the support (2): whole-body CoM ``x, y``;
* pelvis height (1): pelvis origin ``z``;
* pelvis orientation (3), in the heading frame: roll and yaw with full weight, pitch with a small weight, so
  the pelvis is free to pitch forward when a leg joint reaches its limit (deep squats).

Joint limits: a leg joint whose step would leave its range is moved exactly onto the limit and frozen, and
the remaining joints are re-solved with its motion taken out (an active set, two passes). Plain clamping
after the step would stall the ankle at its limit below h ~ 0.5 m (REFERENCE section 8).

The same pass also gives the gravity / contact feed-forward torque of the legs at the IK configuration
(:meth:`LegIK.feedforward`): static torques ``tau = g_legs - J_c,legs^T f`` with the contact wrenches ``f``
of the stance feet chosen as the least-squares solution that balances the pelvis rows ``g_base = J_c,base^T f``.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from trajbooster.core.rotations import matrix_to_rotvec, quat_to_matrix, xyzw_to_wxyz
from trajbooster_g1.robot import names
from trajbooster_g1.robot.mj_model import FOOT_BOX_CENTER
from trajbooster_g1.robot.pin_model import pinocchio_model, point_jacobians

SOLE_OFFSET = np.array([FOOT_BOX_CENTER[0], 0.0, -0.035])
"""Sole centre in the ankle_roll_link frame (m), the same point as the sim's ``<side>_foot`` site."""
SOLE_FRAMES = ("left_sole", "right_sole")
NROWS = 18
NCOLS = 18
_LEG_COLS = np.arange(6, NCOLS)
"""Columns of the 12 leg joints among the 18 decision variables (base twist first)."""


def sole_model() -> pin.Model:
    """A copy of the plugin's Pinocchio model with ``left_sole`` / ``right_sole`` frames added."""
    model = pin.Model(pinocchio_model())
    for frame, body in zip(SOLE_FRAMES, names.FOOT_BODIES, strict=True):
        bid = model.getFrameId(body)
        parent = model.frames[bid]
        model.addFrame(pin.Frame(frame, parent.parentJoint, bid, parent.placement * pin.SE3(np.eye(3), SOLE_OFFSET),
                                 pin.FrameType.OP_FRAME))
    return model


def rot_z(yaw: float | np.ndarray) -> np.ndarray:
    """``(..., 3, 3)`` rotations about the world z axis by ``yaw`` (scalar or array, rad)."""
    c, s = np.cos(yaw), np.sin(yaw)
    if np.ndim(yaw) == 0:  # the common scalar case, without the stacking cost
        return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    zero, one = np.zeros_like(c), np.ones_like(c)
    return np.stack([c, -s, zero, s, c, zero, zero, zero, one], axis=-1).reshape(np.shape(c) + (3, 3))


def yaw_of(rot: np.ndarray) -> float:
    """Heading (rad) of a rotation matrix: the yaw of its x axis projected on the floor."""
    return float(np.arctan2(rot[1, 0], rot[0, 0]))


class LegIK:
    """Batched (N environments), warm-started leg IK (Pinocchio kinematics per environment, one scratch Data).

    Args:
        num_envs: Number of environments ``N``.
        weights: ``(18,)`` task weights in row order (feet 12, CoM xy 2, pelvis z 1, pelvis roll/pitch/yaw 3).
        damping: Levenberg-Marquardt damping added to the normal equations.
        max_step: Largest joint step per call (rad); larger solutions are scaled down.

    Attributes:
        q0: ``(nq,)`` the default standing configuration (pelvis at the origin).
        q: ``(N, nq)`` current IK configurations (Pinocchio layout, quaternion xyzw).
        com: ``(N, 3)`` CoM of :attr:`q` at the last :meth:`step` (before the update), world (m).
        mass: Total mass of the model (kg).
    """

    def __init__(self, num_envs: int, weights: np.ndarray, damping: float = 1e-6, max_step: float = 0.3):
        self.model = sole_model()
        m = self.model
        # One scratch pin.Data for all environments: every method computes the kinematics it reads (one Data
        # per environment kept state nobody read, cost ~3 ms each to build and crowded the caches).
        self.data = m.createData()
        self.sole_ids = [m.getFrameId(f) for f in SOLE_FRAMES]
        self._jidx = {m.names[j]: j for j in range(2, m.njoints)}
        self.leg_q = np.array([m.joints[self._jidx[n]].idx_q for n in names.LEG_JOINTS])
        self.leg_v = np.array([m.joints[self._jidx[n]].idx_v for n in names.LEG_JOINTS])
        self.cols = np.concatenate([np.arange(6), self.leg_v])
        self.lower = m.lowerPositionLimit[self.leg_q].copy()
        self.upper = m.upperPositionLimit[self.leg_q].copy()
        self.weights = np.asarray(weights, dtype=float)
        if self.weights.shape != (NROWS,):
            raise ValueError(f"LegIK weights must be ({NROWS},), got {self.weights.shape}")
        self.damping = damping
        self.max_step = max_step
        q0 = pin.neutral(m)
        for n, a in names.DEFAULT_ANGLES.items():
            q0[m.joints[self._jidx[n]].idx_q] = a
        self.q0 = q0
        self.q = np.tile(q0, (num_envs, 1))
        self.com = np.zeros((num_envs, 3))
        self.mass = float(pin.computeTotalMass(m))
        # contact Jacobians of both soles (world aligned), columns: base twist, 12 leg joints (the only ones
        # that move a sole)
        self._jc = np.zeros((num_envs, 12, NCOLS))
        self.at_limit = np.zeros((num_envs, 12), bool)
        self._q_prev = self.q.copy()
        self.v = np.zeros((num_envs, m.nv))
        self.a = np.zeros((num_envs, m.nv))
        self._upper_v = np.setdiff1d(np.arange(6, m.nv), self.leg_v)
        # (3, 18): the columns (base twist, leg joints) that move the left sole, the right sole, the pelvis
        base = np.arange(NCOLS) < 6
        self._supports = np.stack([base | np.isin(np.arange(NCOLS) - 6, np.arange(6)),
                                   base | np.isin(np.arange(NCOLS) - 6, np.arange(6, 12)), base])

    @property
    def num_envs(self) -> int:
        """Number of environments."""
        return self.q.shape[0]

    def q_index(self, joint_names: tuple[str, ...]) -> np.ndarray:
        """Indices into :attr:`q` of the named joints."""
        return np.array([self.model.joints[self._jidx[n]].idx_q for n in joint_names])

    def set_state(self, env: int, base_pos: np.ndarray, base_quat_wxyz: np.ndarray, joint_q: np.ndarray,
                  q_idx: np.ndarray) -> None:
        """Overwrite environment ``env``'s configuration (base pose + joints at ``q_idx``)."""
        w, x, y, z = base_quat_wxyz
        self.q[env, :3] = base_pos
        self.q[env, 3:7] = [x, y, z, w]
        self.q[env, q_idx] = joint_q

    def sole_poses(self, env: int) -> tuple[np.ndarray, np.ndarray]:
        """``(2, 3)`` sole positions and ``(2, 3, 3)`` foot rotations of env ``env``'s configuration."""
        d = self.data
        pin.framesForwardKinematics(self.model, d, self.q[env])
        return (np.stack([d.oMf[f].translation for f in self.sole_ids]),
                np.stack([d.oMf[f].rotation for f in self.sole_ids]))

    def measured_sole(self, env: int, base_pos: np.ndarray, base_quat_wxyz: np.ndarray, joint_q: np.ndarray,
                      q_idx: np.ndarray, side: int) -> np.ndarray:
        """``(x, y, yaw)`` of sole ``side`` for a measured state (uses env ``env``'s data as scratch)."""
        q = self.q[env].copy()
        w, x, y, z = base_quat_wxyz
        q[:3], q[3:7], q[q_idx] = base_pos, [x, y, z, w], joint_q
        d = self.data
        pin.framesForwardKinematics(self.model, d, q)
        o = d.oMf[self.sole_ids[side]]
        return np.array([o.translation[0], o.translation[1], yaw_of(o.rotation)])

    def transform_base(self, env: int, rot: np.ndarray, shift: np.ndarray) -> None:
        """Apply the planar rigid motion ``p -> rot p + shift`` to env ``env``'s pelvis pose (joints unchanged)."""
        m = pin.XYZQUATToSE3(self.q[env, :7])
        r3 = np.eye(3)
        r3[:2, :2] = rot
        pos = m.translation.copy()
        pos[:2] = rot @ pos[:2] + shift
        self.q[env, :7] = pin.SE3ToXYZQUAT(pin.SE3(r3 @ m.rotation, pos))
        m = pin.XYZQUATToSE3(self._q_prev[env, :7])
        pos = m.translation.copy()
        pos[:2] = rot @ pos[:2] + shift
        self._q_prev[env, :7] = pin.SE3ToXYZQUAT(pin.SE3(r3 @ m.rotation, pos))

    def com_of(self, env: int) -> np.ndarray:
        """``(3,)`` whole-body CoM of env ``env``'s configuration, world (m)."""
        return pin.centerOfMass(self.model, self.data, self.q[env]).copy()

    def step(self, foot_pos: np.ndarray, foot_rot: np.ndarray, com_xy: np.ndarray, pelvis_z: np.ndarray,
             pelvis_rot: np.ndarray, envs: np.ndarray | None = None) -> None:
        """One Gauss-Newton step towards the targets for environments ``envs`` (all when None).

        Args:
            foot_pos: ``(N, 2, 3)`` sole-centre targets, world (m).
            foot_rot: ``(N, 2, 3, 3)`` foot orientation targets, world.
            com_xy: ``(N, 2)`` CoM targets, world (m).
            pelvis_z: ``(N,)`` pelvis height targets (m).
            pelvis_rot: ``(N, 3, 3)`` pelvis orientation targets; only their roll and yaw are enforced
                strongly, pitch weakly.
        """
        envs, rows = self._rows(envs)
        jac, err = self._linearise(envs, rows, foot_pos, foot_rot, com_xy, pelvis_z, pelvis_rot)
        q_leg = self.q[rows][:, self.leg_q]
        free = np.ones((len(envs), NCOLS), bool)
        fixed = np.zeros((len(envs), NCOLS))
        for it in range(3):
            if it == 0:   # nothing frozen yet
                dq = self._solve(jac, err, None)
            else:
                dq = fixed + self._solve(jac, err - (jac @ fixed[..., None])[..., 0], free)
            new = q_leg + dq[:, 6:]
            over = (new > self.upper) | (new < self.lower)
            if not over.any():
                break
            target = np.clip(new, self.lower, self.upper)
            fixed[:, 6:] = np.where(over, target - q_leg, fixed[:, 6:])
            free[:, 6:] &= ~over
        norm = np.abs(dq[:, 6:]).max(axis=1, keepdims=True)
        dq *= np.minimum(1.0, self.max_step / np.maximum(norm, 1e-12))
        self.at_limit[rows] = ~free[:, 6:]
        dv = np.zeros((len(envs), self.model.nv))
        dv[:, self.cols] = dq
        q = self.q[rows]
        for k in range(len(envs)):
            q[k] = pin.integrate(self.model, q[k], dv[k])
        q[:, self.leg_q] = np.clip(q[:, self.leg_q], self.lower, self.upper)
        self.q[rows] = q

    def _rows(self, envs: np.ndarray | None) -> tuple[np.ndarray, slice | np.ndarray]:
        """``envs`` as an index array, and as the index to use on ``(N, ...)`` arrays: a slice when it is every
        environment in order (the common case; a slice makes views instead of gathered copies)."""
        n = self.num_envs
        if envs is None:
            return np.arange(n), slice(None)
        envs = np.asarray(envs)
        if len(envs) == n and np.array_equal(envs, np.arange(n)):
            return envs, slice(None)
        return envs, envs

    def _solve(self, jac: np.ndarray, err: np.ndarray, free: np.ndarray | None) -> np.ndarray:
        """Weighted damped least squares of every row, columns not ``free`` held (``free`` None: all free)."""
        jm = jac if free is None else jac * free[:, None, :]
        jwt = np.swapaxes(jm * self.weights[None, :, None], 1, 2)
        a = jwt @ jm
        a += np.eye(NCOLS) * self.damping
        if free is not None:
            a[:, np.arange(NCOLS), np.arange(NCOLS)] += ~free
        return np.linalg.solve(a, jwt @ err[..., None])[..., 0]

    def _linearise(self, envs: np.ndarray, rows, foot_pos, foot_rot, com_xy, pelvis_z, pelvis_rot
                   ) -> tuple[np.ndarray, np.ndarray]:
        """Task Jacobians ``(k, 18, 18)`` and errors ``(k, 18)`` of ``envs`` (the sole rows also go into
        :attr:`_jc`, the CoM into :attr:`com`).

        Pinocchio evaluates each environment's kinematics (in the shared scratch ``pin.Data``); the frame Jacobians are
        then formed for all environments at once from the world joint Jacobians ``J`` (:func:`point_jacobians`:
        ``J_lin(p) = J_lin + J_ang x p`` over the joints that support it), because per-environment Python
        calls to ``getFrameJacobian`` / ``log3`` cost several times the kinematics itself.
        """
        m, k = self.model, len(envs)
        jw = np.empty((k, 6, m.nv))         # world joint Jacobians
        jcom = np.empty((k, 3, m.nv))
        pose = np.empty((k, 2, 4, 4))       # left sole, right sole
        com = np.empty((k, 3))
        left, right = self.sole_ids
        q, d = self.q[rows], self.data
        for r in range(k):
            pin.computeJointJacobians(m, d, q[r])
            jcom[r] = pin.jacobianCenterOfMass(m, d, False)
            com[r] = d.com[0]
            pose[r, 0] = pin.updateFramePlacement(m, d, left).homogeneous
            pose[r, 1] = pin.updateFramePlacement(m, d, right).homogeneous
            jw[r] = d.J
        jw, jcom = jw[:, :, self.cols], jcom[:, :2, self.cols]   # columns: base twist, 12 leg joints
        self.com[rows] = com
        # the pelvis (free-flyer joint) placement is q's own base pose: position, quaternion xyzw
        pos = np.concatenate([pose[:, :, :3, 3], q[:, None, :3]], axis=1)
        rot = np.concatenate([pose[:, :, :3, :3], quat_to_matrix(xyzw_to_wxyz(q[:, 3:7]))[:, None]], axis=1)
        points = point_jacobians(jw, pos, self._supports)                     # (k, 3 points, 6, 18)
        jac = np.empty((k, NROWS, NCOLS))
        err = np.empty((k, NROWS))
        target = pelvis_rot[rows]
        # rotation errors of both feet and the pelvis in one call: log(R* R^T) of the three frames
        goal = np.concatenate([foot_rot[rows], target[:, None]], axis=1)                # (k, 3, 3, 3)
        rot_err = matrix_to_rotvec(goal @ np.swapaxes(rot, -1, -2))                     # (k, 3, 3)
        jac[:, 0:12] = points[:, :2].reshape(k, 12, NCOLS)
        err[:, 0:12] = np.concatenate([foot_pos[rows] - pos[:, :2], rot_err[:, :2]], axis=-1).reshape(k, 12)
        self._jc[rows] = jac[:, 0:12]
        jac[:, 12:14] = jcom
        err[:, 12:14] = com_xy[rows] - com[:, :2]
        jac[:, 14] = points[:, 2, 2]
        err[:, 14] = pelvis_z[rows] - pos[:, 2, 2]
        heading = np.swapaxes(rot_z(np.arctan2(target[:, 1, 0], target[:, 0, 0])), -1, -2)
        jac[:, 15:18] = heading @ points[:, 2, 3:]
        err[:, 15:18] = (heading @ rot_err[:, 2, :, None])[..., 0]
        return jac, err

    def angular_momentum_rate(self, envs: np.ndarray) -> np.ndarray:
        """``(len(envs), 3)`` rate of change of the centroidal angular momentum (world axes, Nm) of the IK
        motion (:attr:`q`, :attr:`v`, :attr:`a` of :meth:`track_motion`)."""
        out = np.empty((len(envs), 3))
        for k, i in enumerate(envs):
            pin.computeCentroidalMomentumTimeVariation(self.model, self.data, self.q[i], self.v[i], self.a[i])
            out[k] = self.data.dhg.angular
        return out

    def upper_body_momentum(self, envs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Centroidal angular momentum of the upper body's own motion, and the robot's locked inertia.

        Returns:
            ``(len(envs), 3)`` angular momentum about the CoM (world axes, Nms) of the IK configuration when
            only the upper-body joints move (at their :attr:`v`; base and legs still), and ``(len(envs), 3, 3)``
            the composite rigid-body inertia of the whole robot about its CoM (world axes, kg m^2).
        """
        m = self.model
        momentum = np.empty((len(envs), 3))
        inertia = np.empty((len(envs), 3, 3))
        v = np.zeros((len(envs), m.nv))
        v[:, self._upper_v] = self.v[envs][:, self._upper_v]
        for k, i in enumerate(envs):
            d = self.data
            pin.ccrba(m, d, self.q[i], v[k])
            momentum[k] = d.hg.angular
            inertia[k] = d.Ig.inertia
        return momentum, inertia

    def reset_motion(self, env: int) -> None:
        """Forget env ``env``'s motion history (velocity and acceleration estimates restart at zero)."""
        self._q_prev[env] = self.q[env]
        self.v[env] = 0.0
        self.a[env] = 0.0

    def track_motion(self, dt: float, max_acc: float = 60.0, upper_body: bool = False) -> None:
        """Update :attr:`v` / :attr:`a`: the IK configuration's velocity and acceleration (Pinocchio tangent
        space) by finite differences over one control period ``dt``; the upper body's are left at zero unless
        ``upper_body`` (then they come from the upper-body joints the caller wrote into :attr:`q`)."""
        v = np.empty_like(self.v)
        for i in range(self.num_envs):
            v[i] = pin.difference(self.model, self._q_prev[i], self.q[i])
        v /= dt
        if not upper_body:
            v[:, self._upper_v] = 0.0
        self.a = np.clip((v - self.v) / dt, -max_acc, max_acc)
        self.v = v
        self._q_prev[:] = self.q

    def feedforward(self, support: np.ndarray, envs: np.ndarray | None = None,
                    moment_weight: float = 25.0, com_acc: np.ndarray | None = None,
                    dynamic: np.ndarray | None = None) -> np.ndarray:
        """Gravity / contact (and optionally inverse-dynamics) torques of the 12 leg joints at the
        configuration of the last :meth:`step`.

        Args:
            support: ``(N, 2)`` share of each foot in carrying the robot, in ``[0, 1]``; a foot with 0 carries
                nothing (swing), otherwise the shares weight the least-squares force split.
            moment_weight: Cost of contact moments relative to forces (keeps the feet's centres of pressure
                near the sole centres).
            com_acc: ``(N, 2)`` extra horizontal acceleration (m/s^2) of the whole body the contact forces
                must also produce (d'Alembert: gravity is replaced by ``g - a`` for every link); None for zero.
            dynamic: ``(N,)`` bool, use the full inverse dynamics ``M(q) a + h(q, v)`` of the IK motion
                (:meth:`track_motion`) instead of gravity alone.

        Returns:
            ``(len(envs), 12)`` feed-forward torques (Nm), :data:`names.LEG_JOINTS` order.
        """
        envs, rows = self._rows(envs)
        g = np.empty((len(envs), self.model.nv))
        grav = self.model.gravity.linear.copy()
        if com_acc is not None:
            shifted = np.repeat(grav[None], len(envs), axis=0)
            shifted[:, :2] -= com_acc[envs, :2]
        try:
            for k, i in enumerate(envs):
                if com_acc is not None:
                    self.model.gravity.linear = shifted[k]
                if dynamic is not None and dynamic[i]:
                    g[k] = pin.rnea(self.model, self.data, self.q[i], self.v[i], self.a[i])
                else:
                    g[k] = pin.computeGeneralizedGravity(self.model, self.data, self.q[i])
        finally:
            self.model.gravity.linear = grav
        cost = np.tile([1.0, 1.0, 1.0, moment_weight, moment_weight, moment_weight], 2)
        share = np.repeat(np.clip(support[rows], 0.0, 1.0), 6, axis=1)          # (n, 12)
        jc = self._jc[rows] * (share > 1e-3)[:, :, None]                          # (n, 12, 18)
        qinv = share / cost
        a = np.swapaxes(jc[:, :, :6], 1, 2)                                        # (n, 6, 12)
        normal = np.einsum("nrc,nc,nsc->nrs", a, qinv, a) + 1e-9 * np.eye(6)
        lam = np.linalg.solve(normal, g[:, :6, None])[..., 0]
        f = qinv * np.einsum("nrc,nr->nc", a, lam)                                 # (n, 12) contact wrenches
        # a gather, not the slice [6:]: its memory layout sets einsum's summation order, kept as it was
        return g[:, self.leg_v] - np.einsum("ncv,nc->nv", jc[:, :, _LEG_COLS], f)
