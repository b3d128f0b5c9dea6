"""configs/agibot_to_baxter.yaml end to end on one episode per task of the bundled Agibot sample: retarget onto Baxter
with urdf_arms and export; the triplets load in LeRobot with Baxter's URDF joint names, and the exported joints put
Baxter's grippers (forward kinematics by Pinocchio straight from the URDF, not through the plugin) where the run
says they are, on the mapped targets."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[1]
CONFIG = REPO / "configs" / "agibot_to_baxter.yaml"
EXE = str(Path(sys.executable).with_name("trajbooster"))
pytestmark = pytest.mark.slow
BAXTER_BASE_HEIGHT = 0.924  # m: the bottom of the pedestal's collision mesh lies this far below Baxter's `base`


def test_agibot_sample_retargets_onto_baxter_and_exports(tmp_path):
    out = tmp_path / "run"
    env = {**os.environ, "HF_HUB_OFFLINE": "1", "MUJOCO_GL": "egl"}
    res = subprocess.run([EXE, "validate", str(CONFIG)], cwd=REPO, env=env, capture_output=True, text=True)
    assert res.returncode == 0, res.stdout + res.stderr
    res = subprocess.run([EXE, "run", str(CONFIG), "--set", f"output_dir={out}", "--set", "source.episodes_per_task=1",
                          "--set", "export.image_size=[64,64]", "--stage", "retarget", "--stage", "export"],
                         cwd=REPO, env=env, capture_output=True, text=True, timeout=900)
    assert res.returncode == 0, (res.stdout + res.stderr)[-3000:]
    records = [json.loads(line) for line in (out / "episodes.jsonl").read_text().splitlines()]
    retargeted = {r["episode_id"]: r for r in records if r["stage"] == "retarget"}
    assert len(retargeted) == 5  # the sample's 4 tasks, one of them with gripper and hand episodes
    # measured: every frame valid, 0.001-0.09 cm mean position error. The workspace fit sees these 5 episodes:
    # fitted on the first 3 (one task) instead, the mapped hands sit closer in and the forearm meets the torso
    ok = [r for r in retargeted.values() if r["status"] == "ok"]
    assert len(ok) == 5 and all(r["pos_err_mean_cm"] < 1.0 for r in ok), retargeted

    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    ds = LeRobotDataset("trajbooster/agibot_to_baxter", root=out / "dataset", video_backend="pyav")
    assert ds.num_episodes == len(ok)
    assert ds.meta.robot_type == "baxter"
    names = ds.meta.features["action"]["names"]
    names = names if isinstance(names, list) else [n for v in names.values() for n in v]
    left = [f"left_{j}" for j in ("s0", "s1", "e0", "e1", "w0", "w1", "w2")]
    assert names[:7] == left and names[7:14] == [n.replace("left", "right") for n in left]
    assert names[14:] == ["l_gripper_l_finger_joint", "l_gripper_r_finger_joint", "r_gripper_l_finger_joint",
                          "r_gripper_r_finger_joint"]
    item = ds[0]
    assert tuple(item["observation.images.head"].shape) == (3, 64, 64)

    # independent check: Pinocchio FK of the exported state, from the URDF, against the retargeted targets
    import pinocchio as pin

    from trajbooster.core.robot_descriptions import robot_urdf

    model = pin.buildModelFromUrdf(str(robot_urdf("baxter")))
    data = model.createData()
    first = ok[0]["episode_id"]
    saved = np.load(out / "retargeted" / f"{first}.npz")
    target, achieved = saved["ee_target_pos"], saved["ee_pos"]
    ep0 = ds.meta.episodes[0]
    rows = range(ep0["dataset_from_index"], ep0["dataset_to_index"])
    errs, to_target = [], []
    for t, row in enumerate(rows):
        state = ds.hf_dataset[row]["observation.state"].numpy().astype(float)
        q = pin.neutral(model)
        for name, v in zip(names, state, strict=True):
            q[model.joints[model.getJointId(name)].idx_q] = v
        pin.framesForwardKinematics(model, data, q)
        for h, frame in enumerate(("left_gripper", "right_gripper")):
            p = data.oMf[model.getFrameId(frame)].translation + [0.0, 0.0, BAXTER_BASE_HEIGHT]
            errs.append(np.linalg.norm(p - achieved[t, h]))
            to_target.append(np.linalg.norm(p - target[t, h]))
    assert len(errs) == 2 * target.shape[0]
    assert max(errs) < 1e-4, max(errs)  # the exported joints (float32) are the pose the run reports as achieved
    assert np.mean(to_target) < 0.01 and max(to_target) < 0.05, (np.mean(to_target), max(to_target))
