"""Value functions: a torch MLP with sigmoid (or tanh) heads, its numba inference twin, and the
model file format shared by every game.

Why two forward passes: training needs torch's autograd, but search calls the net thousands of times
on small batches, where torch's per-call overhead dominates. ``NumbaMLP`` runs the same weights in a
numba kernel and is tested equal to ``MLP``.
"""
from __future__ import annotations

import io
import json
import os
from typing import Any, Sequence

import numpy as np
from numba import njit

from engine.files import atomic_write
from engine.game import TdplayError

ACTIVATIONS = {"sigmoid": 0, "tanh": 1, "relu": 2, "linear": 3}
MODEL_FORMAT = "tdplay-model"
MODEL_VERSION = 1


class ModelFileError(TdplayError):
    """A model or checkpoint file that is missing, truncated, corrupt or made for something else."""


def _torch():
    import torch  # imported lazily: search and the numba path never need it
    return torch


def build_mlp(sizes: Sequence[int], hidden: str = "sigmoid", output: str = "sigmoid"):
    """A torch MLP ``sizes[0] -> ... -> sizes[-1]``; hidden and output activations by name."""
    torch = _torch()
    for name in (hidden, output):
        if name not in ACTIVATIONS:
            raise TdplayError(f"unknown activation {name!r}; choose from {', '.join(ACTIVATIONS)}")

    class MLP(torch.nn.Module):
        def __init__(self):
            super().__init__()
            self.sizes, self.hidden, self.output = list(map(int, sizes)), hidden, output
            self.layers = torch.nn.ModuleList(
                torch.nn.Linear(a, b) for a, b in zip(self.sizes[:-1], self.sizes[1:]))

        @staticmethod
        def _act(name, x):
            return {"sigmoid": torch.sigmoid, "tanh": torch.tanh, "relu": torch.relu,
                    "linear": lambda t: t}[name](x)

        def forward(self, x):
            for layer in self.layers[:-1]:
                x = self._act(self.hidden, layer(x))
            return self._act(self.output, self.layers[-1](x))

        def evaluate(self, x: np.ndarray) -> np.ndarray:
            """Batched inference on a (n, inputs) array; returns (n, heads) float32."""
            with torch.no_grad():
                return self(torch.as_tensor(np.asarray(x, dtype=np.float32))).numpy()

        def config(self) -> dict[str, Any]:
            return {"sizes": self.sizes, "hidden": self.hidden, "output": self.output}

    return MLP()


@njit(cache=True)
def _activate(x, code):
    if code == 0:
        return 1.0 / (1.0 + np.exp(-x))
    if code == 1:
        return np.tanh(x)
    if code == 2:
        return x if x > 0.0 else 0.0
    return x


@njit(cache=True)
def mlp_forward(params, sizes, hidden_code, output_code, x):
    """Forward pass of a dense MLP stored flat: for each layer, W (out×in, row-major) then b."""
    n = x.shape[0]
    n_layers = sizes.shape[0] - 1
    width = 0
    for s in sizes:
        width = max(width, s)
    out = np.empty((n, sizes[-1]), dtype=np.float32)
    a = np.empty(width, dtype=np.float64)
    b = np.empty(width, dtype=np.float64)
    for r in range(n):
        for i in range(sizes[0]):
            a[i] = x[r, i]
        off = 0
        for layer in range(n_layers):
            fan_in, fan_out = sizes[layer], sizes[layer + 1]
            bias = off + fan_in * fan_out
            code = output_code if layer == n_layers - 1 else hidden_code
            for j in range(fan_out):
                acc = params[bias + j]
                row = off + j * fan_in
                for i in range(fan_in):
                    if a[i] != 0.0:
                        acc += params[row + i] * a[i]
                b[j] = _activate(acc, code)
            off = bias + fan_out
            for j in range(fan_out):
                a[j] = b[j]
        for j in range(sizes[-1]):
            out[r, j] = a[j]
    return out


