"""Mutation test of the test suite and the contract kit: plant one small defect at a time, run the tests
that should notice it, record killed or survived.

Each mutant is ``(file, exact original snippet, replacement, tests to run)``. The runner copies the working
tree (``git ls-files``: tracked and untracked-but-not-ignored files) into a temporary folder once, then for
every mutant writes the mutated file there, runs ``pytest -x`` on its tests inside the copy (the copy's
packages shadow the editable installs through ``PYTHONPATH``; no bytecode is written, so a restored file is
never shadowed by a stale cache), restores the file and records the outcome:

* ``killed``: some test failed (or the mutated module failed to import in collection);
* ``survived``: every selected test passed;
* ``timeout``: the tests ran past ``--timeout`` seconds (counted as not killed);
* ``not applicable``: the snippet is not in the file exactly once (the file changed; re-point the mutant);
* ``error``: pytest could not run the selection (a test path that does not exist).

Why an explicit list instead of mutmut or cosmic-ray: the repository is four distributions (core and three
plugins, each installed editable, with their own test folders and a shared kit), and both tools mutate one
package tree against one test command and generate thousands of mostly trivial mutants (operator swaps),
each needing minutes of MuJoCo or training tests here. A short list of defects a user would care about
(swapped hands, quaternion order, units, statistics, dropped frames), each with the tests that own the
behaviour, runs in well under an hour on two cores and says which test was meant to catch what.

Usage::

    python benchmarks/mutation.py                 # every mutant, writes benchmarks/results/mutation.json
    python benchmarks/mutation.py --check         # only report which snippets still apply
    python benchmarks/mutation.py --only out_swap,kin_xyzw --timeout 300     # prints, writes nothing
    python benchmarks/mutation.py --only rot_angle_half --merge   # re-run some, update their JSON records

Each record names the commit its run used (``commit``).
"""

from __future__ import annotations

import argparse
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import asdict, dataclass
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _results import write_json  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
OUT = REPO / "benchmarks" / "results" / "mutation.json"
PACKAGE_ROOTS = ("", "plugins/agibot_source", "plugins/unitree_g1_target", "plugins/gr00t_policy")
G1 = "plugins/unitree_g1_target"
AGI = "plugins/agibot_source"
GR = "plugins/gr00t_policy"


@dataclass(frozen=True)
class Mutant:
    """One planted defect.

    Attributes:
        id: Short name.
        file: Path relative to the repository root.
        original: Exact snippet that must occur once in the file.
        replacement: What it becomes.
        tests: pytest node ids or files (relative to the repository root) that own the behaviour.
        defect: The defect, in words.
        issue: True for the seven survivors of issue #29's first probe.
    """

    id: str
    file: str
    original: str
    replacement: str
    tests: tuple[str, ...]
    defect: str
    issue: bool = False


G1_CONTRACT = f"{G1}/tests/test_g1_contract.py"
RETARGET_CONTRACT = f"{G1}/tests/test_retarget_contract.py"
AGI_CONTRACT = f"{AGI}/tests/test_agibot_contract.py"
GR_CONTRACT = f"{GR}/tests/test_gr00t_contract.py"
KIT = "tests/test_kit_broken.py"

