"""Configuration of the ``model_based`` G1 worker."""

from __future__ import annotations

from pathlib import Path
from typing import Literal

from pydantic import Field

from trajbooster.core.config import ComponentConfig


class ModelBasedConfig(ComponentConfig):
    """Settings of :class:`~trajbooster_g1.workers.model_based.ModelBasedWorker`.

    Attributes:
        min_height: Lowest pelvis height command accepted (m).
        max_height: Highest pelvis height command accepted (m).
        height_rate: Largest rate of change of the pelvis height reference (m/s); height commands are
            followed through this rate limit.
        height_ki: Integral gain on the measured pelvis height error (1/s), removes static sag.
        com_rate: Largest speed of the CoM reference (m/s) as it moves onto the support centre.
        com_kp: Ankle-pitch / roll target offset per metre of measured CoM error (rad/m).
        com_kd: Ankle offset per m/s of measured CoM velocity error (rad s/m).
        roll_scale: Ankle-roll feedback gains as a fraction of the pitch gains.
        pitch_weight: IK weight of the pelvis-pitch task relative to the other tasks (small: the pelvis is
            free to pitch forward when a leg joint sits at a limit).
        ik_damping: Levenberg-Marquardt damping of the IK normal equations.
        ik_iterations_reset: IK iterations used to converge on the initial stance at reset.
        feedforward: Add the gravity / contact feed-forward torque (without it the body sags ~4 cm).
        walking: Enable stepping (capabilities ``walk`` and ``turn``), experimental. Off by default, and
            velocity commands are then refused: with random commands and full-range random arm motion about
            1 in 10 walking episodes of 20 s still falls (``benchmarks/g1_walking.py --full``; the measurements
            behind every walking default are in ``docs/experiments/g1_walking.md``).
        min_walk_height: Lowest pelvis height command with a non-zero velocity (m). Lower, walking falls more
            often (retargeting mobile references: 39-61 % of episodes at 0.70 m, 6-14 % at 0.74 m).
        max_walk_height: Highest pelvis height while stepping (m): a higher height command is followed once
            the feet stand still. Above it the nearly straight stance knee leaves the leg IK no room to keep
            the pelvis level (3 % of mobile episodes fell at 0.745 m, 31 % at 0.75 m).
        max_vx: Largest |forward velocity| command when walking (m/s).
        max_vy: Largest |lateral velocity| command when walking (m/s).
        max_vyaw: Largest |yaw rate| command when walking (rad/s).
        single_support: Swing duration of a step (s).
        double_support: Double-support duration of a step (s).
        swing_height: Swing-foot clearance (m; flat ground).
        dcm_gain: Gain of the desired ZMP on the error of the divergent component of motion while walking
            (dimensionless). ``single_support``, ``swing_height``, ``dcm_gain`` and ``walk_com_kd`` are the
            best of a random search over nine walking parameters (1 fall in 160 episodes at 30 % arm range).
        attitude_feedback: While walking, the hips answer the measured pelvis attitude error (the measured
            pelvis against the IK's): see ``attitude_gain`` / ``attitude_swing_gain``.
        attitude_gain: Supporting-hip offset per rad of measured pelvis attitude error while walking (rad/rad;
            turns the pelvis back). 0.5 halves the falls under full-range arm motion (35 -> 18 of 60).
        attitude_swing_gain: Swing-hip offset per rad of the same error (rad/rad). 0: turning the swing leg
            back (-1) or correcting the swing foot's target by the measured pelvis fell more often.
        upper_body_filter: Per-step low-pass factor of the upper-body joints the IK uses when walking (see
            ``upper_body_input``; 1 = unfiltered).
        capture_gain: Capture-step gain: during a swing the landing moves by this times the DCM error
            (measured minus planned) predicted for the touchdown; 0 disables step adjustment (see
            :meth:`~trajbooster_g1.workers.model_based.walking.Locomotion.step`). 0.5 falls least (18 of 60
            against 25 at 0 and 31 at 1.0, full-range arms).
        swing_margin: Share of the swing at each end with the foot moving only vertically; the horizontal
            motion (minimum jerk) fills the rest, so a smaller margin means a gentler swing-leg acceleration
            (its reaction torque can spin the stance foot on the floor).
        min_width: Smallest lateral distance between the sole centres of a planned landing (m): lateral
            steps that would bring the feet closer (crossing) land wider.
        capture_horizon: Longest extrapolation of the DCM error towards the touchdown (s).
        max_adjust: Largest capture-step move of a landing, ``(forward, lateral)`` in the heading frame (m).
        settle_time: After a reset, velocity commands wait this long (s) before the first step.
        command_rate: Largest rate of change of the walking command ``(vx, vy, vyaw)`` (m/s^2, m/s^2, rad/s^2).
        walk_com_kd: ``com_kd`` of environments that are walking (rad s/m; None: ``com_kd``): walking needs
            more velocity damping than standing (see ``dcm_gain`` for how 3.5 was chosen).
        single_support_gain: Factor on the ankle feedback gains while on one foot.
        ankle_margin: Share of the sole's half length / width the centre of pressure may use: the ankle
            targets are moved so that the predicted ankle torque stays within what the measured foot load
            can carry (:mod:`~trajbooster_g1.workers.model_based.ankle_cap`); with ``walking`` only; None
            disables the cap.
        upper_body_dynamics: While walking, the inverse-dynamics feed-forward includes the upper body's motion
            (the low-passed upper-body joints the IK uses, differentiated like the legs); off, the upper body
            counts as still while the CoM compensation moves the pelvis against it, and the feed-forward asks the
            feet for a CoM acceleration that is not there.
        momentum_gain: While walking, the desired CoM acceleration also cancels this share of the ZMP shift
            of the IK motion's centroidal angular-momentum rate
            (:func:`~trajbooster_g1.workers.model_based.preview.momentum_acceleration`; 0 disables).
        upper_body_input: What walking environments take as the upper body's pose (its CoM and motion):
            ``"target"``, the joint targets in force (``Observation.joint_target``; they lead the joints by
            the PD lag, which the low-pass would otherwise add to); ``"measured"``, the joint positions.
            ``"target"`` with ``upper_body_dynamics`` and ``momentum_gain`` falls least (35 of 60 against 59
            with all three off, full-range arms).
        counter_rotation_gain: While walking, the IK's pelvis roll and pitch targets turn against the upper
            body's own angular momentum and leak back to level
            (:mod:`~trajbooster_g1.workers.model_based.counter_rotation`); this is ``k`` there (1/s), 0
            disables. 2 falls least under full-range arm motion (6 of 60 against 18 at 0 and 11 at 3).
        counter_rotation_time: Leak time constant of the counter-rotation (s); 0.5 falls least of 0.3 / 0.5 / 1.0.
        max_counter_rotation: Largest counter-rotation about each axis (rad).
        calibration: A ``g1-calibrate-worker`` file for this config: its dead band and height offset are what
            the worker declares to the retarget model (None: no dead band, no offset; the height integrator
            already removes static sag).
    """

    type: Literal["model_based"] = "model_based"
    min_height: float = Field(0.30, gt=0.2, lt=0.78)
    max_height: float = Field(0.76, gt=0.2, le=0.78)
    height_rate: float = Field(0.5, gt=0.0)
    height_ki: float = Field(2.0, ge=0.0)
    com_rate: float = Field(0.1, gt=0.0)
    com_kp: float = Field(10.0, ge=0.0)
    com_kd: float = Field(1.5, ge=0.0)
    roll_scale: float = Field(0.5, ge=0.0)
    pitch_weight: float = Field(1e-2, gt=0.0)
    ik_damping: float = Field(1e-6, gt=0.0)
    ik_iterations_reset: int = Field(30, ge=1)
    feedforward: bool = True
    walking: bool = False
    min_walk_height: float = Field(0.74, gt=0.2)
    max_walk_height: float = Field(0.745, gt=0.2)
    max_vx: float = Field(0.3, ge=0.0)
    max_vy: float = Field(0.15, ge=0.0)
    max_vyaw: float = Field(0.4, ge=0.0)
    single_support: float = Field(0.40, gt=0.0)
    double_support: float = Field(0.10, gt=0.0)
    swing_height: float = Field(0.04, ge=0.0)
    dcm_gain: float = Field(1.5, ge=0.0)
    attitude_gain: float = Field(0.5, ge=0.0)
    attitude_feedback: bool = True
    attitude_swing_gain: float = 0.0
    upper_body_filter: float = Field(0.2, gt=0.0, le=1.0)
    capture_gain: float = Field(0.5, ge=0.0)
    swing_margin: float = Field(0.1, ge=0.0, lt=0.5)
    min_width: float = Field(0.14, gt=0.08)
    capture_horizon: float = Field(0.0, ge=0.0)
    max_adjust: tuple[float, float] = (0.08, 0.10)
    settle_time: float = Field(0.8, ge=0.0)
    command_rate: tuple[float, float, float] = (0.4, 0.3, 0.8)
    single_support_gain: float = Field(1.0, ge=0.0)
    walk_com_kd: float | None = Field(3.5, ge=0.0)
    ankle_margin: float | None = Field(0.6, gt=0.0, le=1.0)
    upper_body_dynamics: bool = True
    momentum_gain: float = Field(0.5, ge=0.0)
    upper_body_input: Literal["measured", "target"] = "target"
    counter_rotation_gain: float = Field(2.0, ge=0.0)
    counter_rotation_time: float = Field(0.5, gt=0.0)
    max_counter_rotation: float = Field(0.2, gt=0.0)
    calibration: Path | None = None
