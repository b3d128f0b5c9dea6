"""``scene_key``: the scene read off an episode's first frame, fed to the head beside the state."""

from __future__ import annotations

import numpy as np
import pyarrow.parquet as pq
import pytest
import torch
from conftest import make_policy

from trajbooster.core.errors import EpisodeError
from trajbooster_gr00t.synthetic import SCENE_NAMES, synthetic_triplets, write_dataset

SCENE = "observation.scene"
EPISODES, TRAIN = 20, list(range(16))
HELD_OUT = list(range(16, 20))


@pytest.fixture(scope="module")
def scene_dataset(tmp_path_factory):
    """Short triplet episodes with the bar's start position as the scene (``observation.scene``)."""
    root = tmp_path_factory.mktemp("scene") / "triplets"
    return write_dataset(synthetic_triplets(EPISODES, seed=3, num_frames=20, scene=True), root,
                         extras={"scene": list(SCENE_NAMES)})


@pytest.fixture(scope="module")
def scene_run(scene_dataset, tmp_path_factory):
    out = tmp_path_factory.mktemp("scene_run")
    pol = make_policy(scene_key=SCENE, scene_batch=8, clock_s=1.0,
                      post_train={"steps": 150, "batch_size": 8, "log_every": 20, "lr": 3e-3,
                                  "episodes": TRAIN})
    report = pol.train(scene_dataset, stage="post_train", output_dir=out)
    return pol, report


def first_frame_scene(root) -> dict[int, np.ndarray]:
    """Episode -> its frame-0 scene, read straight from the parquet files."""
    out = {}
    for f in sorted((root / "data").rglob("*.parquet")):
        t = pq.read_table(f, columns=["episode_index", "frame_index", SCENE]).to_pydict()
        for e, fr, s in zip(t["episode_index"], t["frame_index"], t[SCENE], strict=True):
            if fr == 0:
                out[int(e)] = np.asarray(s, float)
    return out


def test_exported_scene_is_each_episode_s_bar_start(scene_dataset):
    """The exporter repeats a (D,) extra over the episode; the value is where the first frame's bar is."""
    eps = synthetic_triplets(EPISODES, seed=3, num_frames=20, scene=True)
    scenes = first_frame_scene(scene_dataset)
    for i, ep in enumerate(eps):
        frame0 = np.asarray(ep.cameras["head"].frames[0])
        bright = np.flatnonzero(frame0[0].min(axis=-1) == 255)          # the bar's columns, from the image
        x = (bright.mean() + 0.5) / frame0.shape[1]
        assert scenes[i][0] == pytest.approx(x, abs=1.0 / frame0.shape[1])
        assert scenes[i][1] == pytest.approx(scenes[i][0] ** 2, rel=1e-5)


def test_read_out_learns_the_scene_from_held_out_first_frames(scene_run, scene_dataset):
    """After 150 steps the read-out's error on held-out first frames is well below predicting the training mean
    (computed here from the parquet files)."""
    pol, report = scene_run
    scenes = first_frame_scene(scene_dataset)
    mean = np.mean([scenes[e] for e in TRAIN], axis=0)
    baseline = np.mean([np.abs(scenes[e] - mean) for e in HELD_OUT], axis=0)
    m = pol.evaluate(scene_dataset, HELD_OUT)
    err = np.array([m[f"scene_mae/{n}"] for n in SCENE_NAMES])
    assert np.isfinite(report.metrics["scene_loss"])
    assert (err < 0.5 * baseline).all(), (err, baseline)


def test_scene_fills_the_slots_after_the_state(scene_run, scene_dataset):
    """Normalised with the dataset's min and max (from the parquet files) into slots S .. S + D; the rest kept."""
    pol, _ = scene_run
    values = np.stack([np.asarray(s, float) for f in sorted((scene_dataset / "data").rglob("*.parquet"))
                       for s in pq.read_table(f, columns=[SCENE]).to_pydict()[SCENE]])
    lo, hi = values.min(0), values.max(0)
    raw = torch.tensor([[0.3, 0.09], [0.7, 0.49]])
    state_n = torch.full((2, 64), 0.25)
    out = pol.add_scene(state_n, pol.norm_scene(raw)).numpy()
    s = pol.spec.state.dim
    np.testing.assert_allclose(out[:, s:s + 2], np.clip(2 * (raw.numpy() - lo) / (hi - lo) - 1, -1, 1), atol=1e-5)
    np.testing.assert_array_equal(np.delete(out, [s, s + 1], axis=1), 0.25)


def _obs(images: np.ndarray, frame: int) -> dict:
    n = len(images)
    return {"observation.state": np.zeros((n, 6), np.float32), "observation.images.ego_view": images,
            "task": ["pick up the cube"] * n, "frame_index": np.full(n, frame)}


def test_predict_reads_the_scene_at_frame_zero_and_keeps_it(scene_run, tmp_path):
    """The estimate from each row's frame 0 is used at its later queries (whatever the image shows then), as if the
    caller gave it; a row whose first query is later raises; a checkpoint keeps the read-out."""
    pol, _ = scene_run
    rng = np.random.default_rng(1)
    first, later = (rng.integers(0, 255, (2, 32, 48, 3), dtype=np.uint8) for _ in range(2))
    a0 = pol.predict(_obs(first, 0), seed=4)
    a5 = pol.predict(_obs(later, 5), seed=4)
    with torch.no_grad():
        est = pol.model.read_scene(pol.images_from_observation(_obs(first, 0), 2), ["pick up the cube"] * 2)
    lo, hi = pol.spec.scene.min, pol.spec.scene.max
    given = (est.clamp(-1, 1).numpy() + 1) / 2 * (hi - lo) + lo                       # un-normalised by hand
    told = pol.predict({**_obs(later, 5), SCENE: given.astype(np.float32)}, seed=4)
    np.testing.assert_allclose(a5, told, atol=1e-5)
    other = pol.predict({**_obs(later, 5), SCENE: (given[::-1]).astype(np.float32)}, seed=4)
    assert np.abs(other - a5).max() > 1e-4                                   # another scene, another action
    assert np.abs(a0 - a5).max() > 1e-4                                                # so does the clock

    pol.save(tmp_path / "ck")
    fresh = make_policy()
    fresh.load(tmp_path / "ck")
    np.testing.assert_allclose(fresh.predict(_obs(first, 0), seed=4), a0, atol=1e-5)
    assert fresh.spec.scene_names == SCENE_NAMES
    late = make_policy()
    late.load(tmp_path / "ck")
    with pytest.raises(ValueError, match="frame_index 0"):
        late.predict(_obs(later, 5))


def test_ppt_without_scene_labels_then_post_train_with_them(triplet_dataset, scene_dataset, tmp_path, caplog):
    """Retargeted triplets carry no scene: PPT trains without the read-out, post-training adds it."""
    pol = make_policy(scene_key=SCENE)
    with caplog.at_level("WARNING"):
        ppt = pol.train(triplet_dataset, stage="ppt", output_dir=tmp_path / "ppt")
    assert "without the scene read-out" in caplog.text and pol.model.scene_head is None
    post = pol.train(scene_dataset, stage="post_train", output_dir=tmp_path / "post", init_from=ppt.checkpoint)
    assert post.steps == 3 and pol.model.scene_head is not None and pol.spec.scene_names == SCENE_NAMES
    with pytest.raises(EpisodeError, match="observation.scene"):
        make_policy(scene_key=SCENE).train(triplet_dataset, stage="post_train", output_dir=tmp_path / "bad")
