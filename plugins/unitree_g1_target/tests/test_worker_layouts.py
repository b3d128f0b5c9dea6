"""policy_file layouts: presets, ONNX metadata, balance / walk switch, recurrent memory, inference threads."""

import dataclasses

import numpy as np
import onnx
import pytest
import torch

from trajbooster_g1.robot import names
from trajbooster_g1.sim.observation import Observation
from trajbooster_g1.workers.layout import preset, preset_names, register_layout
from trajbooster_g1.workers.policy_file import PolicyFileWorker, PolicyFileWorkerConfig

J = names.ALL_JOINTS


def _obs(n, k, seed=0):
    """Distinct observations per env and step (env i, step k)."""
    rng = np.random.default_rng([seed, k])
    q = np.tile(names.default_pose(J), (n, 1)) + rng.normal(0, 0.05, (n, len(J)))
    qd = rng.normal(0, 0.5, (n, len(J)))
    g = rng.normal([0, 0, -1], 0.05, (n, 3))
    z3 = np.zeros((n, 3))
    return Observation(
        time=np.full(n, 0.02 * k), base_pos=z3, base_quat=np.tile([1.0, 0, 0, 0], (n, 1)), base_lin_vel=z3,
        base_ang_vel=rng.normal(0, 0.3, (n, 3)), gyro=rng.normal(0, 0.3, (n, 3)),
        projected_gravity=g / np.linalg.norm(g, axis=1, keepdims=True), joint_names=J, joint_pos=q, joint_vel=qd,
        ee_pos=np.zeros((n, 2, 3)), ee_quat=np.zeros((n, 2, 4)), foot_pos=np.zeros((n, 2, 3)),
        foot_contact=np.ones((n, 2), bool), foot_force=np.zeros((n, 2)), torso_contact=np.zeros(n, bool),
        com_pos=z3, com_vel=z3)


def _onnx(net, path, inp, metadata=None):
    torch.onnx.export(net, (torch.zeros(1, inp),), str(path), input_names=["input"], output_names=["output"],
                      dynamic_axes={"input": {0: "batch"}, "output": {0: "batch"}}, dynamo=False)
    if metadata:
        m = onnx.load(str(path))
        for k, v in metadata.items():
            m.metadata_props.append(onnx.StringStringEntryProto(key=k, value=v))
        onnx.save(m, str(path))
    return path


def _mlp(inp, out, seed=0):
    torch.manual_seed(seed)
    return torch.nn.Sequential(torch.nn.Linear(inp, 32), torch.nn.Tanh(), torch.nn.Linear(32, out)).eval()


def test_presets_have_the_published_sizes():
    assert {"homie", "unitree_rl_gym_g1", "gr00t_wbc"} <= set(preset_names())
    homie, gym, wbc = preset("homie"), preset("unitree_rl_gym_g1"), preset("gr00t_wbc")
    assert (homie.frame_dim, homie.input_dim, len(homie.action_joints)) == (76, 456, 12)
    assert (gym.input_dim, len(gym.action_joints)) == (47, 12)
    assert (wbc.frame_dim, wbc.input_dim, len(wbc.action_joints), wbc.switch_norm) == (86, 516, 15, 0.05)
    assert set(homie.held_joints) == {"waist_roll_joint", "waist_pitch_joint"}


def test_unitree_rl_gym_frame_matches_its_definition(tmp_path):
    """47 values: ang vel * 0.25, gravity, cmd * (2, 2, 0.25), 12 q - q0, 12 qd * 0.05, 12 actions, sin / cos."""
    w = PolicyFileWorker(PolicyFileWorkerConfig(path=_onnx(_mlp(47, 12), tmp_path / "g.onnx", 47),
                                                layout="unitree_rl_gym_g1"))
    w.reset(2)
    cmd = np.array([[0.3, -0.2, 0.4, names.NOMINAL_PELVIS_HEIGHT]] * 2)
    w.act(_obs(2, 0), cmd, 0.02)
    last = w.buffer.last_action[1].astype(float)
    obs = _obs(2, 7)
    x = w.observation(obs, cmd)[1]
    legs = [J.index(n) for n in names.LEG_JOINTS]
    t = obs.time[1] - 0.0   # the env was reset at t = 0
    want = np.concatenate([obs.gyro[1] * 0.25, obs.projected_gravity[1], [0.6, -0.4, 0.1],
                           obs.joint_pos[1, legs] - names.default_pose(names.LEG_JOINTS), obs.joint_vel[1, legs] * 0.05,
                           last, [np.sin(2 * np.pi * t / 0.8), np.cos(2 * np.pi * t / 0.8)]])
    assert np.allclose(x, want, atol=1e-6)
    assert "squat" not in w.capabilities and w.command_limits.height[0] == w.command_limits.height[1]


