"""The ``g1_hierarchical`` retarget model: arm IK + manager + worker in N parallel MuJoCo environments.

Input: mapped episodes (``"target_workspace"``: the sim world frame with the robot starting at the origin,
facing +x) and Dex-3 hand targets. Per batch of up to ``num_envs`` episodes it resets one environment per
episode (seeded from the episode's seed), builds each reference (hold, blend, 30 -> 50 Hz resampling,
:mod:`.reference`), runs the manager at its own rate and the arm IK and worker at the control rate until
every reference ends or its environment fails, and samples the result back at the source timestamps
(:mod:`.output`). Failures (fall, wrist target too far, joint limits) go into ``valid`` / ``reason``.
"""

from __future__ import annotations

import functools
import logging
from collections.abc import Sequence
from typing import ClassVar, Literal

import numpy as np
from pydantic import Field

from trajbooster.core.config import ComponentConfig, component
from trajbooster.core.errors import EpisodeError
from trajbooster.core.interfaces import RetargetModel
from trajbooster.core.types import JointTrajectory, Layout, SourceEpisode, TargetEpisode
from trajbooster_g1.retarget.contract import contract_episode
from trajbooster_g1.retarget.env import HierarchicalEnv
from trajbooster_g1.retarget.output import Trace, layouts, to_target_episode
from trajbooster_g1.retarget.reference import Reference, build_reference, check_episode
from trajbooster_g1.robot import names
from trajbooster_g1.sim import SimConfig

log = logging.getLogger(__name__)


class G1HierarchicalConfig(ComponentConfig):
    """Settings of the hierarchical G1 retarget model."""

    type: Literal["g1_hierarchical"] = "g1_hierarchical"
    num_envs: int = Field(128, ge=1, description=(
        "parallel environments = episodes per retarget() call; results do not depend on it. The few hundred numpy "
        "calls of a control step cost about the same for any batch, so larger batches share them: 32 / 64 / 128 "
        "environments ran at 0.51 / 0.55 / 0.63 of the physics-only rate standing, 0.34 / 0.42 / 0.49 walking "
        "(docs/experiments/retarget_profile.md, 2026-12-25). A batch runs until its longest episode ends and holds "
        "its traces in memory (about 100 kB per control step at 128 environments)"))
    arm_ik: component("g1.arm_ik") = Field(
        default_factory=lambda: {"type": "dls", "iterations_per_step": 1, "waist": "all"}, validate_default=True,
        description="waist 'all' unless the worker holds waist joints (WorkerNeeds.held_joints): then the widest "
                    "mode that leaves them alone ('yaw' for HOMIE-style policies); an explicit waist that moves "
                    "them is refused")
    manager: component("g1.manager") = Field(
        default_factory=lambda: {"type": "planner"}, validate_default=True,
        description="planner: the committed learned manager tracks better on 6 s held-out references but worse "
                    "on 60 s episodes (it was trained on 5 s rollouts), see benchmarks/tracking.py")
    worker: component("g1.worker") = Field(default_factory=lambda: {"type": "model_based"}, validate_default=True,
                                           description="base command -> leg joints; model_based balances and squats "
                                                       "(walking: true to step), policy_file runs a trained policy")
    sim: SimConfig = Field(default_factory=SimConfig, description="sim.control_dt follows the worker's declared "
                           "control period when it has one (an explicit different one is refused)")
    hold_s: float = Field(1.0, ge=0, description="hold at the start pose before the blend (s)")
    blend_s: float = Field(1.0, ge=0, description="blend from the start pose to the first frame (s)")
    z_offset: float = Field(0.0, description="added to every wrist target height (m)")
    gravity_compensation: bool = Field(True, description="gravity / Coriolis feed-forward on arm and hand joints")
    velocity_feedforward: float = Field(0.5, ge=0, description="gain of the arm velocity feed-forward kd qd* (0: "
                                                               "off; see HierarchicalEnv)")
    velocity_filter: float = Field(0.5, gt=0, le=1, description="low-pass weight of the newest arm target speed")
    terminate_distance: float = Field(0.9, gt=0, description="a wrist this far from its target ends the episode (m)")
    export_waist: bool = Field(False, description="add the waist to the state (all three joints) and the action (the "
                                                  "ones the arm IK solves): the exported action then reproduces the "
                                                  "motion; with waist 'yaw' it has 33 columns, which the GR00T head "
                                                  "takes when its constant ones leave 32")
    walking_hold: tuple[str, ...] = Field(("waist_roll_joint", "waist_pitch_joint"),
                                          description="IK joints held while the base walks (see HierarchicalEnv)")
    max_pos_err: float = Field(0.10, gt=0, description="a wrist farther than this from its target invalidates a frame (m)")
    limit_tolerance: float = Field(0.02, ge=0, description="arm joint target this close to a limit is at the limit (rad)")


