"""Pattern (n-tuple) evaluation for checkers: ``engine.ntuple`` networks read inside the alpha-beta search.

Cells: the 32 playable squares seen from the side to move, the view the MLP's ``checkers32_v1``
features use (``search.encode_into``): for Black to move the board as it is, for White to move the
board rotated 180 degrees (``kernels.reverse32``: square s -> 33 - s) with the colours swapped, so the
side to move always moves "down" the square numbers. Cell ``c`` is square ``c + 1`` of that view;
row ``c >> 2`` of the 8 x 4 grid of playable squares holds cells ``4r .. 4r + 3``. Each cell takes one
of 5 values: 0 empty, 1 own man, 2 own king, 3 opponent man, 4 opponent king.

Tuples (``DEFAULT_TUPLES``, 13 of 8 cells, 5**8 = 390,625 float32 weights each, 20.3 MB in all):

- the seven 2 x 4 blocks of two adjacent rows (cells 4r .. 4r + 7, r = 0..6), which see every
  square with its diagonal neighbours in the next row;
- six 4 x 2 blocks: rows r .. r + 3 (r = 0, 2, 4) by the left or the right two squares of each row,
  the edge files with their diagonals three rows deep.

``TUPLE_PRESETS["wide"]`` (22 tuples, 34 MB; ``--set tuples=wide``) has the seven row blocks and the
4 x 2 blocks at every start row 0..4 over the left, middle and right two squares of each row.

Symmetry: none besides the side-to-move view, which is already the colour-and-rotation symmetry of
the game. The left-right mirror of the board, which one might share weights over, is not a symmetry
of checkers: it maps the dark squares onto light ones and the double corner onto the single corner,
so the network has the identity as its only symmetry (one image per tuple).

Value: ``v = tanh(S)``, ``S`` the sum of the 13 active weights (``engine.ntuple.nt_value``), in
[-1, 1] for the side to move; no bias or separate material term (the material start is written into
the tables instead, see ``games.checkers.learner.pattern_material_weights``). The search scores a
quiet leaf ``round(NET_SCALE * v)`` as for the MLP (``search._evaluate``, eval_mode 2).

Inside the search the layout (``engine.ntuple`` cells, pows, bases) travels packed in the kernels'
``sizes`` argument (``pack_layout``), the weights in ``params``, so the kernels keep one signature
for the three evaluations. Model files are ``engine.ntuple.save_network`` archives (format
``tdplay-ntuple-net``, game ``checkers``, encoder ``checkers_cells5_v1``), read by
``alphabeta:...,eval=ntuple:model=PATH``.

First measurement (one contended core): ``tdplay train checkers --set eval=ntuple --set depth=6
--games 5000`` took 346 s (14.4 games/s); at 0.1 s a move on the ACF deck (156 games, both colours)
that model scored 64.7% +- 6.3 against the shipped MLP (``eval=td:model=models/checkers/model.pt``)
and 74.4% +- 5.1 (156 games) against the material evaluation (``alphabeta:time=0.1``). In the bench's searches the
pattern network runs at about 0.8 of the material evaluation's nodes/s, the MLP at about 0.2.
"""
from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Sequence

import numpy as np
from numba import njit

from engine.game import TdplayError
from engine.ntuple import NTupleNetwork, load_network
from games.checkers.kernels import reverse32

ENCODER = "checkers_cells5_v1"
N_CELLS = 32
N_VALUES = 5


def _row_blocks() -> list[list[int]]:
    return [list(range(4 * r, 4 * r + 8)) for r in range(7)]


def _file_blocks() -> list[list[int]]:
    out = []
    for r in (0, 2, 4):
        for cols in ((0, 1), (2, 3)):
            out.append([4 * (r + i) + c for i in range(4) for c in cols])
    return out


def _strip_blocks() -> list[list[int]]:
    """4 x 2 blocks at every start row 0..4 and over the left, middle and right pairs of squares."""
    return [[4 * (r + i) + c for i in range(4) for c in cols] for r in range(5) for cols in ((0, 1), (1, 2), (2, 3))]


DEFAULT_TUPLES: list[list[int]] = _row_blocks() + _file_blocks()
# the named tuple sets ``--set tuples=NAME`` reads (a text "0,1,2 4,5,6" of cells is read too)
TUPLE_PRESETS: dict[str, list[list[int]]] = {
    "default": DEFAULT_TUPLES,
    # 22 tuples, 34 MB: the row blocks and the 4 x 2 blocks at every start row, the centre files too
    "wide": _row_blocks() + _strip_blocks(),
}