class NumbaMLP:
    """The same MLP as ``build_mlp`` evaluated by a numba kernel on flat float64 weights."""

    def __init__(self, sizes: Sequence[int], hidden: str, output: str, weights: Sequence[np.ndarray]):
        self.sizes = np.asarray(sizes, dtype=np.int64)
        self.hidden, self.output = ACTIVATIONS[hidden], ACTIVATIONS[output]
        self.hidden_name, self.output_name = hidden, output
        self.params = np.concatenate([np.asarray(w, dtype=np.float64).reshape(-1) for w in weights])
        expected = int(sum(a * b + b for a, b in zip(self.sizes[:-1], self.sizes[1:])))
        if self.params.size != expected:
            raise ModelFileError(f"MLP weights hold {self.params.size} numbers, sizes {list(sizes)} need {expected}")

    @classmethod
    def from_torch(cls, net) -> "NumbaMLP":
        weights = []
        for layer in net.layers:
            weights += [layer.weight.detach().cpu().numpy(), layer.bias.detach().cpu().numpy()]
        return cls(net.sizes, net.hidden, net.output, weights)

    def config(self) -> dict[str, Any]:
        """The same description as the torch MLP's ``config()``."""
        return {"sizes": [int(v) for v in self.sizes], "hidden": self.hidden_name, "output": self.output_name}

    def layer_weights(self) -> list[np.ndarray]:
        """[W1 (out x in), b1, W2, b2, ...] as float64 arrays, the torch layers' order."""
        out, off = [], 0
        for a, b in zip(self.sizes[:-1], self.sizes[1:]):
            a, b = int(a), int(b)
            out += [self.params[off:off + a * b].reshape(b, a), self.params[off + a * b:off + a * b + b]]
            off += a * b + b
        return out

    def evaluate(self, x: np.ndarray) -> np.ndarray:
        x = np.ascontiguousarray(x, dtype=np.float32)
        if x.ndim != 2 or x.shape[1] != self.sizes[0]:
            raise TdplayError(f"expected inputs of shape (n, {self.sizes[0]}), got {x.shape}")
        return mlp_forward(self.params, self.sizes, self.hidden, self.output, x)


def save_model(path: str, net, *, game: str, encoder: str, meta: dict[str, Any] | None = None) -> None:
    """Write a playable model: weights as tensors plus JSON metadata, atomically (temp + rename)."""
    torch = _torch()
    payload = {
        "format": MODEL_FORMAT, "version": MODEL_VERSION, "game": game, "encoder": encoder,
        "net": json.dumps(net.config()), "meta": json.dumps(meta or {}),
        "state_dict": {k: v.detach().cpu().clone() for k, v in net.state_dict().items()},
    }
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    with atomic_write(path) as f:
        torch.save(payload, f)


def load_model(path: str, *, game: str | None = None, encoder: str | None = None):
    """Load a model written by ``save_model``; returns ``(net, info)``. Refuses foreign, truncated or
    corrupt files with one clear message, and never unpickles arbitrary objects."""
    payload = safe_torch_load(path)
    if not isinstance(payload, dict) or payload.get("format") != MODEL_FORMAT:
        raise ModelFileError(f"{path}: not a tdplay model file")
    if payload.get("version") != MODEL_VERSION:
        raise ModelFileError(f"{path}: model format version {payload.get('version')} is not supported")
    if game is not None and payload["game"] != game:
        raise ModelFileError(f"{path}: model is for game {payload['game']!r}, not {game!r}")
    if encoder is not None and payload["encoder"] != encoder:
        raise ModelFileError(f"{path}: model uses encoder {payload['encoder']!r}, expected {encoder!r}")
    cfg = json.loads(payload["net"])
    net = build_mlp(cfg["sizes"], cfg["hidden"], cfg["output"])
    try:
        net.load_state_dict(payload["state_dict"])
    except (RuntimeError, KeyError) as e:
        raise ModelFileError(f"{path}: weights do not match the stored network shape ({e})") from None
    info = {"game": payload["game"], "encoder": payload["encoder"], "net": cfg, "meta": json.loads(payload["meta"])}
    return net, info


def load_numba_model(path: str, *, game: str | None = None, encoder: str | None = None):
    """``load_model`` for play and search: ``(NumbaMLP, info)``, read without importing torch (which
    takes seconds to import) when the file is a plain ``save_model`` file, as every shipped model is.
    Anything else (a file that is not one, or that torch's loader would read differently) goes
    through ``load_model``, with its checks and messages, and is converted."""
    payload = _read_plain_model(path)
    if payload is not None and payload.get("format") == MODEL_FORMAT and payload.get("version") == MODEL_VERSION \
            and (game is None or payload.get("game") == game) \
            and (encoder is None or payload.get("encoder") == encoder):
        try:
            cfg = json.loads(payload["net"])
            sizes, state = [int(v) for v in cfg["sizes"]], payload["state_dict"]
            weights = []
            for i, (a, b) in enumerate(zip(sizes[:-1], sizes[1:])):
                w, bias = state[f"layers.{i}.weight"], state[f"layers.{i}.bias"]
                if w.shape != (b, a) or bias.shape != (b,) or w.dtype != np.float32 or bias.dtype != np.float32:
                    raise ValueError
                weights += [w, bias]
            if len(state) == len(weights):
                info = {"game": payload["game"], "encoder": payload["encoder"], "net": cfg,
                        "meta": json.loads(payload["meta"])}
                return NumbaMLP(sizes, cfg["hidden"], cfg["output"], weights), info
        except (KeyError, TypeError, ValueError, AttributeError, TdplayError):
            pass
    net, info = load_model(path, game=game, encoder=encoder)
    return NumbaMLP.from_torch(net), info


# what a save_model file's pickle may name: the tensor rebuild, storage types and the dict type of
# torch's own format; anything else means "let torch's weights-only loader decide"
_STORAGE_DTYPES = {"FloatStorage": np.float32, "DoubleStorage": np.float64, "HalfStorage": np.float16,
                   "LongStorage": np.int64, "IntStorage": np.int32, "ShortStorage": np.int16,
                   "CharStorage": np.int8, "ByteStorage": np.uint8, "BoolStorage": np.bool_}