class G1HierarchicalRetarget(RetargetModel):
    """Hierarchical whole-body retargeting of the Unitree G1 (arm IK + manager + worker, MuJoCo)."""

    capabilities: ClassVar[frozenset[str]] = frozenset({"batched", "render"})

    def __init__(self, config: G1HierarchicalConfig, registry=None):
        if registry is None:
            from trajbooster.core.plugins import get_registry

            registry = get_registry()
        self.requested_config = config
        config, self.applied = apply_worker_needs(config, registry)
        super().__init__(config)
        for line in self.applied:
            log.info("g1_hierarchical applies the worker's needs: %s", line)
        self.registry = registry
        self.manager = registry.create("g1.manager", config.manager)
        self._env: HierarchicalEnv | None = None

    @classmethod
    def check_config(cls, config: G1HierarchicalConfig) -> list[tuple[str, str]]:
        """Settings that contradict what the worker declares it needs (held joints, control period)."""
        from trajbooster.core.plugins import get_registry

        try:
            apply_worker_needs(config, get_registry())
        except WorkerNeedsConflict as exc:
            return list(exc.problems)
        except (ValueError, OSError) as exc:  # the worker's layout / file cannot be read: its own check says so
            return [("worker", f"cannot read what the worker needs: {exc}")]
        return []

    @functools.cached_property
    def action_waist(self) -> tuple[str, ...] | None:
        """With ``export_waist``, the waist joints in the action: those the arm IK solves (a joint it does not
        solve only follows the measured waist); all three when it solves none."""
        if not self.config.export_waist:
            return None
        ik = self.registry.create("g1.arm_ik", self.config.arm_ik).joint_names
        return tuple(w for w in names.WAIST_JOINTS if w in ik) or None

    @property
    def state_layout(self) -> Layout:
        return layouts(self.config.export_waist, self.action_waist)[0]

    @property
    def action_layout(self) -> Layout:
        return layouts(self.config.export_waist, self.action_waist)[1]

    @property
    def hand_joint_names(self) -> tuple[str, ...]:
        return names.HAND_JOINTS

    @property
    def batch_size(self) -> int:
        return int(self.config.num_envs)

    @property
    def robot_type(self) -> str:
        """``unitree_g1``, as in the project's G1 demos and Unitree's own LeRobot datasets."""
        return "unitree_g1"

    def contract_episode(self) -> SourceEpisode:
        """A 1.5 s mapped episode the standing G1 reaches: both wrists sway a few cm around a pose in front."""
        return contract_episode(self.config.sim)

    def render(self, episode: TargetEpisode, height: int = 240, width: int = 320) -> np.ndarray:
        """Chase-camera replay of a retargeted episode (state joints, fitted waist, pelvis pose) with a table
        and object guessed from where the hands close (:mod:`trajbooster_g1.demos.inferred`; none when no hand
        closes).

        Returns:
            ``(T, height, width, 3)`` uint8 RGB frames.
        """
        from trajbooster_g1.demos.inferred import inferred_scene
        from trajbooster_g1.demos.render import render_target_episode

        return render_target_episode(episode, height, width, inferred_scene(episode))

    def make_env(self, num_envs: int, sim_model=None) -> HierarchicalEnv:
        """A fresh environment set with new arm IK and worker components (``sim_model``: a task-scene model,
        see :class:`~trajbooster_g1.sim.VecSim`)."""
        c = self.config
        return HierarchicalEnv(num_envs, c.sim, self.registry.create("g1.arm_ik", c.arm_ik),
                               self.registry.create("g1.worker", c.worker),
                               gravity_compensation=c.gravity_compensation, terminate_distance=c.terminate_distance,
                               walking_hold=c.walking_hold, velocity_feedforward=c.velocity_feedforward,
                               velocity_filter=c.velocity_filter, sim_model=sim_model)

    def _environment(self, n: int) -> HierarchicalEnv:
        if self._env is None or self._env.num_envs != n:
            self._env = self.make_env(n)
        return self._env

    def retarget(self, episodes: Sequence[SourceEpisode], hands: Sequence[JointTrajectory],
                 seeds: Sequence[int]) -> list[TargetEpisode]:
        if not len(episodes) == len(hands) == len(seeds):
            raise ValueError(f"got {len(episodes)} episodes, {len(hands)} hand trajectories, {len(seeds)} seeds")
        out: list[TargetEpisode] = []
        step = self.batch_size
        for s in range(0, len(episodes), step):
            out.extend(self._batch(episodes[s:s + step], hands[s:s + step], seeds[s:s + step]))
        return out

    def _batch(self, episodes: Sequence[SourceEpisode], hands: Sequence[JointTrajectory],
               seeds: Sequence[int]) -> list[TargetEpisode]:
        c = self.config
        n = len(episodes)
        env = self._environment(n)
        obs = env.reset(list(range(n)), list(seeds))
        refs: list[Reference] = []
        for i, (ep, h) in enumerate(zip(episodes, hands, strict=True)):
            try:
                hv = check_episode(ep, h, names.HAND_JOINTS)
            except EpisodeError as exc:
                raise EpisodeError(exc.message, episode=ep.episode_id, field=exc.field) from None
            refs.append(build_reference(
                ep, hv, names.HAND_JOINTS, obs.ee_pos[i], obs.ee_quat[i], obs.q(names.HAND_JOINTS)[i],
                dt=env.dt, hold_s=c.hold_s, blend_s=c.blend_s, z_offset=c.z_offset))
        env.begin(list(range(n)), refs)
        traces = run_episodes(env, self.manager, refs, obs)
        arm_cols = env.sim.joint_index(names.ARM_JOINTS)
        lower, upper = env.sim.lower[arm_cols], env.sim.upper[arm_cols]
        return [to_target_episode(ep, r, tr, env.dt, z_offset=c.z_offset, max_pos_err=c.max_pos_err, limit_tolerance=c.limit_tolerance,
                                  lower=lower, upper=upper, waist=c.export_waist, action_waist=self.action_waist)
                for ep, r, tr in zip(episodes, refs, traces, strict=True)]