# ---- kernels --------------------------------------------------------------------------------
@njit(cache=True)
def cells_into(b, w, k, t, out):
    """The 32 cells of a position (side-to-move view, values 0..4; see the module docstring) into ``out``."""
    if t == 0:
        own, opp, kk = b, w, k
    else:
        own, opp, kk = reverse32(w), reverse32(b), reverse32(k)
    for i in range(N_CELLS):         # branch-free: own (1 + king), opponent (3 + king), else 0
        kb = (kk >> i) & 1
        out[i] = ((own >> i) & 1) * (1 + kb) + ((opp >> i) & 1) * (3 + kb)


@njit(cache=True)
def unpack_layout(eval_mode, sizes):
    """The ``engine.ntuple`` layout (cells, pows, bases) packed by ``pack_layout`` into ``sizes`` (eval
    mode 2); a one-feature dummy for the other modes (whose ``sizes`` are the MLP's layer sizes)."""
    if eval_mode != 2:
        return (np.zeros((1, 1), np.int64), np.zeros((1, 1), np.int64), np.zeros(1, np.int64))
    F = sizes[0]
    K = sizes[1]
    cells = np.empty((F, K), np.int64)
    pows = np.empty((F, K), np.int64)
    bases = np.empty(F, np.int64)
    o = 2
    for f in range(F):
        for i in range(K):
            cells[f, i] = sizes[o + f * K + i]
            pows[f, i] = sizes[o + F * K + f * K + i]
        bases[f] = sizes[o + 2 * F * K + f]
    return (cells, pows, bases)


def _byte_tables(cells: np.ndarray, pows: np.ndarray) -> np.ndarray:
    """``T`` (F, 4, 256), ``TJ`` (F, 4) and ``TN`` (F,) of ``byte_tables``, flat and concatenated."""
    F, K = cells.shape
    T = np.zeros((F, 4, 256), np.int64)
    TJ = np.zeros((F, 4), np.int64)
    TN = np.zeros(F, np.int64)
    x = np.arange(256)
    for f in range(F):
        for j in range(4):
            mine = [i for i in range(K) if cells[f, i] >> 3 == j]
            for i in mine:
                T[f, j] += ((x >> (cells[f, i] & 7)) & 1) * pows[f, i]
            if mine:
                TJ[f, TN[f]] = j
                TN[f] += 1
    return np.concatenate([T.reshape(-1), TJ.reshape(-1), TN])


@njit(cache=True)
def byte_tables(eval_mode, sizes):
    """The search's form of a packed layout, read from ``sizes`` (``pack_layout`` writes it):
    ``(T, TJ, TN, bases)`` with ``T[f, j, x]`` the index that feature f's squares in byte j of a 32-square
    set (bit i of ``x`` = square ``8 j + i``) add when the set holds them, ``TJ[f, :TN[f]]`` the bytes
    feature f has squares in, ``bases[f]`` its table's offset. A cell's value is own + 3 opponent + king,
    so a feature's index is ``base + G(own) + 3 G(opponent) + G(kings)`` with ``G`` summed over those
    bytes (``pattern_value``); one-element dummies for the other evaluations."""
    if eval_mode != 2:
        return (np.zeros((1, 4, 256), np.int64), np.zeros((1, 4), np.int64), np.zeros(1, np.int64),
                np.zeros(1, np.int64))
    F = sizes[0]
    o = 2 + 2 * F * sizes[1]
    bases = sizes[o:o + F]
    o += F
    T = sizes[o:o + F * 1024].reshape((F, 4, 256))
    TJ = sizes[o + F * 1024:o + F * 1028].reshape((F, 4))
    TN = sizes[o + F * 1028:o + F * 1029]
    return T, TJ, TN, bases


@njit(cache=True, inline="always")
def pattern_value(b, w, k, t, W, fast):
    """``tanh`` of the active weights' sum, the side to move's value in [-1, 1], straight from the
    bitboards through ``byte_tables``: the indices of ``cells_into``'s board under the layout, the weights
    summed in feature order as ``engine.ntuple.nt_value`` sums them (the same value to the last bit)."""
    T, TJ, TN, bases = fast
    if t == 0:
        own, opp, kk = b, w, k
    else:
        own, opp, kk = reverse32(w), reverse32(b), reverse32(k)
    kings = kk & (own | opp)
    v = 0.0
    for f in range(TN.shape[0]):
        idx = bases[f]
        for q in range(TN[f]):
            j = TJ[f, q]
            sh = 8 * j
            idx += T[f, j, (own >> sh) & 255] + 3 * T[f, j, (opp >> sh) & 255] + T[f, j, (kings >> sh) & 255]
        v += W[idx]
    return np.tanh(v)


