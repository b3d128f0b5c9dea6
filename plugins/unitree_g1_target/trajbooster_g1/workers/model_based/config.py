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
        walking: Enable stepping (capabilities ``walk`` and ``turn``), experimental; off (default), velocity
            commands are refused. Measured (``benchmarks/g1_walking.py --full``): every single command is
            tracked within 13 %; random commands every 2 s with random arm targets every 1 s: no fall with the
            arms still, at 30 % or at 70 % of the arm ranges, 1 of 20 at 50 %, and 2 of 20 over the full ranges
            (20 of 200 over command seeds 7-16, ``--seeds 10``; 5 of 20 and 35 of 120 over seeds 7-12 without
            ``counter_rotation_gain``), so it stays off by default. Standing on both feet (zero command) with
            full-range arm motion: 0 of 20. What is left are slow lateral drifts over one sole: over about
            three steps the CoM moves 20 cm off the plan while the pelvis rolls, then a swing foot lands on an
            edge (``results/g1_walking_falls.png``).

            Tried before the counter-rotation and not kept (full ranges, seeds 7-9, the 18-fall defaults
            of then): a pelvis-rate term in the attitude feedback (0.05 s -> 17; 0.1 s unstable, 60)
            or an integral (1/s -> 34, 3/s -> 46); levelling the swing sole for the measured pelvis tilt with
            the ankles (19-20); two or three IK iterations per period (19 / 22; the IK's CoM residual, p99
            4.8 cm, goes to 0); holding the double support while the DCM error exceeds 3-5 cm (31-48);
            ``ankle_margin`` 0.45 / 0.8 / None (36 / 22 / 27); ``walk_com_kd`` 2.5 / 5 (17 / 23); ``com_kp``
            6 / 15 (17 / 21); ``single_support_gain`` 1.5 (24).

            Tried with the counter-rotation and not kept (full ranges, command seeds 7-16, 200 episodes;
            these defaults fall in 20): a nominal half width (``GaitParams.half_width``, 0.1185 m) of
            0.105 / 0.11 / 0.13 / 0.14 -> 28 / 26 / 30 / 37; ending a swing early (its remaining time halved once the lateral capture offset
            exceeds 3 / 5 cm after 40 % of the swing, or 3 cm after 20 % with 0.6 of the time) -> 54 / 28 /
            50; ``attitude_swing_gain`` 0.25 / 0.5 -> 46 / 75; ``roll_scale`` 0.75 / 1.0 -> 25 / 26;
            ``min_width`` 0.10 / 0.12 -> 20 / 20; ``GaitParams.adjust_until`` 0.7 / 0.95 -> 21 / 20; the
            lateral capture offset scaled 2 / 3 / 0.5 when it points to the swing foot's side (outwards) ->
            34 / 52 / 27, or 0.5 / 2 when it points inwards -> 22 / 32; the ZMP reference 1 / 2 cm inside the
            sole centres -> 24 / 43, 1 cm outside -> 43; the double-support load shares (``Locomotion.feet``)
            extrapolated 1 / 2 / 4 periods ahead along the planned ZMP -> 31 / 53 / 114, one period behind 31.
            What they were aimed at (seed 7, 620 double supports): the measured load of the new stance foot
            trails the planned share by 0.34 / 0.25 / 0.13 in the first / third / fifth period of the double
            support, and on average the lateral DCM error moves 1.4 cm towards the new stance foot during the
            double support and 1.1 cm further out over it during the single support that follows.
        min_walk_height: Lowest pelvis height command with a non-zero velocity (m). Measured: vx 0.2 walks at
            h 0.72-0.76 and falls at h <= 0.65; retargeting the held-out mobile references with the planner
            (4 sets of 64) fell in 39-61 % of episodes at 0.70, 30 % (one set) at 0.72, 6-14 % at 0.74 and
            9-17 % at 0.76 (walking low, and changing height while walking, cost balance).
        max_walk_height: Highest pelvis height while stepping (m): a higher height command is followed once
            the feet stand still. Measured on 32 held-out mobile retargeting references (learned M = 10
            manager, whose height commands spread over 0.72-0.76 while walking): 72 % of episodes fell when
            walking followed them, 31 % with this limit at 0.75, 3 % at 0.745 (the nearly straight stance knee
            leaves the leg IK no room to keep the pelvis level).
        max_vx: Largest |forward velocity| command when walking (m/s).
        max_vy: Largest |lateral velocity| command when walking (m/s).
        max_vyaw: Largest |yaw rate| command when walking (rad/s).
        single_support: Swing duration of a step (s).
        double_support: Double-support duration of a step (s).
        swing_height: Swing-foot clearance (m; flat ground).
        dcm_gain: Gain of the desired ZMP on the error of the divergent component of motion while walking.

            ``single_support`` 0.4, ``swing_height`` 0.04, ``dcm_gain`` 1.5 and ``walk_com_kd`` 3.5 came out
            of a random search over nine walking parameters (random commands, arms at 30 %, 3 command seeds x
            20 episodes; 42 settings run to the end), checked on five more command seeds. Over 8 seeds x 20
            episodes: 1 fall, against 19 with a swing of 0.5 s (the former default), 5 with a clearance of
            0.06, 3 with ``dcm_gain`` 1.0, 2 with ``walk_com_kd`` 2.5; the former defaults together fell in
            10 of 140. Shorter swings leave the CoM less time to drift out over one sole. Re-checked with the
            later walking defaults over the full arm ranges (seeds 7-9, 60 episodes; the defaults fall in 18):
            ``single_support`` 0.30 / 0.35 / 0.45 -> 28 / 22 / 26, ``double_support`` 0.06 / 0.14 / 0.2 / 0.3
            -> 37 / 19 / 24 / 35, ``swing_height`` 0.03 -> 21.
        attitude_feedback: While walking, the hips answer the measured pelvis attitude error (the measured
            pelvis against the IK's): see ``attitude_gain`` / ``attitude_swing_gain``.
        attitude_gain: Supporting-hip offset per rad of measured pelvis attitude error while walking (turns
            the pelvis back). Measured with the other walking defaults (random commands, random arm targets
            every 1 s; falls, without -> at 0.5): full arm ranges 35 -> 18 of 60 (seeds 7-9; on seeds 7-8
            0.3 gave 13 of 40 and 1.0 19, 0.5 11), 30 % 2 -> 0 of 80 (seeds 7-10), arms still 0 -> 0 of 40.
            Per axis (full ranges, seeds 7-9): without the roll term 23, with the roll term's sign flipped 43,
            twice the roll term 16, without the pitch term 31, without the yaw term 19.
        attitude_swing_gain: Swing-hip offset per rad of the same error. The earlier -1 (turn the swing leg
            back so its foot lands where planned) fell more: 30 of 60 at the full ranges and 7 of 60 at 30 %;
            correcting the swing foot's IK target by the measured pelvis pose fell in 20 of 20 even at 30 %.
        upper_body_filter: Per-step low-pass factor of the upper-body joints the IK uses when walking (see
            ``upper_body_input``; 1 = unfiltered).
        capture_gain: Capture-step gain: during a swing the landing moves by this times the DCM error
            (measured minus planned) predicted for the touchdown; 0 disables step adjustment (see
            :meth:`~trajbooster_g1.workers.model_based.walking.Locomotion.step`). Measured (random commands,
            arms at 30 %, 6 command seeds x 20 episodes of 20 s, ``walk_com_kd`` 1.5): 19 falls at 0, 8 at 0.5;
            1.0 was worse on one seed (3 of 20 against 1). With the later walking defaults over the full arm
            ranges (seeds 7-9, 60 episodes): 0 / 0.25 / 0.35 / 0.5 / 0.75 / 1.0 -> 25 / 25 / 18 / 18 / 25 / 31
            falls; 1.0 with ``max_adjust`` (0.08, 0.15) 33, and 1.0 with a 5 cm lateral dead zone 23: stepping
            harder does not catch the arms' disturbance.
        swing_margin: Share of the swing at each end with the foot moving only vertically; the horizontal
            motion (minimum jerk) fills the rest, so a smaller margin means a gentler swing-leg acceleration
            (its reaction torque can spin the stance foot on the floor).
        min_width: Smallest lateral distance between the sole centres of a planned landing (m): lateral
            steps that would bring the feet closer (crossing) land wider.
        capture_horizon: Longest extrapolation of the DCM error towards the touchdown (s).
        max_adjust: Largest capture-step move of a landing, ``(forward, lateral)`` in the heading frame (m).
        settle_time: After a reset, velocity commands wait this long (s) before the first step.
        command_rate: Largest rate of change of the walking command ``(vx, vy, vyaw)`` (m/s^2, m/s^2, rad/s^2).
        walk_com_kd: ``com_kd`` of environments that are walking (None: ``com_kd``); more velocity damping
            than standing needs (random commands, arms at 30 %, 120 episodes: with ``capture_gain`` 0.5 and a
            0.5 s swing, 8 falls at 1.5, 5 at 2.5; see ``dcm_gain`` for 3.5).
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

            Measured (random commands and random arm targets every 1 s, 20 episodes x 20 s per command seed;
            falls; all three off and ``"measured"`` -> ``upper_body_dynamics`` and ``momentum_gain`` 0.5 with
            ``"measured"`` -> the defaults): full arm ranges 59 -> 51 -> 35 of 60 (3 seeds), 70 % 25 -> 16 -> 7
            of 40, 50 % 9 of 60 -> 3 of 60 -> 2 of 40, 30 % 1 of 140 -> 3 of 120 -> 2 of 200 (10 seeds), arms
            still 0 of 140 -> 1 of 20 -> 0 of 60. Letting the IK follow the measured arms faster (no low-pass,
            or a velocity lead) or feeding the measured arm velocities to the feed-forward fell within 2-3 s.
        counter_rotation_gain: While walking, the IK's pelvis roll and pitch targets turn against the upper
            body's own angular momentum and leak back to level
            (:mod:`~trajbooster_g1.workers.model_based.counter_rotation`); this is ``k`` there, 0 disables.
            Measured (random commands, full-range random arm targets every 1 s, command seeds 7-9, 60
            episodes of 20 s; falls): 0 -> 18, 1 -> 14, 2 -> 6 (seeds 10-12: 17 -> 7), 2.5 -> 9, 3 -> 11,
            4 (with ``max_counter_rotation`` 0.3) -> 35; at 2, only roll 11, only pitch 15, roll and pitch plus
            half a yaw term 11, yaw alone (k 1) 18. Around it nothing else moved the count beyond the seeds'
            spread (6-12 of 60): ``attitude_gain`` 0.3 / 0.8, ``capture_gain`` 0.35 / 0.75, ``dcm_gain`` 2.5,
            ``momentum_gain`` 0 / 1, ``upper_body_filter`` 0.3, ``pitch_weight`` 0.1 / 1.
        counter_rotation_time: Leak time constant of the counter-rotation (s); measured at gain 2 (seeds 7-9):
            0.3 -> 11, 0.5 -> 6, 1.0 -> 9 falls.
        max_counter_rotation: Largest counter-rotation about each axis (rad); 0.3 instead of 0.2 -> 7 falls.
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