class WorkerNeedsConflict(ValueError):
    """An explicit setting of ``g1_hierarchical`` contradicts what its worker needs."""

    def __init__(self, problems: list[tuple[str, str]]):
        super().__init__("; ".join(f"{f}: {m}" for f, m in problems))
        self.problems = problems


def apply_worker_needs(config: G1HierarchicalConfig, registry) -> tuple[G1HierarchicalConfig, list[str]]:
    """The config with the worker's declared needs applied, and what changed (one line each).

    * joints the worker holds are taken out of the arm IK (:meth:`ArmIKBase.lock_joints`), unless ``arm_ik``
      explicitly solves them;
    * ``sim.control_dt`` takes the worker's control period, unless it is set explicitly to another.

    Raises:
        WorkerNeedsConflict: an explicit setting contradicts the needs; the message says which and why.
    """
    worker_cls = registry.get("g1.worker", config.worker.type).cls
    needs = worker_cls.declared_needs(config.worker)
    applied: list[str] = []
    problems: list[tuple[str, str]] = []
    upd: dict = {}
    who = f"worker {config.worker.type!r}"
    if needs.held_joints:
        ik_cls = registry.get("g1.arm_ik", config.arm_ik.type).cls
        ik_cfg = config.arm_ik
        if "arm_ik" not in config.model_fields_set:  # the default: nothing in it was chosen by the user
            ik_cfg = type(ik_cfg).model_construct(_fields_set={"type"}, **ik_cfg.model_dump())
        why = (f"{who} holds {', '.join(needs.held_joints)} (the policy was trained with them locked, or drives "
               f"them itself), so the arm IK must leave them alone")
        try:
            new_ik, changed = ik_cls.lock_joints(ik_cfg, needs.held_joints)
        except ValueError as exc:
            setting, reason = exc.args if len(exc.args) == 2 else ("", str(exc))
            problems.append((f"arm_ik.{setting}".rstrip("."), f"{reason}: {why}; leave arm_ik.{setting} out and "
                                                              f"g1_hierarchical chooses a setting that does"))
            new_ik, changed = ik_cfg, []
        clash = sorted(set(ik_cls.solved_joints(new_ik) or ()) & set(needs.held_joints))
        if clash and not problems:
            problems.append(("arm_ik", f"arm IK {config.arm_ik.type!r} solves {', '.join(clash)}: {why}"))
        if changed:
            upd["arm_ik"] = new_ik
            applied += [f"arm_ik.{c} ({who} holds {', '.join(needs.held_joints)})" for c in changed]
    if needs.control_dt is not None and abs(config.sim.control_dt - needs.control_dt) > 1e-9:
        if "sim" in config.model_fields_set and "control_dt" in config.sim.model_fields_set:
            problems.append((
                "sim.control_dt", f"{config.sim.control_dt} s, but {who} runs at {needs.control_dt} s "
                                  f"({1 / needs.control_dt:g} Hz, the rate it was trained at); leave it out"))
        else:
            upd["sim"] = config.sim.model_copy(update={"control_dt": needs.control_dt})
            applied.append(f"sim.control_dt: {config.sim.control_dt} -> {needs.control_dt} ({who}'s control rate)")
    if problems:
        raise WorkerNeedsConflict(problems)
    for w in needs.warnings:
        applied.append(f"warning: {w}")
    return (config.model_copy(update=upd) if upd else config), applied


