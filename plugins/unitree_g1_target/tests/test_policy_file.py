"""policy_file worker: exact HOMIE observation, shape checks on load, ONNX and TorchScript."""

import numpy as np
import pytest
import torch

from trajbooster_g1.robot import names
from trajbooster_g1.sim.observation import Observation
from trajbooster_g1.workers import CommandError
from trajbooster_g1.workers.policy_file import PolicyFileWorker, PolicyFileWorkerConfig

J = names.ALL_JOINTS


def _net(inp=456, out=12):
    torch.manual_seed(0)
    return torch.nn.Sequential(torch.nn.Linear(inp, 32), torch.nn.ELU(), torch.nn.Linear(32, out)).eval()


def _export_onnx(net, path, inp=456):
    torch.onnx.export(net, (torch.zeros(1, inp),), str(path), input_names=["input"], output_names=["output"],
                      dynamic_axes={"input": {0: "batch"}, "output": {0: "batch"}}, dynamo=False)
    return path


def _obs(n, k):
    """An observation with distinct hand-set values; k varies it over time."""
    q = np.tile(names.default_pose(J), (n, 1)) + 0.001 * np.arange(len(J)) + 0.1 * k
    qd = np.tile(np.arange(len(J), dtype=float), (n, 1)) * 0.1 + k
    z3 = np.zeros((n, 3))
    return Observation(
        time=np.full(n, 0.02 * k), base_pos=z3, base_quat=np.tile([1.0, 0, 0, 0], (n, 1)), base_lin_vel=z3,
        base_ang_vel=np.tile([0.1, 0.2, 0.3], (n, 1)) * (k + 1), gyro=np.tile([0.1, 0.2, 0.3], (n, 1)) * (k + 1),
        projected_gravity=np.tile([0.0, 0.1, -0.995], (n, 1)), joint_names=J, joint_pos=q, joint_vel=qd,
        ee_pos=np.zeros((n, 2, 3)), ee_quat=np.zeros((n, 2, 4)), foot_pos=np.zeros((n, 2, 3)),
        foot_contact=np.ones((n, 2), bool), foot_force=np.zeros((n, 2)), torso_contact=np.zeros(n, bool),
        com_pos=z3, com_vel=z3)


def _expected_frame(obs, cmd, last_action, i=0):
    col = [J.index(n) for n in names.HOMIE_JOINTS]
    return np.concatenate([
        [cmd[i, 0] * 2, cmd[i, 1] * 2, cmd[i, 2] * 0.5, cmd[i, 3]],
        obs.gyro[i] * 0.5, obs.projected_gravity[i],
        obs.joint_pos[i, col] - names.default_pose(names.HOMIE_JOINTS),
        obs.joint_vel[i, col] * 0.05, last_action])


def test_observation_and_targets_onnx(tmp_path):
    net = _net()
    w = PolicyFileWorker(PolicyFileWorkerConfig(path=_export_onnx(net, tmp_path / "w.onnx")))
    w.reset(2)
    cmd = np.array([[0.4, -0.1, 0.3, 0.7], [0.0, 0.0, 0.0, 0.74]])
    frames, last = [], np.zeros(12)
    for k in range(8):
        obs = _obs(2, k)
        frames.append(_expected_frame(obs, cmd, last))
        x = w.buffer.frames.copy()
        out = w.act(obs, cmd, 0.02)
        got = w.buffer.frames[0].reshape(-1)
        hist = ([np.zeros(76)] * 6 + frames)[-6:]  # oldest first, zero-initialised
        assert np.allclose(got, np.concatenate(hist), atol=1e-6), k
        with torch.no_grad():
            a = net(torch.from_numpy(w.buffer.frames.reshape(2, -1).copy())).numpy()
        assert np.allclose(out.q_target, names.default_pose(names.LEG_JOINTS) + 0.25 * a, atol=1e-5)
        assert not np.allclose(x, w.buffer.frames)
        last = a[0]
    assert out.q_target.shape == (2, 12)


def test_torchscript_and_repeat_history(tmp_path):
    path = tmp_path / "w.pt"
    torch.jit.script(_net()).save(str(path))
    w = PolicyFileWorker(PolicyFileWorkerConfig(path=path, history_init="repeat"))
    w.reset(1)
    obs, cmd = _obs(1, 0), np.array([[0.0, 0.0, 0.0, 0.74]])
    x = w.observation(obs, cmd).reshape(6, 76)
    assert np.allclose(x, _expected_frame(obs, cmd, np.zeros(12))[None], atol=1e-6)


def test_shape_checks_on_load(tmp_path):
    with pytest.raises(ValueError, match=r"expected \[B, 456\]"):
        PolicyFileWorker(PolicyFileWorkerConfig(path=_export_onnx(_net(inp=100), tmp_path / "a.onnx", 100)))
    with pytest.raises(ValueError, match=r"expected \(1, 12\)"):
        PolicyFileWorker(PolicyFileWorkerConfig(path=_export_onnx(_net(out=29), tmp_path / "b.onnx")))
    with pytest.raises(FileNotFoundError, match="not found"):
        PolicyFileWorker(PolicyFileWorkerConfig(path=tmp_path / "missing.onnx"))
    assert PolicyFileWorker.check_config(PolicyFileWorkerConfig(path=tmp_path / "missing.onnx"))[0][0] == "path"


def test_commands_outside_limits_are_refused(tmp_path):
    w = PolicyFileWorker(PolicyFileWorkerConfig(path=_export_onnx(_net(), tmp_path / "w.onnx")))
    w.reset(1)
    with pytest.raises(CommandError, match=r"vx=1.5 of env 0 is outside \[-0.8, 1.2\]"):
        w.act(_obs(1, 0), np.array([[1.5, 0, 0, 0.7]]), 0.02)
    with pytest.raises(CommandError, match="height"):
        w.act(_obs(1, 0), np.array([[0.0, 0, 0, 0.1]]), 0.02)
    with pytest.raises(CommandError, match=r"\(N=1, 4\)"):
        w.act(_obs(1, 0), np.zeros((1, 3)), 0.02)


def test_capabilities_must_match_limits():
    from trajbooster_g1.workers import CommandLimits, WorkerBase

    with pytest.raises(ValueError, match="need capability 'walk'"):
        WorkerBase.check_capabilities(CommandLimits(vx=(-0.5, 0.5)), frozenset({"squat"}))
    with pytest.raises(ValueError, match="need capability 'squat'"):
        WorkerBase.check_capabilities(CommandLimits(height=(0.3, 0.78)), frozenset({"walk"}))
    WorkerBase.check_capabilities(CommandLimits(), frozenset())


def test_inference_threads_are_set_explicitly(tmp_path, monkeypatch):
    """onnxruntime gets the configured thread count, and for 0 the cores this process may use (here
    OMP_NUM_THREADS, as Ray sets it for a worker), never its own count of the machine's cores."""
    from trajbooster_g1.workers.runtime import PolicyRunner

    path = _export_onnx(_net(), tmp_path / "w.onnx")
    monkeypatch.setenv("OMP_NUM_THREADS", "3")
    for threads, want in ((1, 1), (2, 2), (0, 3)):
        opts = PolicyRunner(path, threads=threads)._sess.get_session_options()
        assert (opts.intra_op_num_threads, opts.inter_op_num_threads) == (want, 1)
