"""Issue 23, point 7: training uses its seed (init, batch sampling, augmentation, flow noise): the same seed
gives bitwise identical weights, another seed different ones."""

from __future__ import annotations

import hashlib

from conftest import make_policy


def _weights_digest(triplet_dataset, out, **cfg) -> str:
    pol = make_policy(ppt={"steps": 3, "batch_size": 4, "log_every": 3}, **cfg)
    pol.train(triplet_dataset, stage="ppt", output_dir=out)
    return hashlib.sha256((out / "checkpoint" / "model.safetensors").read_bytes()).hexdigest()


def test_same_seed_same_weights_other_seed_other_weights(triplet_dataset, tmp_path):
    a = _weights_digest(triplet_dataset, tmp_path / "a", seed=5)
    b = _weights_digest(triplet_dataset, tmp_path / "b", seed=5)
    c = _weights_digest(triplet_dataset, tmp_path / "c", seed=6)
    assert a == b
    assert a != c
