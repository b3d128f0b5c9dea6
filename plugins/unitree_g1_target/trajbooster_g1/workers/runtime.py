"""Running a policy file (ONNX or TorchScript) batched over environments, with per-environment memory.

Recurrent policies come in two shapes, both run batched here:

* **memory inside the module** (TorchScript, as rsl_rl / unitree_rl_gym export LSTM policies): tensor
  attributes such as ``hidden_state`` / ``cell_state`` of shape ``(layers, 1, size)`` that ``forward`` reads
  and overwrites. Before each call the runner puts the environments' own ``(layers, N, size)`` state into
  those attributes and takes it back afterwards, so every environment keeps its own memory.
* **memory as inputs and outputs** (ONNX, as rsl_rl exports them): inputs after the observation (e.g.
  ``h_in``, ``c_in``) pair in order with outputs after the action (``h_out``, ``c_out``); the batch axis of a
  rank-3 state is 1, else 0.

:meth:`PolicyRunner.reset` zeroes the memory of the environments being reset. Inference runs on
``threads`` intra-op threads (default 1: the simulation uses the other cores, and on 2 cores onnxruntime's
default of one thread per core made the retarget stage 1.8x slower with identical results,
``benchmarks/policy_file_threads.py``).
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator, Sequence
from pathlib import Path

import numpy as np

from trajbooster.threads import resolve_threads

MODULE_STATE_NAMES = ("hidden_state", "cell_state", "hidden", "memory", "h", "c")
"""Tensor attributes of a TorchScript module taken as its recurrent memory when ``state_names`` is "auto"."""


@contextlib.contextmanager
def torch_threads(n: int) -> Iterator[None]:
    """Run torch on ``n`` intra-op threads inside the block (0: the available cores), restoring the setting
    after (it is process-wide, and training later in the same process wants all cores)."""
    import torch

    n = resolve_threads(n)
    if torch.get_num_threads() == n:
        yield
        return
    prev = torch.get_num_threads()
    torch.set_num_threads(n)
    try:
        yield
    finally:
        torch.set_num_threads(prev)


class PolicyRunner:
    """``(N, input_dim) float32 -> (N, output_dim) float32`` for a policy file, memory kept per environment.

    Args:
        path: ONNX (``.onnx``) or TorchScript file.
        fmt: ``auto`` (by suffix), ``onnx`` or ``torchscript``.
        threads: Intra-op threads (0: the cores this process may use, from ``OMP_NUM_THREADS`` or the CPU
            affinity mask: :func:`trajbooster.threads.available_cores`).
        state_names: TorchScript module attributes holding recurrent memory: ``"auto"`` (those of
            :data:`MODULE_STATE_NAMES` the module has) or an explicit list (empty: not recurrent).

    Attributes:
        recurrent: The policy keeps memory between calls.
        metadata: The ONNX model's metadata (string key / value), empty for TorchScript.
    """

    def __init__(self, path: Path, fmt: str = "auto", threads: int = 1, state_names: str | Sequence[str] = "auto"):
        path = Path(path)
        if not path.is_file():
            raise FileNotFoundError(f"worker policy file not found: {path}")
        self.path, self.threads = path, threads
        self.fmt = ("onnx" if path.suffix.lower() == ".onnx" else "torchscript") if fmt == "auto" else fmt
        self.metadata: dict[str, str] = {}
        self._state: list[np.ndarray] = []     # per state tensor: the batch on axis self._axes[i]
        self._axes: list[int] = []
        self._shapes: list[tuple[int, ...]] = []  # per state tensor, shape at batch 1
        self.num_envs = 0
        if self.fmt == "onnx":
            self._open_onnx()
        else:
            self._open_torchscript(state_names)

    # loading -------------------------------------------------------------------------------------------
    def _open_onnx(self) -> None:
        import onnxruntime as ort

        opts = ort.SessionOptions()
        opts.intra_op_num_threads = resolve_threads(self.threads)  # never onnxruntime's guess of the machine's cores
        opts.inter_op_num_threads = 1
        opts.execution_mode = ort.ExecutionMode.ORT_SEQUENTIAL
        sess = ort.InferenceSession(str(self.path), sess_options=opts, providers=["CPUExecutionProvider"])
        self.metadata = dict(sess.get_modelmeta().custom_metadata_map)
        ins, outs = sess.get_inputs(), sess.get_outputs()
        if len(ins) - 1 != len(outs) - 1 or not ins:
            raise ValueError(f"{self.path}: a recurrent ONNX policy needs one state output per state input; "
                             f"inputs {[i.name for i in ins]}, outputs {[o.name for o in outs]}")
        self._sess, self._in, self._out = sess, [i.name for i in ins], [o.name for o in outs]
        self.input_shape = ins[0].shape
        for i in ins[1:]:
            shape = [d if isinstance(d, int) else 1 for d in i.shape]
            axis = 1 if len(shape) == 3 else 0
            shape[axis] = 1
            self._axes.append(axis)
            self._shapes.append(tuple(shape))
        self.recurrent = len(ins) > 1

    def _open_torchscript(self, state_names: str | Sequence[str]) -> None:
        import torch

        module = torch.jit.load(str(self.path), map_location="cpu")
        module.eval()
        self._module = module
        self.input_shape = None
        attrs = dict(module.named_buffers()) | {n: getattr(module, n) for n in MODULE_STATE_NAMES
                                                 if hasattr(module, n) and isinstance(getattr(module, n), torch.Tensor)}
        if state_names == "auto":
            found = [n for n in MODULE_STATE_NAMES if n in attrs]
        else:
            found = list(state_names)
            missing = [n for n in found if n not in attrs]
            if missing:
                raise ValueError(f"{self.path}: the module has no tensor attribute {missing} (state_names); it has "
                                 f"{sorted(attrs)}")
        self._state_names = found
        for n in found:
            t = attrs[n]
            axis = 1 if t.dim() == 3 else 0
            if t.shape[axis] != 1:
                raise ValueError(f"{self.path}: recurrent state {n!r} has shape {tuple(t.shape)}; expected batch 1 "
                                 f"on axis {axis}")
            self._axes.append(axis)
            self._shapes.append(tuple(t.shape))
        self.recurrent = bool(found)

    # state ---------------------------------------------------------------------------------------------
    def reset(self, num_envs: int, env_ids: Sequence[int] | None = None) -> None:
        """Allocate memory for ``num_envs`` environments (all zero when that number changes), or zero the
        memory of ``env_ids`` (all when None)."""
        if num_envs != self.num_envs:
            self.num_envs = num_envs
            self._state = []
            for shape, axis in zip(self._shapes, self._axes, strict=True):
                s = list(shape)
                s[axis] = num_envs
                self._state.append(np.zeros(s, np.float32))
            return
        for st, axis in zip(self._state, self._axes, strict=True):
            idx = [slice(None)] * st.ndim
            idx[axis] = slice(None) if env_ids is None else np.asarray(list(env_ids), int)
            st[tuple(idx)] = 0.0

    def __call__(self, x: np.ndarray, env_ids: np.ndarray | None = None) -> np.ndarray:
        """Actions for the ``(n, input_dim)`` inputs of environments ``env_ids`` (all when None, then
        ``n == num_envs``); their memory advances, the others' does not."""
        x = np.ascontiguousarray(x, np.float32)
        if self.recurrent and self.num_envs == 0:
            raise RuntimeError("call reset(num_envs) before running a recurrent policy")
        sel = [self._take(st, ax, env_ids) for st, ax in zip(self._state, self._axes, strict=True)]
        if self.fmt == "onnx":
            feeds = {self._in[0]: x} | {n: s for n, s in zip(self._in[1:], sel, strict=True)}
            res = self._sess.run(self._out, feeds)
            y, new = res[0], res[1:]
        else:
            y, new = self._torch(x, sel)
        for st, ax, s in zip(self._state, self._axes, new, strict=True):
            self._put(st, ax, env_ids, np.asarray(s, np.float32))
        return np.asarray(y)

    def _torch(self, x: np.ndarray, state: list[np.ndarray]) -> tuple[np.ndarray, list[np.ndarray]]:
        import torch

        m = self._module
        with torch_threads(self.threads), torch.inference_mode():
            for n, s in zip(self._state_names, state, strict=True):
                setattr(m, n, torch.from_numpy(s.copy()))
            y = m(torch.from_numpy(x)).numpy()
            new = [getattr(m, n).numpy().copy() for n in self._state_names]
        return y, new

    @staticmethod
    def _take(st: np.ndarray, axis: int, ids: np.ndarray | None) -> np.ndarray:
        return st if ids is None else np.take(st, ids, axis=axis)

    @staticmethod
    def _put(st: np.ndarray, axis: int, ids: np.ndarray | None, value: np.ndarray) -> None:
        if value.shape[axis] != (st.shape[axis] if ids is None else len(ids)):
            raise RuntimeError(f"recurrent state came back with shape {value.shape}")
        idx = [slice(None)] * st.ndim
        idx[axis] = slice(None) if ids is None else ids
        st[tuple(idx)] = value

    def check(self, input_dim: int, output_dim: int) -> None:
        """Run the policy at batch 1 and 2 on zeros (fresh memory) and check its shapes.

        Raises:
            ValueError: the file's input is not ``(B, input_dim)`` or its output not ``(B, output_dim)``.
        """
        shape = self.input_shape
        if shape is not None and (len(shape) != 2 or (isinstance(shape[1], int) and shape[1] != input_dim)):
            raise ValueError(f"{self.path}: input {self._in[0]!r} has shape {shape}, expected [B, {input_dim}]")
        keep = self.num_envs, [s.copy() for s in self._state]
        try:
            for b in (1, 2):
                self.num_envs = -1
                self.reset(b)
                try:
                    y = np.asarray(self(np.zeros((b, input_dim), np.float32)))
                except Exception as exc:  # onnxruntime / torch raise their own types for shape mismatches
                    raise ValueError(f"{self.path}: the policy does not accept a ({b}, {input_dim}) input: "
                                     f"{exc}") from exc
                if y.shape != (b, output_dim):
                    raise ValueError(f"{self.path}: output shape {y.shape} for a ({b}, {input_dim}) input, "
                                     f"expected ({b}, {output_dim})")
        finally:
            self.num_envs, self._state = keep