@njit(cache=True)
def pattern_values(B, W, K, T, params, sizes):
    """``pattern_value`` of many positions (arrays of b, w, k, t): the search's values of them."""
    fast = byte_tables(2, sizes)
    out = np.empty(B.shape[0], np.float64)
    for j in range(B.shape[0]):
        out[j] = pattern_value(B[j], W[j], K[j], T[j], params, fast)
    return out


# ---- the evaluation object the search takes ---------------------------------------------------
def pack_layout(net: NTupleNetwork) -> np.ndarray:
    """``net``'s layout as one int64 array for the kernels' ``sizes`` argument: F, K, cells, pows, bases, then
    the search's byte tables (``byte_tables``)."""
    cells, pows, bases = net.layout()
    F, K = cells.shape
    return np.ascontiguousarray(np.concatenate([[F, K], cells.reshape(-1), pows.reshape(-1), bases,
                                                _byte_tables(cells, pows)]).astype(np.int64))


def check_network(net: NTupleNetwork, what: str = "checkers patterns") -> None:
    if net.n_cells != N_CELLS or net.n_values != N_VALUES:
        raise TdplayError(f"{what}: the network reads {net.n_cells} cells of {net.n_values} values, "
                          f"not {N_CELLS} of {N_VALUES}")
    if len(net.symmetries) != 1:
        raise TdplayError(f"{what}: checkers patterns have no board symmetry (the identity only), "
                          f"the network lists {len(net.symmetries)}")


class PatternEval:
    """An ``engine.ntuple`` network as the search's evaluation (eval_mode 2): ``params`` are its weights
    (shared, not copied: a learner's updates reach the search), ``sizes`` its packed layout."""

    eval_mode = 2

    def __init__(self, net: NTupleNetwork):
        check_network(net)
        self.network = net
        self.params = net.weights
        self.sizes = pack_layout(net)

    @classmethod
    def zero(cls, tuples: Sequence[Sequence[int]] | None = None) -> "PatternEval":
        return cls(NTupleNetwork(N_CELLS, N_VALUES, tuples if tuples is not None else DEFAULT_TUPLES))

    @classmethod
    def random(cls, scale: float = 0.05, seed: int = 0,
               tuples: Sequence[Sequence[int]] | None = None) -> "PatternEval":
        """Small random weights (benchmarks and tests)."""
        net = NTupleNetwork(N_CELLS, N_VALUES, tuples if tuples is not None else DEFAULT_TUPLES)
        net.weights[:] = np.random.default_rng(seed).normal(0.0, scale, net.size).astype(np.float32)
        return cls(net)

    def value(self, s: Any) -> float:
        """The side to move's value of a ``CheckersState`` (numba)."""
        return float(pattern_values(np.array([s.b], np.int64), np.array([s.w], np.int64), np.array([s.k], np.int64),
                                    np.array([s.turn], np.int64), self.params, self.sizes)[0])


def load_patterns(path: str) -> PatternEval:
    """A checkers pattern model (``engine.ntuple.save_network`` .npz, encoder ``checkers_cells5_v1``)."""
    if not Path(path).is_file():
        raise TdplayError(f"checkers: model file {path!r} not found")
    net, _ = load_network(path, game="checkers", expect_encoder=ENCODER)
    check_network(net, f"checkers: {path!r}")
    return PatternEval(net)


# ---- the slow reference -----------------------------------------------------------------------
def reference_cells(s: Any) -> list[int]:
    """The 32 cells of ``s`` read square by square in plain Python (the definition ``cells_into`` is
    tested against): view square i + 1 is square i + 1 for Black to move, 32 - i for White."""
    out = []
    for i in range(N_CELLS):
        sq = i if s.turn == 0 else 31 - i        # bit index of the real square
        black, white, king = (s.b >> sq) & 1, (s.w >> sq) & 1, (s.k >> sq) & 1
        own, opp = (black, white) if s.turn == 0 else (white, black)
        out.append((2 if king else 1) if own else (4 if king else 3) if opp else 0)
    return out


def reference_value(net: NTupleNetwork, s: Any) -> float:
    """tanh of the active weights' sum, every index computed in Python from ``reference_cells``."""
    cells = reference_cells(s)
    total = 0.0
    for tup, base in zip(net.tuples, net.offsets):
        idx = base + sum(cells[c] * N_VALUES ** i for i, c in enumerate(tup))
        total += float(net.weights[idx])
    return math.tanh(total)