MUTANTS: tuple[Mutant, ...] = (
    # --- the seven survivors of the first probe -------------------------------------------------------------
    Mutant("out_swap_arms_hands", f"{G1}/trajbooster_g1/retarget/output.py",
           "arm, hand, cmd = issued(trace.arm_target), issued(trace.hand_target), issued(trace.command)",
           "arm, hand, cmd = np.roll(issued(trace.arm_target), 7, 1), np.roll(issued(trace.hand_target), 7, 1), "
           "issued(trace.command)",
           (f"{G1}/tests/test_retarget_model.py", RETARGET_CONTRACT, f"{G1}/tests/test_demos_pipeline.py"),
           "retarget output: left/right arm and hand action columns swapped", issue=True),
    Mutant("learned_ignores_input", f"{G1}/trajbooster_g1/managers/learned.py",
           "out = self.net(torch.from_numpy(np.ascontiguousarray(feats, dtype=np.float64))).numpy()",
           "out = self.net(torch.zeros_like(torch.from_numpy(np.ascontiguousarray(feats, dtype=np.float64)))).numpy()",
           (f"{G1}/tests/test_manager_learned.py", RETARGET_CONTRACT),
           "learned manager ignores its input features", issue=True),
    Mutant("norm_mean_as_min", f"{GR}/trajbooster_gr00t/normalize.py",
           'mm = cls(*(np.asarray(stats[k], dtype=np.float64).reshape(-1) for k in ("min", "max", "mean")))',
           'mm = cls(*(np.asarray(stats[k], dtype=np.float64).reshape(-1) for k in ("mean", "max", "mean")))',
           (f"{GR}/tests/test_normalize_augment.py", f"{GR}/tests/test_policy.py", GR_CONTRACT),
           "policy min-max normaliser built with the mean as the minimum", issue=True),
    Mutant("kin_xyzw", f"{G1}/trajbooster_g1/kinematics.py",
           "pos[t], quat[t] = p, matrix_to_quat(r)",
           "pos[t], quat[t] = p, np.roll(matrix_to_quat(r), -1, axis=-1)",
           (G1_CONTRACT, f"{G1}/tests/test_kinematics_mujoco.py"),
           "G1 kinematics returns xyzw instead of wxyz quaternions", issue=True),
    Mutant("mapper_nan_quat", f"{AGI}/trajbooster_agibot/mapper.py",
           'for name in ("ee_pos", "ee_quat", "closure"):', 'for name in ("ee_pos", "closure"):',
           (f"{AGI}/tests/test_agibot_mapper_nan.py", AGI_CONTRACT, f"{AGI}/tests/test_agibot_mapper.py"),
           "workspace mapper lets NaN quaternions through", issue=True),
    Mutant("summary_tracking_x10", "trajbooster/core/retarget_runner.py",
           '"pos_err_mean_cm": float(pos.mean() * 100) if pos.size else None,',
           '"pos_err_mean_cm": float(pos.mean() * 1000) if pos.size else None,',
           ("tests/test_tracking_metrics.py", "tests/test_pipeline.py"),
           "run records and summary: tracking error 10 times too large", issue=True),
    Mutant("mj_knee_ankle_exclude", f"{G1}/trajbooster_g1/robot/mj_model.py",
           'spec.add_exclude(bodyname1=f"{side}_knee_link", bodyname2=f"{side}_ankle_roll_link")',
           "pass",
           (f"{G1}/tests/test_model.py", f"{G1}/tests/test_sim.py"),
           "knee/ankle collision exclusion removed from the MuJoCo model", issue=True),
    # --- core ----------------------------------------------------------------------------------------------------
    Mutant("rot_xyzw_to_wxyz", "trajbooster/core/rotations.py",
           "return np.concatenate([q[..., 3:4], q[..., :3]], axis=-1)",
           "return np.concatenate([q[..., :3], q[..., 3:4]], axis=-1)",
           ("tests/test_rotations.py",), "xyzw -> wxyz conversion leaves the order unchanged"),
    Mutant("rot_angle_half", "trajbooster/core/rotations.py",
           "return 2.0 * np.arccos(np.clip(dot, 0.0, 1.0))", "return np.arccos(np.clip(dot, 0.0, 1.0))",
           ("tests/test_rotations.py", KIT), "rotation error reported as half the angle"),
    Mutant("seed_ignores_episode", "trajbooster/core/seeding.py",
           'h.update(b"\\x00" + str(k).encode())', "pass",
           ("tests/test_seeding.py", "tests/test_pipeline.py"), "per-episode seeds ignore the episode id"),
    Mutant("select_by_position", "trajbooster/core/types.py",
           "        return self.positions[:, idx]", "        return self.positions[:, : len(idx)]",
           (f"{G1}/tests/test_dex3_kinematics.py", G1_CONTRACT, "tests/test_pipeline.py"),
           "JointTrajectory.select ignores the names (first columns)"),
    Mutant("layout_slice_off_by_one", "trajbooster/core/types.py",
           "return slice(start, start + len(g.names))", "return slice(start, start + len(g.names) - 1)",
           ("tests/test_exporter.py", f"{G1}/tests/test_retarget_model.py"), "Layout.slice drops a group's last column"),
    Mutant("exporter_drops_last_frame", "trajbooster/core/exporter.py",
           "            for i in range(ep.num_frames):", "            for i in range(ep.num_frames - 1):",
           ("tests/test_exporter.py",), "exporter drops every episode's last frame"),
    Mutant("pipeline_redoes_done", "trajbooster/core/pipeline.py",
           "            if rec is None:\n                out.append(eid)",
           "            if rec is None or True:\n                out.append(eid)",
           ("tests/test_pipeline.py",), "resume redoes finished episodes"),
    Mutant("validate_err_tol", "trajbooster/testing/validation.py",
           "ERR_TOL = 1e-4", "ERR_TOL = 1e9", (KIT,), "kit: reported tracking errors never compared"),
    Mutant("kit_rigid_tolerance", "trajbooster/testing/checks_semantic_values.py",
           "RIGID_ATOL = 1e-6", "RIGID_ATOL = 10.0", (KIT,), "kit: rigid-motion kinematics check always passes"),
    Mutant("kit_hand_still_tolerance", "trajbooster/testing/checks_semantic_hands.py",
           "STILL_ATOL = 1e-9", "STILL_ATOL = 1e9", (KIT,), "kit: hand-identity checks never see the still hand move"),
    # --- Agibot source plugin ------------------------------------------------------------------------------------
    Mutant("reader_quat_order", f"{AGI}/trajbooster_agibot/proprio.py",
           'return xyzw_to_wxyz(q) if order == "xyzw" else q', "return q",
           (f"{AGI}/tests/test_agibot_reader.py", AGI_CONTRACT), "reader keeps the file's xyzw quaternions"),
    Mutant("reader_no_quat_norm_check", f"{AGI}/trajbooster_agibot/proprio.py",
           "bad = np.abs(norm - 1.0) > tol", "bad = np.abs(norm - 1.0) > 1e9",
           (f"{AGI}/tests/test_agibot_bad_input.py", f"{AGI}/tests/test_agibot_reader.py"),
           "reader accepts non-unit quaternions"),
    Mutant("gripper_closure_inverted", f"{AGI}/trajbooster_agibot/closure.py",
           "return (opening_mm - open_mm) / (closed_mm - open_mm)",
           "return (closed_mm - opening_mm) / (closed_mm - open_mm)",
           (f"{AGI}/tests/test_agibot_real_files.py",), "gripper state read in the wrong direction (open becomes 1)"),
    Mutant("subtask_end_inclusive", f"{AGI}/trajbooster_agibot/source.py",
           "out.append(Subtask(start, end - 1, text, skill))", "out.append(Subtask(start, end, text, skill))",
           (f"{AGI}/tests/test_agibot_real_files.py",), "Agibot subtask end_frame read as inclusive"),
    Mutant("empty_dataset_is_shape_error", f"{AGI}/trajbooster_agibot/proprio.py",
           "        if ds.size == 0:  # real files", "        if False:  # real files",
           (f"{AGI}/tests/test_agibot_real_files.py",), "a (0,) 'not recorded' dataset rejected as a shape error"),
    Mutant("closure_ignores_action", f"{AGI}/trajbooster_agibot/closure.py",
           "if action is not None and cfg.closure_from in", "if False and cfg.closure_from in",
           (f"{AGI}/tests/test_agibot_real_files.py",), "the commanded 0..1 gripper closure is never used"),
    Mutant("archive_member_escapes", f"{AGI}/trajbooster_agibot/storage.py",
           'if name.is_absolute() or ".." in name.parts or not name.parts:', "if not name.parts:",
           (f"{AGI}/tests/test_agibot_real_files.py",), "an archive member named ../x is served (path escape)"),
    Mutant("mapper_no_beta", f"{AGI}/trajbooster_agibot/mapper.py",
           "out[..., 1] = c.beta * pos[..., 1]", "out[..., 1] = pos[..., 1]",
           (f"{AGI}/tests/test_agibot_mapper.py",), "mapper forgets the arm-length ratio beta on y"),
    Mutant("mapper_never_flags", f"{AGI}/trajbooster_agibot/mapper.py",
           "clipped = ((pos[..., 2] < c.z_min) | (pos[..., 2] > c.z_max)).any(axis=1)",
           "clipped = np.zeros(pos.shape[0], bool)",
           (AGI_CONTRACT, f"{AGI}/tests/test_agibot_mapper.py"), "mapper clips z but never flags a frame"),
    Mutant("mapper_target_stats_swapped", f"{AGI}/trajbooster_agibot/mapper.py",
           "self.target.mean[:, 0]", "self.target.mean[::-1, 0]",
           (f"{AGI}/tests/test_agibot_mapper.py", AGI_CONTRACT), "mapper uses the other hand's target mean x"),
    Mutant("mapper_no_axes_rotation", f"{AGI}/trajbooster_agibot/mapper.py",
           "q = quat_multiply(q, np.asarray(c.ee_axes_rotation, float))", "q = q",
           (f"{AGI}/tests/test_agibot_mapper_axes.py", f"{AGI}/tests/test_agibot_mapper.py"),
           "mapper ignores ee_axes_rotation"),
    # --- G1 target plugin ------------------------------------------------------------------------------------------
    Mutant("dex3_zeros", f"{G1}/trajbooster_g1/dex3.py",
           "q = self.open[None] + c[:, :, None] * (self.closed - self.open)[None]",
           "q = self.open[None] + 0.0 * c[:, :, None] * (self.closed - self.open)[None]",
           (G1_CONTRACT, f"{G1}/tests/test_dex3_kinematics.py"), "Dex-3 mapper returns the open pose always"),
    Mutant("dex3_swapped", f"{G1}/trajbooster_g1/dex3.py",
           "q = self.open[None] + c[:, :, None] * (self.closed - self.open)[None]",
           "q = self.open[None] + c[:, ::-1, None] * (self.closed - self.open)[None]",
           (G1_CONTRACT, f"{G1}/tests/test_dex3_kinematics.py"), "Dex-3: left closure drives the right hand"),
    Mutant("out_invalid_reason", f"{G1}/trajbooster_g1/retarget/output.py",
           'what = "joint limits" if limited[i] else "target too far"', 'what = "target too far"',
           (f"{G1}/tests/test_retarget_model.py", f"{G1}/tests/test_retarget_reference.py"),
           "invalid-frame reason never says joint limits"),
    Mutant("out_pos_err_max_axis", f"{G1}/trajbooster_g1/retarget/output.py",
           "pos_err = np.linalg.norm(ee_pos - tgt_pos, axis=-1)", "pos_err = np.abs(ee_pos - tgt_pos).max(axis=-1)",
           (RETARGET_CONTRACT, f"{G1}/tests/test_retarget_model.py"), "position error as the largest axis error"),
    Mutant("reference_z_offset_sign", f"{G1}/trajbooster_g1/retarget/reference.py",
           "pos[..., 2] += z_offset", "pos[..., 2] -= z_offset",
           (f"{G1}/tests/test_retarget_reference.py", f"{G1}/tests/test_retarget_model.py"),
           "reference subtracts the height offset"),
    Mutant("planner_comfort_sign", f"{G1}/trajbooster_g1/managers/planner.py",
           "dx = mid[k][0] - c.comfort_x * cos - bx", "dx = mid[k][0] + c.comfort_x * cos - bx",
           (f"{G1}/tests/test_manager_planner.py",), "planner places the base in front of the hands"),
    Mutant("kin_waist_ignored", f"{G1}/trajbooster_g1/kinematics.py",
           "            q[self._iq] = row", "            q[self._iq[:14]] = row[:14]",
           (G1_CONTRACT, f"{G1}/tests/test_kinematics_mujoco.py"), "kinematics ignores the waist joints"),
    Mutant("ik_no_active_set", f"{G1}/trajbooster_g1/ik/solver.py",
           "            out = free[todo] & ((q_new < self.lower) | (q_new > self.upper))",
           "            out = free[todo] & False",
           (f"{G1}/tests/test_ik.py",),
           "arm IK clamps its step at joint limits instead of re-solving the other joints (active set off)"),
    Mutant("flange_offset_world_axes", f"{AGI}/trajbooster_agibot/closure.py",
           'pos = flange_pos + np.einsum("nhij,j->nhi", rot, offset_pos)', "pos = flange_pos + offset_pos",
           (f"{AGI}/tests/test_agibot_reader.py",), "flange-to-TCP offset added in base axes, not flange axes"),
    Mutant("modality_slices_shifted", "trajbooster/core/exporter.py",
           'out[g.name] = {"start": s.start, "end": s.stop}', 'out[g.name] = {"start": s.start + 1, "end": s.stop}',
           ("tests/test_exporter.py", "tests/test_lerobot_ecosystem.py"), "modality.json group slices off by one"),
    # --- GR00T policy plugin ---------------------------------------------------------------------------------------
    Mutant("norm_unnormalize_no_offset", f"{GR}/trajbooster_gr00t/normalize.py",
           "return (x.clamp(-1.0, 1.0) + 1.0) * 0.5 * span + lo", "return (x.clamp(-1.0, 1.0) + 1.0) * 0.5 * span",
           (f"{GR}/tests/test_normalize_augment.py", f"{GR}/tests/test_policy.py"),
           "unnormalise forgets the minimum"),
    Mutant("pad_truncates", f"{GR}/trajbooster_gr00t/normalize.py",
           "    if d > size:\n        raise ValueError", "    if d > 10 * size:\n        raise ValueError",
           (f"{GR}/tests/test_normalize_augment.py",), "padding silently accepts too-wide vectors"),
    Mutant("jitter_hue_off_axis", f"{GR}/trajbooster_gr00t/augment.py",
           "rot = torch.tensor([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])",
           "rot = torch.tensor([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])",
           (f"{GR}/tests/test_normalize_augment.py",), "hue shift rotates the luma axis"),
    Mutant("norm_state_as_action", f"{GR}/trajbooster_gr00t/backend.py",
           "return pad_last(spec.state.normalize(state), MAX_STATE_DIM, STATE_KEY)",
           "return pad_last(spec.state.normalize(state) * 0.0, MAX_STATE_DIM, STATE_KEY)",
           (f"{GR}/tests/test_policy.py", f"{GR}/tests/test_convergence.py"), "policy input state zeroed"),
)


