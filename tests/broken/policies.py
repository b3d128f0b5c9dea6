"""A linear least-squares action-chunk policy that trains on a LeRobot dataset's parquet files, and
broken variants of it."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Literal

import numpy as np

from trajbooster.core.config import ComponentConfig
from trajbooster.core.interfaces import PolicyBackend
from trajbooster.core.types import TrainReport

from . import Broken


class LinearChunkConfig(ComponentConfig):
    type: Literal["linear_chunk"] = "linear_chunk"
    horizon: int = 4
    ridge: float = 1e-3
    noise_std: float = 0.05


def read_frames(root: Path) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(N, S)`` states, ``(N, A)`` actions and ``(N,)`` episode indices from ``data/*/*.parquet``."""
    import pyarrow.parquet as pq

    files = sorted(Path(root).glob("data/*/*.parquet"))
    if not files:
        raise FileNotFoundError(f"{root}: no data/*/*.parquet files (not a LeRobot v3 dataset?)")
    table = pq.read_table(files[0]) if len(files) == 1 else __import__("pyarrow").concat_tables(
        [pq.read_table(f) for f in files])
    state = np.array(table.column("observation.state").to_pylist(), dtype=np.float64)
    action = np.array(table.column("action").to_pylist(), dtype=np.float64)
    return state, action, np.asarray(table.column("episode_index").to_pylist())


def chunks(action: np.ndarray, episode: np.ndarray, horizon: int) -> np.ndarray:
    """``(N, horizon * A)``: the next ``horizon`` actions of each frame within its episode (last one repeated)."""
    out = np.empty((len(action), horizon, action.shape[1]))
    for e in np.unique(episode):
        idx = np.flatnonzero(episode == e)
        for k in range(horizon):
            out[idx, k] = action[idx[np.minimum(np.arange(len(idx)) + k, len(idx) - 1)]]
    return out.reshape(len(action), -1)


class LinearChunk(PolicyBackend):
    """Predicts the next ``horizon`` actions as a ridge-regressed affine function of the state; images and
    language are not used. Sampling adds seeded Gaussian noise scaled by the training residual."""

    capabilities = frozenset({"trainable"})

    def __init__(self, config):
        super().__init__(config)
        self.weights: np.ndarray | None = None  # (S + 1, horizon * A)
        self.residual = 0.0

    @property
    def action_horizon(self):
        return self.config.horizon

    def train(self, dataset_root, *, stage, output_dir, init_from=None):
        state, action, episode = read_frames(Path(dataset_root))
        x = np.concatenate([state, np.ones((len(state), 1))], axis=1)
        y = chunks(action, episode, self.config.horizon)
        self.weights = np.linalg.solve(x.T @ x + self.config.ridge * np.eye(x.shape[1]), x.T @ y)
        loss = float(np.mean((x @ self.weights - y) ** 2))
        self.residual = float(np.sqrt(loss))
        ckpt = Path(output_dir) / "checkpoint"
        self.save(ckpt)
        return TrainReport(checkpoint=str(ckpt), steps=1, final_loss=loss, metrics={"stage_" + stage: 1.0})

    def _rng(self, seed):
        return np.random.default_rng(seed)

    def predict(self, observation, seed=None):
        if self.weights is None:
            raise RuntimeError("LinearChunk.predict called before train() or load()")
        state = np.asarray(observation["observation.state"], dtype=np.float64)
        mean = np.concatenate([state, np.ones((len(state), 1))], axis=1) @ self.weights
        noise = self._rng(seed).normal(0.0, self.config.noise_std * self.residual, mean.shape)
        return (mean + noise).reshape(len(state), self.config.horizon, -1).astype(np.float32)

    def save(self, path):
        path = Path(path)
        path.mkdir(parents=True, exist_ok=True)
        np.save(path / "weights.npy", self.weights)
        (path / "meta.json").write_text(json.dumps({"residual": self.residual}))

    def load(self, path):
        path = Path(path)
        if not (path / "weights.npy").is_file():
            raise FileNotFoundError(f"{path}: no LinearChunk checkpoint (weights.npy) there")
        self.weights = np.load(path / "weights.npy", allow_pickle=False)
        self.residual = float(json.loads((path / "meta.json").read_text())["residual"])


class ReportsMissingCheckpoint(LinearChunk):
    def train(self, dataset_root, *, stage, output_dir, init_from=None):
        report = super().train(dataset_root, stage=stage, output_dir=output_dir, init_from=init_from)
        return TrainReport(str(Path(output_dir) / "final"), report.steps, report.final_loss)


class NanLoss(LinearChunk):
    def train(self, dataset_root, *, stage, output_dir, init_from=None):
        report = super().train(dataset_root, stage=stage, output_dir=output_dir, init_from=init_from)
        return TrainReport(report.checkpoint, report.steps, float("nan"))


class Float64Actions(LinearChunk):
    def predict(self, observation, seed=None):
        return super().predict(observation, seed).astype(np.float64)


class HorizonMismatch(LinearChunk):
    @property
    def action_horizon(self):
        return self.config.horizon + 1


class SeedIgnored(LinearChunk):
    def _rng(self, seed):
        return np.random.default_rng()


class LossySave(LinearChunk):
    def save(self, path):
        super().save(path)
        np.save(Path(path) / "weights.npy", self.weights.astype(np.float16))


class SilentLoad(LinearChunk):
    def load(self, path):
        if Path(path).is_dir():
            super().load(path)


class VagueLoadError(LinearChunk):
    def load(self, path):
        if not Path(path).is_dir():
            raise RuntimeError("checkpoint missing")
        super().load(path)


class RefusesWhatItTrainsOn(LinearChunk):
    @classmethod
    def check_layouts(cls, config, state, action):
        return [f"action has {action.dim} dimensions; at most 1"]


class LayoutProblemNotAList(LinearChunk):
    @classmethod
    def check_layouts(cls, config, state, action):
        return "fine"


def _cfg() -> LinearChunkConfig:
    return LinearChunkConfig()


def REFERENCE() -> LinearChunk:
    return LinearChunk(_cfg())


BROKEN = [
    Broken("check_policy_train", "reported checkpoint does not exist", lambda: ReportsMissingCheckpoint(_cfg())),
    Broken("check_policy_train", "NaN final loss", lambda: NanLoss(_cfg())),
    Broken("check_policy_predict_shape", "float64 actions", lambda: Float64Actions(_cfg())),
    Broken("check_policy_predict_shape", "horizon differs from action_horizon", lambda: HorizonMismatch(_cfg())),
    Broken("check_policy_predict_deterministic", "seed ignored", lambda: SeedIgnored(_cfg())),
    Broken("check_policy_save_load_round_trip", "weights saved as float16", lambda: LossySave(_cfg())),
    Broken("check_policy_load_missing", "missing folder ignored", lambda: SilentLoad(_cfg())),
    Broken("check_policy_load_missing", "error without the folder", lambda: VagueLoadError(_cfg())),
    Broken("check_policy_layouts", "refuses the widths it trains on", lambda: RefusesWhatItTrainsOn(_cfg())),
    Broken("check_policy_layouts", "returns a string, not a list", lambda: LayoutProblemNotAList(_cfg())),
]
