"""The backgammon model file and a numba forward pass.

Model file: the shared tdplay format of ``engine.value.save_model`` (tensors + JSON metadata,
loadable with ``torch.load(weights_only=True)``), game "backgammon", encoder "tesauro198_v1" (a
198-H-5 MLP), "tesauro200_v2" (200-H-5) or "tesauro211_v3" (211-H-5), the MLP ``heads = sigmoid(W2 @ sigmoid(W1 @ x + b1) + b2)``; ``meta`` holds hidden size, heads
and training info. Here the weights are numpy float32 ``W1`` (H x 198), ``b1`` (H), ``W2`` (5 x H),
``b2`` (5).
"""
from __future__ import annotations

from typing import Any

import numpy as np

from engine.game import TdplayError

from . import kernels as K
from .encoding import ENCODERS, HEADS



def forward(W1, b1, W2, b2, X) -> np.ndarray:
    """Batched raw heads (n, 5) for inputs X (n, 198, 200 or 211); numba kernel, dtype of the weights."""
    X = np.ascontiguousarray(X, dtype=W1.dtype)
    return K.forward(W1, b1, W2, b2, X)


def encoder_of_inputs(n_inputs: int) -> str:
    """The encoder a net's input count names (198: tesauro198_v1, 200: tesauro200_v2,
    211: tesauro211_v3)."""
    for name, cls in ENCODERS.items():
        if cls.size == n_inputs:
            return name
    raise TdplayError(f"no backgammon encoder has {n_inputs} inputs")


def _net_from_weights(W1, b1, W2, b2):
    import torch

    from engine.value import build_mlp

    net = build_mlp([int(W1.shape[1]), int(W1.shape[0]), len(HEADS)], "sigmoid", "sigmoid")
    with torch.no_grad():
        for layer, (w, b) in zip(net.layers, ((W1, b1), (W2, b2))):
            layer.weight.copy_(torch.from_numpy(np.array(w, np.float32)))
            layer.bias.copy_(torch.from_numpy(np.array(b, np.float32)))
    return net


def save_model(path: str, W1, b1, W2, b2, extra: dict[str, Any] | None = None) -> None:
    """Write the weights in the shared tdplay model format (engine.value.save_model), so the generic
    ``td:model=PATH`` agent can play them; ``meta`` records hidden size, heads and ``extra``."""
    from engine.value import save_model as _save

    meta = {"hidden": int(W1.shape[0]), "heads": list(HEADS), "activation": "sigmoid"}
    if extra:
        meta["info"] = extra
    _save(path, _net_from_weights(W1, b1, W2, b2), game="backgammon", encoder=encoder_of_inputs(W1.shape[1]),
          meta=meta)


def load_model(path: str) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
    """(W1, b1, W2, b2, info) as float32 numpy arrays of a 198-H-5 (tesauro198_v1), 200-H-5
    (tesauro200_v2) or 211-H-5 (tesauro211_v3) sigmoid backgammon model file; TdplayError (engine.value.ModelFileError) if the
    file is missing, corrupt or for something else."""
    from engine.value import load_model as _load

    net, info = _load(path, game="backgammon")
    cfg = info["net"]
    enc = ENCODERS.get(info.get("encoder"))
    if enc is None or len(net.layers) != 2 or cfg.get("hidden") != "sigmoid" or cfg.get("output") != "sigmoid" \
            or cfg["sizes"][0] != enc.size or cfg["sizes"][-1] != len(HEADS):
        raise TdplayError(f"{path}: not a 198-H-5, 200-H-5 or 211-H-5 sigmoid backgammon net "
                          f"(encoder {info.get('encoder')!r}, sizes {cfg.get('sizes')})")
    (W1, b1), (W2, b2) = ((np.ascontiguousarray(layer.weight.detach().numpy(), np.float32),
                           np.ascontiguousarray(layer.bias.detach().numpy(), np.float32)) for layer in net.layers)
    return W1, b1, W2, b2, info
