"""The bundled Agibot-World sample retargeted onto example-robot-data robots with ``urdf_arms``.

Per robot: the sample (13 episodes) -> ``agibot_to_target`` against the robot's reachable-workspace statistics
(``trajbooster urdf-arms-workspace``, shipped in ``trajbooster_urdf_arms/workspace/``) -> ``parallel_gripper`` ->
``urdf_arms`` IK. Reported per robot, over all frames of all episodes: position error (cm) and rotation error
(deg) of the hands, mean and 95th percentile; the fraction of valid frames (hand within ``max_pos_err`` 5 cm);
episodes with every frame valid; IK frames per second on this machine. Self-collision is checked (the default).
The episodes with every frame valid are then exported as a LeRobot v3 dataset (head camera at 64 px) and read
back with LeRobot's ``LeRobotDataset`` (``lerobot_export``: episodes and frames read, joint names as exported).
How the Baxter mapping was chosen: docs/experiments/urdf_arms.md.

    python benchmarks/urdf_arms.py            # writes benchmarks/results/urdf_arms.json
"""

from __future__ import annotations

import dataclasses
import time
from pathlib import Path

import numpy as np

from trajbooster.core.plugins import get_registry
from trajbooster.core.types import HANDS

OUT = Path(__file__).with_name("results") / "urdf_arms.json"
STATS = Path(__file__).resolve().parents[1] / "plugins" / "urdf_arms_target" / "trajbooster_urdf_arms" / "workspace"
GRIPPER_IN_FLANGE = [0.70710678, 0.0, 0.0, -0.70710678]  # z out of the gripper, fingers along y (both robots)
ROBOTS = {  # mapper settings per robot: height band the hands are clipped to (m), y scale
    "baxter": {"z_min": 0.85, "z_max": 1.4, "beta": 1.6},  # configs/agibot_to_baxter.yaml
    "panda_pair": {"z_min": 0.8, "z_max": 1.3, "beta": 0.8},
}


def run(robot: str, mapper: dict) -> dict:
    reg = get_registry()
    source = reg.create("source", reg.parse_config("source", {"type": "agibot"}))
    wm = reg.create("workspace_mapper", reg.parse_config("workspace_mapper", {
        "type": "agibot_to_target", "target_stats": str(STATS / f"{robot}.json"),
        "ee_axes_rotation": GRIPPER_IN_FLANGE, **mapper}))
    hands = reg.create("ee_mapper", reg.parse_config("ee_mapper", {"type": "parallel_gripper", "robot": robot}))
    model = reg.create("retarget", reg.parse_config("retarget", {"type": "urdf_arms", "robot": robot}))
    episodes = [source.load(e) for e in source.episode_ids()]
    wm.fit(episodes)
    pos, rot, valid, whole, frames, secs = [], [], [], 0, 0, 0.0
    exported = []
    for ep in episodes:
        m = wm.map(ep)
        t0 = time.perf_counter()
        out = model.retarget([m], [hands.map(m.closure)], [0])[0]
        secs += time.perf_counter() - t0
        pos.append(out.pos_err)
        rot.append(out.rot_err)
        valid.append(out.valid)
        whole += bool(out.ok)
        frames += out.num_frames
        if out.ok:
            exported.append(dataclasses.replace(out, cameras=ep.cameras))
    p, r, v = np.concatenate(pos) * 100, np.degrees(np.concatenate(rot)), np.concatenate(valid)
    res = {"episodes": len(episodes), "frames": frames, "episodes_all_valid": whole,
           "valid_fraction": float(v.mean()), "pos_err_mean_cm": float(p.mean()),
           "pos_err_p95_cm": float(np.percentile(p, 95)), "rot_err_mean_deg": float(r.mean()),
           "rot_err_p95_deg": float(np.percentile(r, 95)), "ik_frames_per_s": frames / secs}
    for h, name in enumerate(HANDS):
        res[f"{name}_pos_err_mean_cm"] = float(p[:, h].mean())
    res["mapper"] = mapper
    res["lerobot_export"] = export_and_read(exported, robot)
    return res


def export_and_read(episodes: list, robot: str) -> dict:
    """Write ``episodes`` as a LeRobot dataset in a temporary folder and read it back with LeRobot."""
    import os
    import tempfile

    os.environ.setdefault("HF_HUB_OFFLINE", "1")
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    from trajbooster.core.config import ExportConfig
    from trajbooster.core.exporter import write_lerobot_dataset

    cfg = ExportConfig(repo_id=f"trajbooster/agibot_to_{robot}", cameras={"head": "ego_view"}, image_size=(64, 64),
                       robot_type=robot)
    with tempfile.TemporaryDirectory(prefix="tb-urdf-arms-") as tmp:
        root = write_lerobot_dataset(episodes, Path(tmp) / robot, cfg)
        ds = LeRobotDataset(f"local/{robot}", root=root, video_backend="pyav")
        last = ds[len(ds) - 1]
        names = ds.meta.features["action"]["names"]
        return {"episodes": ds.meta.total_episodes, "frames": len(ds), "expected_frames": sum(e.num_frames for e in episodes),
                "action_names_as_exported": list(names) == list(episodes[0].action_layout.names),
                "image_shape": list(last["observation.images.ego_view"].shape)}


if __name__ == "__main__":
    import sys

    sys.path.insert(0, str(Path(__file__).parent))
    from _results import write_json

    results = {robot: run(robot, mapper) for robot, mapper in ROBOTS.items()}
    cols = ("valid_fraction", "episodes_all_valid", "pos_err_mean_cm", "pos_err_p95_cm", "rot_err_mean_deg",
            "rot_err_p95_deg", "ik_frames_per_s")
    print(f"{'robot':12s} " + " ".join(f"{c:>18s}" for c in cols))
    for robot, res in results.items():
        print(f"{robot:12s} " + " ".join(f"{res[c]:18.4g}" for c in cols))
    for robot, res in results.items():
        print(f"{robot}: LeRobot read back {res['lerobot_export']}")
    write_json(results, OUT)
