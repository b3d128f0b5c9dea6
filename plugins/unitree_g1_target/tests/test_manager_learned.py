"""The learned manager: features, weights-only checkpoints that carry their architecture and rate."""

from __future__ import annotations

import numpy as np
import pytest
from test_retarget_support import wrist_reference

from trajbooster_g1.managers.features import feature_dim, pose_features
from trajbooster_g1.managers.learned import (
    PACKAGED_CHECKPOINTS,
    LearnedManager,
    LearnedManagerConfig,
    packaged_checkpoint,
)
from trajbooster_g1.retarget.reference import yaw_quat
from trajbooster_g1.sim import VecSim
from trajbooster_g1.workers.base import CommandLimits


def _ref(k=100):
    pos = np.tile([[0.3, 0.15, 0.9], [0.3, -0.15, 0.9]], (k, 1, 1))
    q = np.repeat(yaw_quat(np.zeros(k))[:, None], 2, 1)
    return wrist_reference(pos, q)


def test_pose_features_are_heading_relative():
    pos = np.array([[[1.3, 0.15, 0.9], [1.3, -0.15, 0.9]]])
    quat = yaw_quat(np.array([[0.5, 0.5]]))
    a = pose_features(pos, quat, np.array([[1.0, 0.0, 0.7]]), np.array([0.5]))
    # the same scene turned by 0.5 rad about the pelvis gives the same features
    c, s = np.cos(0.5), np.sin(0.5)
    rel = pos[0, :, :2] - [1.0, 0.0]
    turned = np.c_[1.0 + c * rel[:, 0] - s * rel[:, 1], s * rel[:, 0] + c * rel[:, 1], pos[0, :, 2]][None]
    b = pose_features(turned, yaw_quat(np.array([[1.0, 1.0]])), np.array([[1.0, 0.0, 0.7]]), np.array([1.0]))
    np.testing.assert_allclose(a, b, atol=1e-12)
    assert a.shape == (1, 18)


def test_act_shapes_history_and_clipping():
    m = LearnedManager(LearnedManagerConfig(init="random"))
    obs = VecSim(2).observe()
    lim = CommandLimits(height=(0.3, 0.76))
    m.reset(2, [0, 1], [_ref(), _ref()], obs, lim)
    x = m.features(np.array([0, 5]), obs)
    assert x.shape == (2, feature_dim(4, 3)) == (2, m.in_dim)
    cmd = m.act(np.array([0, 5]), obs)
    assert cmd.shape == (2, 4) and np.all(cmd[:, :3] == 0) and np.all((cmd[:, 3] >= 0.3) & (cmd[:, 3] <= 0.76))
    np.testing.assert_array_equal(m.hist[:, -1], cmd)


def test_checkpoint_roundtrip_and_mismatch(tmp_path):
    a = LearnedManager(LearnedManagerConfig(init="random", seed=1))
    path = tmp_path / "m.safetensors"
    a.save(path)
    b = LearnedManager(LearnedManagerConfig(checkpoint=path))
    x = np.random.default_rng(0).normal(size=(3, a.in_dim))
    np.testing.assert_allclose(a.predict(x), b.predict(x), rtol=1e-6, atol=1e-6)
    with pytest.raises(ValueError, match="rate_hz"):
        LearnedManager(LearnedManagerConfig(checkpoint=path, rate_hz=25.0))
    with pytest.raises(ValueError, match="hidden"):
        LearnedManager(LearnedManagerConfig(checkpoint=path, hidden=(64,)))
    with pytest.raises(FileNotFoundError):
        LearnedManager(LearnedManagerConfig(checkpoint=tmp_path / "none.safetensors"))


def test_walk_gate_zeroes_velocities_where_its_logit_says_stand(tmp_path):
    import torch

    m = LearnedManager(LearnedManagerConfig(init="random", walk_gate=True, hidden=(8,)))
    with torch.no_grad():
        last = m.net.net[-1]
        last.weight.zero_()
        last.bias.copy_(torch.tensor([0.1, 0.2, 0.3, 0.0, 0.0]))
        last.weight[4, 0] = 1.0          # gate logit = first hidden unit: its sign decides walk / stand
    x = np.random.default_rng(1).normal(size=(64, m.in_dim))
    with torch.no_grad():
        walks = m.net(torch.from_numpy(x))[:, 4].numpy() >= 0
    assert 0 < walks.sum() < len(x)
    cmd = m.predict(x)
    np.testing.assert_allclose(cmd[walks, :3], [[0.3, 0.1, 0.3]] * int(walks.sum()))
    assert np.all(cmd[~walks, :3] == 0.0)
    np.testing.assert_allclose(cmd[:, 3], 0.55)                 # the height is not gated
    # the gate is part of the architecture a checkpoint carries; older files (no key) have none
    path = tmp_path / "g.safetensors"
    m.save(path)
    with pytest.raises(ValueError, match="walk_gate"):
        LearnedManager(LearnedManagerConfig(checkpoint=path, hidden=(8,)))
    np.testing.assert_allclose(LearnedManager(LearnedManagerConfig(checkpoint=path, hidden=(8,), walk_gate=True)
                                              ).predict(x), cmd, atol=1e-6)
    plain = LearnedManager(LearnedManagerConfig(init="random", hidden=(8,)))
    meta = {k: v for k, v in plain.metadata().items() if k != "walk_gate"}
    from safetensors.torch import save_file

    save_file({k: v.float().contiguous() for k, v in plain.net.state_dict().items()}, str(tmp_path / "old.safetensors"),
              metadata=meta)
    LearnedManager(LearnedManagerConfig(checkpoint=tmp_path / "old.safetensors", hidden=(8,)))


