"""Camera intrinsics and extrinsics of one episode (``parameters/<task>/<episode>/parameters/camera/``).

AgiBot-World ships, per episode and camera, ``<camera>_intrinsic_params.json`` (``{"intrinsic": {"fx", "fy",
"ppx", "ppy", optional "width", "height", "k1", "k2", "p1", "p2", "k3"}}``; ``cx``/``cy`` are accepted for
``ppx``/``ppy``) and ``<camera>_extrinsic_params_aligned.json`` (one ``{"extrinsic": {"rotation_matrix",
"translation_vector"}}`` or a list of them, one per frame: the camera pose in the robot base frame).
Some releases put the folder one level higher (``parameters/<task>/<episode>/camera/``); both are read.

The files are optional: a missing folder gives no parameters, a malformed file a warning (the episode's
trajectories do not depend on them).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from trajbooster_agibot.storage import DatasetFiles, FileRef, read_bytes

INTRINSIC_SUFFIX = "_intrinsic_params.json"
EXTRINSIC_SUFFIX = "_extrinsic_params_aligned.json"
MAX_JSON_BYTES = 64 * 2**20
"""Largest parameter file read, bytes (per-frame extrinsics of a long episode are a few MB)."""


CAMERA_DIRS = (("parameters", "camera"), ("camera",))
"""Where below ``parameters/<task>/<episode>/`` the camera files may be, in order of preference."""


def camera_dirs(root: Path, task: str, episode: str) -> list[Path]:
    """The folders on disk that may hold an episode's camera parameter files, in order of preference."""
    return [root.joinpath("parameters", task, episode, *d) for d in CAMERA_DIRS]


def _load(path: FileRef) -> Any:
    return json.loads(read_bytes(path, MAX_JSON_BYTES).decode("utf-8"))


def _intrinsic(data: Any) -> dict[str, np.ndarray]:
    d = data["intrinsic"]
    cx, cy = d.get("ppx", d.get("cx")), d.get("ppy", d.get("cy"))
    k = np.array([[d["fx"], 0.0, cx], [0.0, d["fy"], cy], [0.0, 0.0, 1.0]], dtype=np.float64)
    dist = np.array([d.get(n, 0.0) for n in ("k1", "k2", "p1", "p2", "k3")], dtype=np.float64)
    if not np.isfinite(k).all() or k[0, 0] <= 0 or k[1, 1] <= 0:
        raise ValueError("focal lengths must be positive and every value finite")
    out = {"K": k, "distortion": dist}
    if "width" in d and "height" in d:
        out["size_hw"] = np.array([d["height"], d["width"]], dtype=np.int64)
    return out


def _extrinsic(data: Any) -> dict[str, np.ndarray]:
    entries = data if isinstance(data, list) else [data]
    rot = np.array([e.get("extrinsic", e)["rotation_matrix"] for e in entries], dtype=np.float64)
    trans = np.array([e.get("extrinsic", e)["translation_vector"] for e in entries], dtype=np.float64)
    if rot.shape[1:] != (3, 3) or trans.reshape(len(entries), -1).shape[1] != 3:
        raise ValueError(f"rotation_matrix must be 3x3 and translation_vector 3 long, got {list(rot.shape[1:])} "
                         f"and {list(trans.shape[1:])}")
    if not (np.isfinite(rot).all() and np.isfinite(trans).all()):
        raise ValueError("non-finite values")
    return {"rotation": rot, "translation": trans.reshape(len(entries), 3)}


def read_camera_parameters(files: DatasetFiles, task: str,
                           episode: str) -> tuple[dict[str, dict[str, Any]], list[str]]:
    """Parameters by camera file stem (e.g. ``"head"``), and warnings about files that could not be used.

    Each camera's entry may hold ``K`` ``(3, 3)``, ``distortion`` ``(5,)`` (k1 k2 p1 p2 k3), ``size_hw``,
    ``extrinsic`` ``{"rotation": (F, 3, 3), "translation": (F, 3)}`` (m) and ``files``.
    """
    found: dict[str, FileRef] = {}
    for d in CAMERA_DIRS:
        found = files.files("parameters", task, episode, *d, suffix=".json")
        if found:
            break
    out: dict[str, dict[str, Any]] = {}
    warnings = []
    for name, path in found.items():
        for suffix, parse, key in ((INTRINSIC_SUFFIX, _intrinsic, None), (EXTRINSIC_SUFFIX, _extrinsic, "extrinsic")):
            if not name.endswith(suffix):
                continue
            cam = name[: -len(suffix)]
            try:
                values = parse(_load(path))
            except (OSError, ValueError, KeyError, TypeError, IndexError) as exc:
                warnings.append(f"{path}: camera parameters not usable ({type(exc).__name__}: {exc})")
                continue
            entry = out.setdefault(cam, {"files": []})
            entry["files"].append(str(path))
            if key is None:
                entry.update(values)
            else:
                entry[key] = values
    return out, warnings