def _copy_tree(dest: Path) -> None:
    files = subprocess.run(["git", "ls-files", "-co", "--exclude-standard", "-z"], cwd=REPO, check=True,
                           capture_output=True).stdout.decode().split("\0")
    for rel in filter(None, files):
        src = REPO / rel
        if src.is_file():
            (dest / rel).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(src, dest / rel)


def _first_failure(output: str) -> str | None:
    m = re.search(r"^(?:FAILED|ERROR) (\S+)", output, flags=re.M)
    return m.group(1) if m else None


def run_mutant(m: Mutant, root: Path, timeout: float) -> dict:
    """Apply ``m`` in the copy at ``root``, run its tests, restore the file; return the record."""
    path = root / m.file
    record = {**asdict(m), "status": None, "seconds": 0.0, "caught_by": None}
    record.pop("original"), record.pop("replacement")
    text = path.read_text() if path.is_file() else ""
    if text.count(m.original) != 1:
        record["status"] = "not applicable"
        record["why"] = f"snippet found {text.count(m.original)} times in {m.file}"
        return record
    missing = [t for t in m.tests if not (root / t.split("::")[0]).exists()]
    if missing:
        record["status"], record["why"] = "error", f"test paths missing: {missing}"
        return record
    env = dict(os.environ, PYTHONDONTWRITEBYTECODE="1", HF_HUB_OFFLINE="1", MUJOCO_GL=os.environ.get("MUJOCO_GL", "egl"),
               PYOPENGL_PLATFORM=os.environ.get("PYOPENGL_PLATFORM", "egl"),
               PYTHONPATH=os.pathsep.join(str(root / p) for p in PACKAGE_ROOTS))
    path.write_text(text.replace(m.original, m.replacement))
    start = time.monotonic()
    try:
        proc = subprocess.run([sys.executable, "-m", "pytest", "-x", "-q", "-p", "no:cacheprovider", *m.tests],
                              cwd=root, env=env, capture_output=True, text=True, timeout=timeout)
        out = proc.stdout + proc.stderr
        if proc.returncode == 0:
            record["status"] = "survived"
        elif proc.returncode in (1, 2):  # test failures, or the mutated module broke collection
            record["status"] = "killed"
            record["caught_by"] = _first_failure(out) or "collection error"
        else:
            record["status"], record["why"] = "error", out[-2000:]
    except subprocess.TimeoutExpired:
        record["status"] = "timeout"
    finally:
        path.write_text(text)
        record["seconds"] = round(time.monotonic() - start, 1)
    return record


