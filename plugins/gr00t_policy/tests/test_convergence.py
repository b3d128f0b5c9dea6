"""Training converges: held-out action MSE well below the predict-the-mean baseline."""

from __future__ import annotations

from conftest import make_policy


def test_heldout_mse_beats_mean_baseline(triplet_dataset, tmp_path):
    pol = make_policy(ppt={"steps": 200, "batch_size": 16, "lr": 2e-3, "log_every": 50, "cache": True, "episodes": list(range(6))},
                      eval_stride=2)
    rep = pol.train(triplet_dataset, stage="ppt", output_dir=tmp_path / "ppt")
    rows = [float(r.split(",")[1]) for r in (tmp_path / "ppt" / "loss.csv").read_text().splitlines()[1:]]
    assert rows[-1] < 0.6 * rows[0], rows  # the flow-matching loss falls
    m = pol.evaluate(triplet_dataset, [6, 7])
    assert m["mse"] < 0.7 * m["mean_baseline_mse"], (m, rep)