def test_packaged_checkpoints_by_name():
    """``checkpoint: walking`` loads the committed walking-trained manager, ``default`` (or None) the standing
    one; a name survives a JSON round trip, a path stays a path."""
    import json

    from safetensors import safe_open

    workers = {}
    for name in PACKAGED_CHECKPOINTS:
        cfg = LearnedManagerConfig.model_validate_json(LearnedManagerConfig(checkpoint=name).model_dump_json())
        assert cfg.checkpoint == name
        with safe_open(str(packaged_checkpoint(name)), "pt") as f:
            train = json.loads(f.metadata()["train_config"])
        workers[name] = train["worker"].get("walking", False)
        assert train["variant"] == "online_dagger" and train["aggregate_every"] == 10
    assert workers == {"default": False, "walking": True}
    x = np.random.default_rng(0).normal(size=(4, LearnedManager(LearnedManagerConfig(init="random")).in_dim))
    default = LearnedManager(LearnedManagerConfig()).predict(x)
    np.testing.assert_array_equal(LearnedManager(LearnedManagerConfig(checkpoint="default")).predict(x), default)
    assert not np.allclose(LearnedManager(LearnedManagerConfig(checkpoint="walking")).predict(x), default)
    assert not isinstance(LearnedManagerConfig(checkpoint="walking.safetensors").checkpoint, str)
    with pytest.raises(ValueError, match="packaged"):
        packaged_checkpoint("running")


@pytest.mark.parametrize(("cmd", "stands"), [((0.05, 0.01, -0.1), True), ((0.05, 0.01, 0.3), False),
                                             ((-0.12, 0.0, 0.0), False), ((0.0, 0.0, 0.0), True)])
def test_stand_deadband_zeroes_only_small_commands(cmd, stands):
    """With ``stand_deadband`` every manager's ``act`` (``ManagerBase``) sends a command whose three velocities
    are all inside it with zero velocities, keeping the height; one large component keeps the whole command.
    Without it (the default) the command passes unchanged."""
    import torch

    from trajbooster_g1.managers.learned import ACTION_CENTER, ACTION_SCALE

    want = np.array([*cmd, 0.6])
    obs = VecSim(2).observe()
    lim = CommandLimits(vx=(-0.3, 0.3), vy=(-0.15, 0.15), vyaw=(-0.4, 0.4), height=(0.3, 0.76))
    out = {}
    for deadband in (None, (0.1, 0.08, 0.2)):
        m = LearnedManager(LearnedManagerConfig(init="random", stand_deadband=deadband))
        last = m.net.net[-1]
        with torch.no_grad():   # a constant output: the command `want`
            last.weight.zero_()
            last.bias.copy_(torch.from_numpy((want - ACTION_CENTER) / ACTION_SCALE))
        m.reset(2, [0, 1], [_ref(), _ref()], obs, lim)
        out[deadband] = m.act(np.array([0, 3]), obs)
    np.testing.assert_allclose(out[None], np.tile(want, (2, 1)), atol=1e-12)
    expect = np.array([0.0, 0.0, 0.0, 0.6]) if stands else want
    np.testing.assert_allclose(out[(0.1, 0.08, 0.2)], np.tile(expect, (2, 1)), atol=1e-12)
    np.testing.assert_allclose(m.hist[:, -1], out[(0.1, 0.08, 0.2)])   # the history holds what was sent


def test_walking_manager_commands_follow_where_the_wrists_must_go():
    """The committed walking manager, through ``act`` (features from the observation and the reference), with
    wide limits: wrists to reach 0.8 m further ahead than a normal reach give a larger forward command, wrists
    0.6 m to the left a larger leftward one, and the same reference twice gives the same command."""
    obs = VecSim(3).observe()
    lim = CommandLimits(vx=(-1.0, 1.0), vy=(-1.0, 1.0), vyaw=(-2.0, 2.0), height=(0.3, 0.76))
    near = np.tile([[0.3, 0.15, 0.9], [0.3, -0.15, 0.9]], (100, 1, 1))
    q = np.repeat(yaw_quat(np.zeros(100))[:, None], 2, 1)
    refs = [wrist_reference(near, q), wrist_reference(near + [0.8, 0.0, 0.0], q),
            wrist_reference(near + [0.0, 0.6, 0.0], q)]
    m = LearnedManager(LearnedManagerConfig(checkpoint="walking"))
    m.reset(3, [0, 1, 2], refs, obs, lim)
    cmd = m.act(np.zeros(3, dtype=np.int64), obs)
    assert cmd[1, 0] > cmd[0, 0] + 0.08, cmd       # further ahead: faster forward (0.137 vs -0.002 m/s)
    assert cmd[2, 1] > cmd[0, 1] + 0.15, cmd       # to the left: leftward (0.246 vs -0.002 m/s)
    again = LearnedManager(LearnedManagerConfig(checkpoint="walking"))
    again.reset(3, [0, 1, 2], refs, obs, lim)
    np.testing.assert_array_equal(again.act(np.zeros(3, dtype=np.int64), obs), cmd)
