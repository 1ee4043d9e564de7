"""Value functions: a torch MLP with sigmoid (or tanh) heads, its numba inference twin, and the
model file format shared by every game.

Why two forward passes: training needs torch's autograd, but search calls the net thousands of times
on small batches, where torch's per-call overhead dominates. ``NumbaMLP`` runs the same weights in a
numba kernel and is tested equal to ``MLP``.
"""
from __future__ import annotations

import json
import os
from typing import Any, Sequence

import numpy as np
from numba import njit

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
    tmp = f"{path}.tmp{os.getpid()}"
    torch.save(payload, tmp)
    os.replace(tmp, path)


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
                             "data.pkl; 2048 models are .npz files for ntuple: agents)")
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