class _NotPlain(Exception):
    pass


def _read_plain_model(path: str) -> dict[str, Any] | None:
    """The payload of a torch zip file holding only strings, numbers, dicts and dense little-endian
    tensors (as numpy arrays), read with a pickle reader that can build nothing else (so, like
    ``torch.load(weights_only=True)``, it never runs code from the file); None for anything else."""
    import pickle
    import zipfile

    class StorageKind:
        def __init__(self, name):
            self.dtype = _STORAGE_DTYPES[name]

    def rebuild(data, offset, size, stride, requires_grad=False, hooks=None, metadata=None):
        if not (isinstance(data, np.ndarray) and isinstance(offset, int) and isinstance(size, tuple) and isinstance(stride, tuple)
                and len(size) == len(stride) and all(isinstance(v, int) and v >= 0 for v in size + stride)):
            raise _NotPlain
        expect, step = [], 1
        for n in reversed(size):
            expect.insert(0, step)
            step *= n
        count = int(np.prod(size, dtype=np.int64)) if size else 1
        if (count > 1 and list(stride) != expect) or offset < 0 or offset + count > data.size:
            raise _NotPlain
        return data[offset:offset + count].reshape(size).copy()

    class Reader(pickle.Unpickler):
        def find_class(self, module, name):
            if module == "torch._utils" and name == "_rebuild_tensor_v2":
                return rebuild
            if module == "torch" and name in _STORAGE_DTYPES:
                return StorageKind(name)
            if module == "collections" and name == "OrderedDict":
                import collections
                return collections.OrderedDict
            raise _NotPlain

        def persistent_load(self, pid):
            if not (isinstance(pid, tuple) and len(pid) == 5 and pid[0] == "storage" and isinstance(pid[2], str)):
                raise _NotPlain
            kind, key, numel = pid[1], pid[2], pid[4]
            if not isinstance(kind, StorageKind) or not isinstance(numel, int):
                raise _NotPlain
            data = np.frombuffer(archive.read(f"{prefix}data/{key}"), dtype=np.dtype(kind.dtype).newbyteorder("<"))
            if data.size < numel:
                raise _NotPlain
            return data[:numel]

    try:
        with zipfile.ZipFile(path) as archive:
            pkl = [n for n in archive.namelist() if n.endswith("/data.pkl")]
            if len(pkl) != 1:
                return None
            prefix = pkl[0][:-len("data.pkl")]
            if f"{prefix}byteorder" in archive.namelist() and archive.read(f"{prefix}byteorder") != b"little":
                return None
            payload = Reader(io.BytesIO(archive.read(pkl[0]))).load()
    except Exception:  # noqa: BLE001 - any surprise: torch's loader reads it, or says what is wrong
        return None
    if not isinstance(payload, dict) or not all(isinstance(k, str) for k in payload):
        return None
    state = payload.get("state_dict")
    if not isinstance(state, dict) or not all(isinstance(k, str) and isinstance(v, np.ndarray) for k, v in state.items()):
        return None
    if not all(isinstance(v, (str, int, float)) for k, v in payload.items() if k != "state_dict"):
        return None
    return payload


def safe_torch_load(path: str) -> Any:
    """``torch.load(weights_only=True)`` with every failure turned into one clear ModelFileError."""
    import zipfile

    torch = _torch()
    if os.path.isdir(path):
        raise ModelFileError(f"{path}: a folder, not a model or checkpoint file")
    if not os.path.isfile(path):
        raise ModelFileError(f"{path}: no such file")
    try:
        with zipfile.ZipFile(path) as z:
            names = z.namelist()
    except zipfile.BadZipFile:
        raise ModelFileError(f"{path}: unreadable or corrupt file (not a torch archive, or truncated)") from None
    if not any(n.endswith("/data.pkl") for n in names):
        raise ModelFileError(f"{path}: not a torch model or checkpoint file (a zip archive without torch's "
                             "data.pkl; n-tuple models are .npz files for ntuple: agents)")
    try:
        return torch.load(path, map_location="cpu", weights_only=True)
    except Exception as e:  # truncated zip, bad magic, disallowed pickle global ...
        if "weights only" in str(e).lower() or "weights_only" in str(e):
            reason = "it holds Python objects besides tensors, which tdplay never unpickles"
        else:
            reason = str(e).strip().splitlines()[0][:160] if str(e).strip() else type(e).__name__
        raise ModelFileError(f"{path}: unreadable or corrupt file ({reason})") from None


def make_evaluator(encoder, value_fn):
    """Compose an encoder and a batched value function into a search evaluator (player-0 values)."""

    def evaluate(states):
        if len(states) == 0:
            return np.zeros(0)
        return encoder.values(value_fn.evaluate(encoder.encode(states)), states)

    return evaluate
