"""``checkers32_v1``: the checkers encoder (engine.encoding.Encoder).

134 float32 features from the side to move's view (the board as if the side to move were Black,
moving down; for White the board is rotated 180 degrees, square s -> 33 - s):

    0-31    own men on squares 1-32           64-95   opponent men
    32-63   own kings                         96-127  opponent kings
    128-131 own men, own kings, opponent men, opponent kings, each count / 12
    132     1 if the side to move must capture
    133     draw clock: plies counted toward the draw rule / its limit (80 WCDF, 40 openspiel)

One head, ``value``, in [-1, 1]: the side to move's expected result (win 1, draw 0, loss -1).
``values`` turns it into player-0 values; ``targets`` gives the terminal target from the
terminal state's side to move. The same features feed the numba MLP in ``games.checkers.search``.
"""
from __future__ import annotations

from typing import Any, Sequence

import numpy as np
from numba import njit

from engine.game import Outcome, TdplayError
from games.checkers.search import NFEAT, encode_into


@njit(cache=True)
def encode_batch(B, W, K, T, Q, limit, out):
    for i in range(B.shape[0]):
        encode_into(B[i], W[i], K[i], T[i], Q[i], limit, out[i])


class Checkers32V1:
    name = "checkers32_v1"
    game = "checkers"
    size = NFEAT
    heads = ("value",)

    def __init__(self, quiet_limit: int = 80):
        self.quiet_limit = quiet_limit

    @classmethod
    def for_game(cls, game) -> "Checkers32V1":
        return cls(getattr(game, "quiet_limit", 80))

    def encode(self, states: Sequence) -> np.ndarray:
        n = len(states)
        cols = np.array([(s.b, s.w, s.k, s.turn, s.quiet) for s in states], np.int64).reshape(n, 5)
        out = np.zeros((n, NFEAT), np.float32)
        encode_batch(cols[:, 0].copy(), cols[:, 1].copy(), cols[:, 2].copy(), cols[:, 3].copy(),
                     cols[:, 4].copy(), self.quiet_limit, out)
        return out

    def values(self, heads: np.ndarray, states: Sequence) -> np.ndarray:
        v = np.asarray(heads, np.float64).reshape(len(states), -1)[:, 0]
        sign = np.array([1.0 if s.turn == 0 else -1.0 for s in states])
        return v * sign

    def targets(self, outcome: Outcome, state) -> np.ndarray:
        return np.array([outcome.returns[state.turn]], np.float32)


CHECKERS32_V1 = Checkers32V1()


def encoder_for(game: Any, name: str | None = None) -> Checkers32V1:
    """The game's ``encoder`` capability: only ``checkers32_v1`` exists (the default)."""
    if name not in (None, Checkers32V1.name):
        raise TdplayError(f"checkers: unknown encoder {name!r}; known: {Checkers32V1.name}")
    return Checkers32V1.for_game(game)