def kit_demonstrations() -> dict[str, list[str]]:
    """Every semantic kit check (``checks_semantic_*`` and the NaN-in-every-field check) with the broken
    components of ``tests/broken`` that ``tests/test_kit_broken.py`` shows it catching."""
    sys.path.insert(0, str(REPO))
    from tests.test_kit_broken import BROKEN
    from trajbooster.testing import CATALOGUE

    semantic = [c.name for c in CATALOGUE if ".checks_semantic_" in c.func.__module__] + ["check_mapper_nan_input"]
    return {name: [b.defect for b in BROKEN if b.check == name] for name in semantic}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--only", default="", help="comma-separated mutant ids")
    parser.add_argument("--timeout", type=float, default=600.0, help="seconds per mutant (default 600)")
    parser.add_argument("--check", action="store_true", help="only report which snippets apply")
    parser.add_argument("--merge", action="store_true",
                        help="re-run the --only mutants and update their records in an existing --out file")
    parser.add_argument("--out", type=Path, default=OUT)
    args = parser.parse_args(argv)
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=REPO, capture_output=True,
                            text=True).stdout.strip()
    dirty = bool(subprocess.run(["git", "status", "--porcelain", "--", ".", ":!benchmarks/results"], cwd=REPO,
                                capture_output=True, text=True).stdout)  # results files do not change the code
    chosen = [m for m in MUTANTS if not args.only or m.id in args.only.split(",")]
    records = []
    with tempfile.TemporaryDirectory(prefix="trajbooster-mutation-") as tmp:
        root = Path(tmp)
        _copy_tree(root)
        for m in chosen:
            if args.check:
                n = (root / m.file).read_text().count(m.original) if (root / m.file).is_file() else 0
                print(f"{m.id:30s} {'applies' if n == 1 else f'NOT APPLICABLE ({n} matches)'}")
                continue
            rec = run_mutant(m, root, args.timeout)
            rec["commit"] = commit + ("+uncommitted" if dirty else "")
            records.append(rec)
            print(f"{m.id:30s} {rec['status']:15s} {rec['seconds']:7.1f} s  {rec.get('caught_by') or ''}", flush=True)
    if args.check:
        return 0
    if args.merge and args.out.exists():
        import json

        fresh = {r["id"]: r for r in records}
        old = json.loads(args.out.read_text())["mutants"]
        records = [fresh.pop(r["id"], r) for r in old if r["id"] in {m.id for m in MUTANTS}] + list(fresh.values())
    applicable = [r for r in records if r["status"] in ("killed", "survived", "timeout")]
    killed = [r for r in applicable if r["status"] == "killed"]
    summary = {"mutants": len(records), "applicable": len(applicable), "killed": len(killed),
               "survived": [r["id"] for r in applicable if r["status"] == "survived"],
               "timeout": [r["id"] for r in applicable if r["status"] == "timeout"],
               "not_applicable": [r["id"] for r in records if r["status"] == "not applicable"],
               "error": [r["id"] for r in records if r["status"] == "error"],
               "killed_fraction": round(len(killed) / len(applicable), 4) if applicable else None,
               "issue_survivors_killed": sorted(r["id"] for r in killed if r["issue"]),
               "per_mutant_timeout_s": args.timeout}
    print(f"killed {len(killed)} of {len(applicable)} applicable mutants ({summary['killed_fraction']})")
    if not args.only or args.merge:
        write_json({"summary": summary, "kit_semantic_checks_and_their_broken_components": kit_demonstrations(),
                    "tool": "explicit list (benchmarks/mutation.py; see its docstring for why not "
                    "mutmut)", "mutants": records}, args.out)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