def run_episodes(env: HierarchicalEnv, manager, refs: Sequence[Reference], obs, on_step=None) -> list[Trace]:
    """Run freshly reset and begun environments (all of them) to the end of their references.

    Args:
        on_step: Called as ``on_step(env)`` after every control step (e.g. to record a scene's objects).

    Returns:
        One :class:`Trace` per environment, cut where its episode ended.
    """
    n = env.num_envs
    manager.reset(n, list(range(n)), refs, obs, env.command_limits)
    dec = manager.decimation(env.dt)
    rec_obs = [_snap(obs)]
    issued: list[tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]] = []
    end_step = np.full(n, -1)
    cmd = env.command.copy()
    s = 0
    while not env.done.all():
        if s % dec == 0:
            cmd = manager.act(env.k, obs)
        obs = env.step(cmd)
        issued.append((env.command.copy(), env.arm_target.copy(), env.hand_target.copy(), env.waist_target.copy()))
        rec_obs.append(_snap(obs))
        s += 1
        end_step[(end_step < 0) & env.done] = s
        if on_step is not None:
            on_step(env)
    seen = {k: np.stack([o[k] for o in rec_obs], axis=1) for k in rec_obs[0]}    # (N, S+1, ...) each
    sent = [np.stack([x[j] for x in issued], axis=1) for j in range(4)]          # (N, S, ...) each
    traces = []
    for i in range(n):
        e = int(end_step[i])
        cols = {k: v[i, :e + 1].copy() for k, v in seen.items()}
        command, arm_target, hand_target, waist_target = (v[i, :e].copy() for v in sent)
        traces.append(Trace(
            joint_pos=cols["joint_pos"], base_pos=cols["base_pos"], base_quat=cols["base_quat"],
            base_lin_vel=cols["base_lin_vel"], ee_pos=cols["ee_pos"], ee_quat=cols["ee_quat"],
            command=command, arm_target=arm_target, hand_target=hand_target, end_reason=env.end_reason[i],
            waist_target=waist_target))
    return traces


def _snap(obs) -> dict[str, np.ndarray]:
    return {"joint_pos": obs.joint_pos, "base_pos": obs.base_pos, "base_quat": obs.base_quat,
            "base_lin_vel": obs.base_lin_vel, "ee_pos": obs.ee_pos, "ee_quat": obs.ee_quat}
