"""A tiny LeRobot v3 dataset of synthetic target episodes, and observation batches read back from it.

The dataset is written with the core exporter (the same code path as a real run), so a policy backend
that trains on it trains on exactly what the pipeline produces.
"""

from __future__ import annotations

import atexit
import shutil
import tempfile
from pathlib import Path
from typing import Any

import numpy as np

from trajbooster.core.config import ExportConfig
from trajbooster.testing.fixtures import synthetic_target_episode

TINY_EPISODES = 4
TINY_FRAMES = 40
TINY_IMAGE = (32, 32)
_cache: dict[str, Path] = {}
_obs_cache: dict[str, dict[str, Any]] = {}


def tiny_export_config(**overrides: Any) -> ExportConfig:
    """The export settings of the tiny dataset: the ``head`` camera as ``ego_view`` at 32 x 32 pixels."""
    fields: dict[str, Any] = {"repo_id": "trajbooster/contract_tiny", "cameras": {"head": "ego_view"},
                              "image_size": TINY_IMAGE, "robot_type": "contract_toy"}
    fields.update(overrides)
    return ExportConfig(**fields)


def write_tiny_lerobot_dataset(root: Path, num_episodes: int = TINY_EPISODES, num_frames: int = TINY_FRAMES,
                               export_config: ExportConfig | None = None) -> Path:
    """Export ``num_episodes`` synthetic target episodes (seeds 0, 1, ...) as a LeRobot v3 dataset.

    Args:
        root: Dataset folder; must not exist yet.
        num_episodes: Episodes to write.
        num_frames: Frames per episode (30 fps).
        export_config: Defaults to :func:`tiny_export_config`.

    Returns:
        The dataset folder.
    """
    from trajbooster.core.exporter import write_lerobot_dataset

    episodes = (synthetic_target_episode(seed, num_frames=num_frames, image_hw=TINY_IMAGE)
                for seed in range(num_episodes))
    return Path(write_lerobot_dataset(episodes, Path(root), export_config or tiny_export_config()))


def kit_dataset() -> Path:
    """The process-wide tiny dataset the policy checks train on (written once, removed at exit)."""
    if "root" not in _cache:
        tmp = Path(tempfile.mkdtemp(prefix="trajbooster-kit-"))
        atexit.register(shutil.rmtree, tmp, True)
        _cache["root"] = write_tiny_lerobot_dataset(tmp / "tiny")
    return _cache["root"]


def open_dataset(root: Path):
    """Open a local LeRobot v3 dataset offline with the PyAV video backend."""
    import json

    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    info = json.loads((Path(root) / "meta" / "info.json").read_text())
    repo_id = info.get("repo_id") or "local/" + Path(root).name
    return LeRobotDataset(repo_id, root=root, video_backend="pyav")


def dataset_features(root: Path) -> dict[str, Any]:
    """The ``features`` mapping of ``meta/info.json``."""
    import json

    return json.loads((Path(root) / "meta" / "info.json").read_text())["features"]


def action_dim(root: Path) -> int:
    """Width ``A`` of the dataset's ``action`` feature."""
    return int(dataset_features(root)["action"]["shape"][0])


def _to_hwc_uint8(img: Any) -> np.ndarray:
    arr = np.asarray(img.numpy() if hasattr(img, "numpy") else img)
    if arr.ndim == 3 and arr.shape[0] == 3 and arr.shape[-1] != 3:
        arr = np.transpose(arr, (1, 2, 0))
    if arr.dtype != np.uint8:
        arr = np.clip(np.round(arr.astype(np.float64) * 255.0), 0, 255).astype(np.uint8)
    return arr


def observation_batch(root: Path, size: int = 2) -> dict[str, Any]:
    """A batch of observations in LeRobot keys, from frames spread over the dataset.

    Returns:
        ``{"observation.state": (B, S) float32, "observation.images.<cam>": (B, H, W, 3) uint8,
        "task": list of B strings}`` with ``B = size`` (fresh copies; the frames are read once per process).
    """
    key = f"obs:{Path(root).resolve()}:{size}"
    if key not in _obs_cache:
        _obs_cache[key] = _read_observations(Path(root), size)
    return {k: (v.copy() if isinstance(v, np.ndarray) else list(v)) for k, v in _obs_cache[key].items()}


def _read_observations(root: Path, size: int) -> dict[str, Any]:
    import warnings

    ds = open_dataset(root)
    idx = np.linspace(0, len(ds) - 1, size).round().astype(int)
    with warnings.catch_warnings():  # torchvision's deprecation notice for its PyAV video reader
        warnings.simplefilter("ignore", UserWarning)
        items = [ds[int(i)] for i in idx]
    obs: dict[str, Any] = {}
    for key, feat in ds.meta.features.items():
        if key == "observation.state":
            obs[key] = np.stack([np.asarray(it[key], dtype=np.float32) for it in items])
        elif key.startswith("observation.images.") and feat["dtype"] in ("image", "video"):
            obs[key] = np.stack([_to_hwc_uint8(it[key]) for it in items])
    obs["task"] = [str(it["task"]) for it in items]
    return obs
