"""Expectimax over an n-tuple value function (numba), with a transposition cache.

"Ply" counts decisions:

- ply 1 — greedy: ``argmax_m r(m) + V(afterstate_m)``;
- ply 2 — ``argmax_m r(m) + E_spawn[ max_m' r(m') + V(afterstate') ]``: one (spawn, move) layer more;
- ply 3 — one more (spawn, move) layer on top of ply 2.

The expectation runs over every empty cell and both tiles (2 with p 0.9, 4 with p 0.1, each cell
1/n_empty). A spawned position with no legal move is worth 0 (the game is over, no reward follows).
Values are expected future rewards (player-0 returns, one-player game). Ties go to the lowest move id.

Chance nodes are cached in a fixed-size table (always-replace, keyed by afterstate board and the
number of plies still below it); the cache is valid while the weights do not change, and
``Expectimax.reset()`` clears it. The layers are separate functions (no recursion), so every kernel
can be cached by numba.
"""
from __future__ import annotations

import numpy as np
from numba import njit

from engine.game import TdplayError
from games.g2048.kernels import P_TWO, TABLES, max_exp, move, new_board, spawn
from games.g2048.ntuple import NTupleNet, nt_value

_GOLD = np.uint64(0x9E3779B97F4A7C15)
_U15 = np.uint64(15)
NEG = -1e300


@njit(cache=True, inline="always")
def _slot(a, level, shift):
    return np.int64(((a ^ np.uint64(level)) * _GOLD) >> shift)


@njit(cache=True)
def _dec1(W, L, tbl, b):
    best = NEG
    for d in range(4):
        a, r = move(b, d, tbl)
        if a != b:
            v = r + nt_value(W, L, a)
            if v > best:
                best = v
    return 0.0 if best == NEG else best


@njit(cache=True)
def _chance1(W, L, tbl, a, ck, cl, cv, shift, stats):
    """E over spawns of the ply-1 value of the spawned position."""
    h = _slot(a, 1, shift)
    if ck[h] == a and cl[h] == 1:
        stats[1] += 1
        return cv[h]
    stats[0] += 1
    n = 0
    s = 0.0
    for i in range(16):
        sh = np.uint64(4 * i)
        if ((a >> sh) & _U15) == 0:
            n += 1
            s += P_TWO * _dec1(W, L, tbl, a | (np.uint64(1) << sh))
            s += (1.0 - P_TWO) * _dec1(W, L, tbl, a | (np.uint64(2) << sh))
    v = s / n
    ck[h] = a
    cl[h] = 1
    cv[h] = v
    return v


@njit(cache=True)
def _dec2(W, L, tbl, b, ck, cl, cv, shift, stats):
    best = NEG
    for d in range(4):
        a, r = move(b, d, tbl)
        if a != b:
            v = r + _chance1(W, L, tbl, a, ck, cl, cv, shift, stats)
            if v > best:
                best = v
    return 0.0 if best == NEG else best


@njit(cache=True)
def _chance2(W, L, tbl, a, ck, cl, cv, shift, stats):
    h = _slot(a, 2, shift)
    if ck[h] == a and cl[h] == 2:
        stats[1] += 1
        return cv[h]
    stats[0] += 1
    n = 0
    s = 0.0
    for i in range(16):
        sh = np.uint64(4 * i)
        if ((a >> sh) & _U15) == 0:
            n += 1
            s += P_TWO * _dec2(W, L, tbl, a | (np.uint64(1) << sh), ck, cl, cv, shift, stats)
            s += (1.0 - P_TWO) * _dec2(W, L, tbl, a | (np.uint64(2) << sh), ck, cl, cv, shift, stats)
    v = s / n
    ck[h] = a
    cl[h] = 2
    cv[h] = v
    return v


@njit(cache=True)
def search_root(W, L, tbl, b, ply, ck, cl, cv, shift, stats, scores):
    """Best move (-1 if none) of decision board ``b``; ``scores[d]`` gets each move's value (-inf if illegal)."""
    best = -1
    best_v = NEG
    for d in range(4):
        a, r = move(b, d, tbl)
        scores[d] = -np.inf
        if a == b:
            continue
        if ply <= 1:
            v = r + nt_value(W, L, a)
        elif ply == 2:
            v = r + _chance1(W, L, tbl, a, ck, cl, cv, shift, stats)
        else:
            v = r + _chance2(W, L, tbl, a, ck, cl, cv, shift, stats)
        scores[d] = v
        if v > best_v:
            best_v = v
            best = d
    return best


@njit(cache=True)
def play_games_kernel(W, L, tbl, n, seed, ply, ck, cl, cv, shift, stats, scores_out, moves_out, maxexp_out):
    """Play ``n`` games with ``search_root`` (bench / evaluation); the cache persists across them."""
    np.random.seed(seed)
    sc = np.zeros(4)
    for g in range(n):
        b = new_board()
        score = 0
        steps = 0
        while True:
            d = search_root(W, L, tbl, b, ply, ck, cl, cv, shift, stats, sc)
            if d < 0:
                break
            a, r = move(b, d, tbl)
            score += r
            steps += 1
            b = spawn(a)
        scores_out[g] = score
        moves_out[g] = steps
        maxexp_out[g] = max_exp(b)


class Expectimax:
    """Search over an NTupleNet: ``best_move(board)`` / ``scores(board)``; ``cache_bits`` sizes the cache."""

    def __init__(self, net: NTupleNet, ply: int = 1, cache_bits: int = 20):
        if ply not in (1, 2, 3):
            raise TdplayError(f"2048 expectimax ply must be 1, 2 or 3, got {ply}")
        if not 8 <= cache_bits <= 28:
            raise TdplayError(f"cache_bits must be in 8..28, got {cache_bits}")
        self.net, self.ply = net, int(ply)
        self.shift = np.uint64(64 - cache_bits)
        n = 1 << cache_bits
        self.ck = np.zeros(n, np.uint64)
        self.cl = np.zeros(n, np.int64)
        self.cv = np.zeros(n, np.float64)
        self.stats = np.zeros(2, np.int64)  # chance nodes expanded, cache hits
        self._scores = np.zeros(4)

    def reset(self) -> None:
        self.cl[:] = 0
        self.stats[:] = 0

    def _args(self):
        return self.ck, self.cl, self.cv, self.shift, self.stats

    def best_move(self, board: int) -> int:
        return int(search_root(self.net.weights, self.net.layout(), TABLES, np.uint64(board), self.ply,
                               *self._args(), self._scores))

    def scores(self, board: int) -> list[float]:
        self.best_move(board)
        return [float(x) for x in self._scores]

    def play(self, n: int, seed: int):
        """Play ``n`` games inside numba; returns (scores, moves, max exponents)."""
        s = np.zeros(n, np.int64)
        m = np.zeros(n, np.int64)
        e = np.zeros(n, np.int64)
        play_games_kernel(self.net.weights, self.net.layout(), TABLES, n, seed, self.ply, *self._args(), s, m, e)
        return s, m, e
