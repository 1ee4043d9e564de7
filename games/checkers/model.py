"""Checkers model files as the numba ``Net`` that the alpha-beta search evaluates."""
from __future__ import annotations

import numpy as np

from engine.game import TdplayError
from games.checkers.search import Net


def net_from_torch(net) -> Net:
    """A torch MLP from ``engine.value.load_model``, or the ``NumbaMLP`` of ``load_numba_model``
    (tanh hidden, tanh output, 134 inputs, 1 head), as the numba ``Net`` the alpha-beta search evaluates."""
    cfg = net.config()
    if cfg["hidden"] != "tanh" or cfg["output"] != "tanh":
        raise TdplayError(f"checkers: the search needs tanh hidden and output units; the model has "
                          f"{cfg['hidden']} / {cfg['output']}")
    if hasattr(net, "layer_weights"):
        weights = [w.astype(np.float32) for w in net.layer_weights()]
    else:
        weights = []
        for layer in net.layers:
            weights += [layer.weight.detach().cpu().numpy(), layer.bias.detach().cpu().numpy()]
    try:
        return Net(weights)
    except ValueError as e:
        raise TdplayError(f"checkers: model does not fit the search: {e}") from None
