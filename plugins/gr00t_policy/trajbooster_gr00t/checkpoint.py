"""Checkpoint folders: ``model.safetensors`` (weights) and ``policy.json`` (config, data spec, versions).

Nothing is unpickled: weights load with safetensors, everything else is JSON. Resumable training state
(optimiser, scheduler, RNG) is a separate ``train_state.pt`` read with ``torch.load(weights_only=True)``.
"""

from __future__ import annotations

import json
import os
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path
from typing import Any

import torch
from safetensors.torch import load_file, save_file

from trajbooster.core.errors import CheckpointError

FORMAT = "trajbooster-gr00t/1"
WEIGHTS, META, TRAIN_STATE = "model.safetensors", "policy.json", "train_state.pt"


def _version() -> str:
    try:
        return version("trajbooster-gr00t")
    except PackageNotFoundError:
        return "unknown"


def write(path: Path, model: torch.nn.Module, meta: dict[str, Any]) -> None:
    """Write weights and metadata to folder ``path`` (files replaced atomically)."""
    path = Path(path)
    path.mkdir(parents=True, exist_ok=True)
    state = {k: v.detach().contiguous().cpu() for k, v in model.state_dict().items()}
    tmp = path / (WEIGHTS + ".tmp")
    save_file(state, str(tmp), metadata={"format": FORMAT})
    os.replace(tmp, path / WEIGHTS)
    body = {"format": FORMAT, "trajbooster_gr00t": _version(), "torch": torch.__version__, **meta}
    tmp = path / (META + ".tmp")
    tmp.write_text(json.dumps(body, indent=2))
    os.replace(tmp, path / META)


def read_meta(path: Path) -> dict[str, Any]:
    """The ``policy.json`` of a checkpoint folder.

    Raises:
        FileNotFoundError: naming the missing file.
        ValueError: the file is not a checkpoint of this plugin.
    """
    meta_path = Path(path) / META
    if not meta_path.is_file():
        raise FileNotFoundError(f"{meta_path} not found: {path} is not a gr00t_flow checkpoint folder")
    try:
        meta = json.loads(meta_path.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise CheckpointError(f"{meta_path}: not readable JSON ({exc})") from None
    if not isinstance(meta, dict) or meta.get("format") != FORMAT:
        got = meta.get("format") if isinstance(meta, dict) else type(meta).__name__
        raise CheckpointError(f"{meta_path}: format {got!r}, expected {FORMAT!r}")
    return meta


def read_weights(path: Path) -> dict[str, torch.Tensor]:
    """The weights of a checkpoint folder."""
    wpath = Path(path) / WEIGHTS
    if not wpath.is_file():
        raise FileNotFoundError(f"{wpath} not found")
    try:  # an untrusted file: whatever the parser raises means it is not a readable checkpoint
        return load_file(str(wpath))
    except Exception as exc:
        raise CheckpointError(f"{wpath}: not a readable safetensors file ({exc})") from None


def load_into(model: torch.nn.Module, path: Path) -> None:
    """Load a checkpoint's weights into ``model``; every key must match in name and shape.

    Raises:
        ValueError: listing missing, unexpected or mis-shaped tensors (different preset or backbone).
    """
    weights = read_weights(path)
    own = model.state_dict()
    missing = sorted(set(own) - set(weights))
    extra = sorted(set(weights) - set(own))
    shapes = sorted(k for k in set(own) & set(weights) if own[k].shape != weights[k].shape)
    if missing or extra or shapes:
        raise CheckpointError(
            f"checkpoint {path} does not fit this model (other preset, backbone or cameras?): "
            f"missing {missing[:5]}{'...' if len(missing) > 5 else ''}, unexpected {extra[:5]}, "
            f"shape mismatch {shapes[:5]}")
    model.load_state_dict(weights)


def write_train_state(path: Path, state: dict[str, Any]) -> None:
    """Optimiser/scheduler/RNG state for resuming (tensors, numbers, lists and dicts only)."""
    tmp = Path(path) / (TRAIN_STATE + ".tmp")
    torch.save(state, tmp)
    os.replace(tmp, Path(path) / TRAIN_STATE)


def read_train_state(path: Path) -> dict[str, Any]:
    """Inverse of :func:`write_train_state`, without unpickling arbitrary objects."""
    file = Path(path) / TRAIN_STATE
    try:  # weights_only: a pickle that is not plain tensors and containers is refused, never run
        return torch.load(file, weights_only=True, map_location="cpu")
    except FileNotFoundError:
        raise
    except Exception as exc:
        raise CheckpointError(f"{file}: training state not readable, corrupt or truncated ({exc}); "
                              "delete it to train from the last weights without resuming") from None