def test_onnx_metadata_sets_joints_defaults_and_action_scale(tmp_path):
    joints = list(names.LEG_JOINTS[::-1]) + ["waist_yaw_joint"]   # another order than the preset's
    q0 = np.linspace(-0.3, 0.3, len(joints))
    scale = np.linspace(0.1, 0.5, len(joints))
    layout = {"terms": [{"name": "gravity"}, {"name": "joint_pos"}], "joints": list(names.LEG_JOINTS)}
    dim = 3 + len(joints)
    meta = {"joint_names": ",".join(j.removesuffix("_joint") for j in joints),
            "default_joint_pos": ",".join(f"{v:.3f}" for v in q0), "action_scale": ",".join(f"{v:.3f}" for v in scale)}
    net = _mlp(dim, 13)
    w = PolicyFileWorker(PolicyFileWorkerConfig(path=_onnx(net, tmp_path / "m.onnx", dim, meta), layout=layout))
    assert w.joint_names == tuple(joints)      # legs reversed + waist yaw, from the metadata
    w.reset(1)
    obs = _obs(1, 3)
    out = w.act(obs, np.array([[0, 0, 0, names.NOMINAL_PELVIS_HEIGHT]]), 0.02)
    col = [J.index(j) for j in joints]
    x = np.concatenate([obs.projected_gravity[0], obs.joint_pos[0, col] - np.round(q0, 3)])
    with torch.no_grad():
        a = net(torch.tensor(x[None], dtype=torch.float32)).numpy()[0]
    assert np.allclose(out.q_target[0], np.round(q0, 3) + np.round(scale, 3) * a, atol=1e-5)


def test_balance_walk_pair_switches_per_env_on_the_command_norm(tmp_path):
    """GR00T-WBC style: the walk file runs from a command norm of 0.05, the balance file below."""
    wbc = preset("gr00t_wbc")

    def const(value):  # a network whose output is `value` whatever the input
        net = torch.nn.Linear(wbc.input_dim, 15)
        with torch.no_grad():
            net.weight.zero_()
            net.bias.fill_(value)
        return net.eval()

    w = PolicyFileWorker(PolicyFileWorkerConfig(path=_onnx(const(0.1), tmp_path / "balance.onnx", 516),
                                                walk_path=_onnx(const(-0.2), tmp_path / "walk.onnx", 516),
                                                layout="gr00t_wbc"))
    assert len(w.joint_names) == 15 and w.joint_names[12:] == names.WAIST_JOINTS
    w.reset(3)
    cmd = np.array([[0.0, 0, 0, 0.74], [0.04, 0, 0, 0.74], [0.0, 0.03, 0.05, 0.74]])   # norms 0, 0.04, 0.058
    out = w.act(_obs(3, 0), cmd, 0.02)
    q0 = wbc.q0(wbc.action_joints)
    assert np.allclose(out.q_target, q0 + 0.25 * np.array([[0.1], [0.1], [-0.2]]), atol=1e-6)
    with pytest.raises(ValueError, match="walk_path"):
        PolicyFileWorker(PolicyFileWorkerConfig(path=tmp_path / "balance.onnx", layout="gr00t_wbc"))


class _LstmPolicy(torch.nn.Module):
    """Like rsl_rl / unitree_rl_gym's TorchScript export: LSTM memory in batch-1 buffers inside the module."""

    def __init__(self, inp=47, out=12, hidden=16):
        super().__init__()
        torch.manual_seed(1)
        self.rnn = torch.nn.LSTM(inp, hidden, num_layers=2)
        self.actor = torch.nn.Linear(hidden, out)
        self.register_buffer("hidden_state", torch.zeros(2, 1, hidden))
        self.register_buffer("cell_state", torch.zeros(2, 1, hidden))

    def forward(self, x):
        y, (h, c) = self.rnn(x.unsqueeze(0), (self.hidden_state, self.cell_state))
        self.hidden_state[:] = h
        self.cell_state[:] = c
        return self.actor(y.squeeze(0))


def test_recurrent_torchscript_batched_equals_one_env_at_a_time(tmp_path):
    path = tmp_path / "lstm.pt"
    module = torch.jit.script(_LstmPolicy())
    module.save(str(path))
    with pytest.raises(Exception, match="Expected hidden"):   # the module alone cannot run two envs: its memory is batch 1
        module(torch.zeros(2, 47))
    cfg = PolicyFileWorkerConfig(path=path, layout="unitree_rl_gym_g1")
    n, steps, reset_at = 3, 12, {5: [1], 8: [0, 2]}
    cmd = np.array([[0.3, 0.0, 0.2, names.NOMINAL_PELVIS_HEIGHT], [0.0, 0.1, 0.0, names.NOMINAL_PELVIS_HEIGHT],
                    [-0.2, 0.0, -0.4, names.NOMINAL_PELVIS_HEIGHT]])
    batched = PolicyFileWorker(cfg)
    assert batched.runners[0].recurrent
    batched.reset(n)
    got = []
    for k in range(steps):
        if k in reset_at:
            batched.reset(n, reset_at[k])
        got.append(batched.act(_obs(n, k), cmd, 0.02).q_target)
    for i in range(n):  # each env alone; at its resets a fresh worker (memory and history start anew)
        for k in range(steps):
            if k == 0 or i in reset_at.get(k, []):
                alone = PolicyFileWorker(cfg)
                alone.reset(1)
            o = _obs(n, k)
            one = Observation(**{f.name: (getattr(o, f.name)[i:i + 1] if isinstance(getattr(o, f.name), np.ndarray)
                                          else getattr(o, f.name)) for f in dataclasses.fields(o)})
            q = alone.act(one, cmd[i:i + 1], 0.02).q_target[0]
            assert np.abs(q - got[k][i]).max() < 1e-6, (i, k)
    # the memory matters: without the resets the outputs differ
    again = PolicyFileWorker(cfg)
    again.reset(n)
    last = [again.act(_obs(n, k), cmd, 0.02).q_target for k in range(steps)][-1]
    assert np.abs(last[1] - got[-1][1]).max() > 1e-4


def test_inference_runs_on_one_thread_by_default(tmp_path):
    path = _onnx(_mlp(456, 12), tmp_path / "w.onnx", 456)
    w = PolicyFileWorker(PolicyFileWorkerConfig(path=path))
    assert w.runners[0]._sess.get_session_options().intra_op_num_threads == 1
    w4 = PolicyFileWorker(PolicyFileWorkerConfig(path=path, threads=2))
    assert w4.runners[0]._sess.get_session_options().intra_op_num_threads == 2


def test_mass_and_joint_set_mismatch_is_said():
    from trajbooster_g1.workers.policy_file import mismatch_warnings

    warn = " ".join(mismatch_warnings(preset("unitree_rl_gym_g1")))
    assert "32.0 kg" in warn and "12-DoF" in warn and "policy's property" in warn
    assert mismatch_warnings(preset("homie")) == ()


def test_a_plugin_can_register_a_layout():
    lay = preset("homie").model_copy(update={"history": 2})
    register_layout("test_homie_h2", lay)
    assert preset("test_homie_h2").input_dim == 152
    with pytest.raises(ValueError, match="already exists"):
        register_layout("homie", lay)


class _LstmStep(torch.nn.Module):
    """An LSTM policy step with its memory as inputs / outputs, as rsl_rl exports recurrent ONNX policies."""

    def __init__(self, inp=47, out=12, hidden=8):
        super().__init__()
        torch.manual_seed(2)
        self.rnn = torch.nn.LSTM(inp, hidden)
        self.actor = torch.nn.Linear(hidden, out)

    def forward(self, x, h_in, c_in):
        y, (h, c) = self.rnn(x.unsqueeze(0), (h_in, c_in))
        return self.actor(y.squeeze(0)), h, c


def test_recurrent_onnx_with_state_inputs_is_batched_per_env(tmp_path):
    path = tmp_path / "lstm.onnx"
    z = torch.zeros(1, 1, 8)
    torch.onnx.export(_LstmStep(), (torch.zeros(1, 47), z, z), str(path), input_names=["obs", "h_in", "c_in"],
                      output_names=["actions", "h_out", "c_out"], dynamo=False,
                      dynamic_axes={"obs": {0: "b"}, "h_in": {1: "b"}, "c_in": {1: "b"}, "actions": {0: "b"},
                                    "h_out": {1: "b"}, "c_out": {1: "b"}})
    cfg = PolicyFileWorkerConfig(path=path, layout="unitree_rl_gym_g1")
    cmd = np.array([[0.3, 0.0, 0.2, names.NOMINAL_PELVIS_HEIGHT], [-0.2, 0.1, 0.0, names.NOMINAL_PELVIS_HEIGHT]])
    batched = PolicyFileWorker(cfg)
    assert batched.runners[0].recurrent
    batched.reset(2)
    got = [batched.act(_obs(2, k), cmd, 0.02).q_target for k in range(6)]
    net = _LstmStep().eval()   # the same weights, run by hand one env at a time
    for i in range(2):
        h = c = torch.zeros(1, 1, 8)
        alone = PolicyFileWorker(cfg)
        alone.reset(1)
        for k in range(6):
            o = _obs(2, k)
            one = Observation(**{f.name: (getattr(o, f.name)[i:i + 1] if isinstance(getattr(o, f.name), np.ndarray)
                                          else getattr(o, f.name)) for f in dataclasses.fields(o)})
            x = alone.observation(one, cmd[i:i + 1])
            with torch.no_grad():
                a, h, c = net(torch.from_numpy(x), h, c)
            alone.buffer.last_action[:] = a.numpy()
            want = names.default_pose(names.LEG_JOINTS) + 0.25 * a.numpy()[0]
            assert np.abs(got[k][i] - want).max() < 1e-6, (i, k)
