"""N-tuple networks over any board of small-integer cells, with weights shared over its symmetries.

A board is a 1-D array of ``n_cells`` cells, each an integer in ``0 .. n_values-1`` (3 for a board of
empty / own / opponent's pieces seen from the side to move, 16 for 2048's tile exponents). A network is
a list of *tuples* (lists of cell indices) and a symmetry group given as cell permutations, identity
first (``square_symmetries(R)`` gives the 8 of an R x R board).

Conventions, stated once:

- A symmetry ``g`` is a list with ``g[c]`` = the cell read in place of cell ``c``: the image of board
  ``b`` is ``b'[c] = b[g[c]]``. Tuple ``t`` under ``g`` reads the cells ``[g[c] for c in t]``.
- Every tuple is expanded into its ``|G|`` images, duplicates kept (a tuple that a symmetry maps onto
  itself reads the same weight twice), so each tuple has exactly ``|G|`` features and every board
  activates ``F = |G| * P`` features (TDL2048's choice: the update is then the same size for every board).
- Features are ordered image-major: feature ``f = k * P + p`` is tuple ``p`` read through symmetry
  ``k``. All images of tuple ``p`` share one float32 table of ``n_values ** len(t)`` entries; the
  tables are concatenated in tuple order into one flat weight array.
- The index of a feature in its table is ``sum(cell_value_i * n_values ** i)`` over the tuple's cells in
  the order written (for 2048's 16 values: ``exponent << 4 * i``).
- ``V(b) = sum of the F active weights``, summed in float64 in feature order, the order the sparse rules
  of ``training.td_core`` use, so a learner that calls them agrees with ``nt_value`` to the last bit.

The learners live in ``training`` (``training.ntuple_learner``: TD(0), TD(λ), TC over afterstates,
from the one TD core); a game describes itself to them with an ``NTupleBoard`` defined here, so that
games import only the engine.
"""
from __future__ import annotations

import json
import os
import zipfile
from dataclasses import dataclass, field
from typing import Any, Callable, Sequence

import numpy as np
from numba import njit

from engine.files import atomic_write
from engine.game import TERMINAL, TdplayError
from engine.sparse import all_finite, pack_sparse, unpack_sparse

FORMAT = "tdplay-ntuple-net"
VERSION = 1


# ---- symmetry groups ------------------------------------------------------------------------
def square_symmetries(size: int) -> list[list[int]]:
    """The 8 symmetries of a ``size`` x ``size`` board (row-major cells), identity first: for transpose in
    (no, yes), for row flip in (no, yes), for column flip in (no, yes) -- 2048's image order."""
    maps = []
    for tr in (False, True):
        for flip_r in (False, True):
            for flip_c in (False, True):
                m = []
                for cell in range(size * size):
                    r, c = divmod(cell, size)
                    if tr:
                        r, c = c, r
                    if flip_r:
                        r = size - 1 - r
                    if flip_c:
                        c = size - 1 - c
                    m.append(size * r + c)
                maps.append(m)
    return maps


def apply_symmetry(board: Sequence[int], g: Sequence[int]) -> np.ndarray:
    """The image ``b'[c] = b[g[c]]`` of a board under symmetry ``g``."""
    return np.asarray(board)[np.asarray(g, np.int64)]


def check_group(symmetries: Sequence[Sequence[int]], n_cells: int) -> list[list[int]]:
    """The symmetries as lists, checked: permutations of the cells, identity first, closed under
    composition (otherwise the shared weights would not give a symmetric value)."""
    gs = [list(map(int, g)) for g in symmetries]
    if not gs or gs[0] != list(range(n_cells)):
        raise TdplayError("n-tuple symmetries: the first must be the identity")
    for g in gs:
        if sorted(g) != list(range(n_cells)):
            raise TdplayError(f"n-tuple symmetry {g} is not a permutation of the {n_cells} cells")
    seen = {tuple(g) for g in gs}
    if len(seen) != len(gs):
        raise TdplayError("n-tuple symmetries: a permutation is listed twice")
    for a in gs:
        for b in gs:
            if tuple(a[b[c]] for c in range(n_cells)) not in seen:
                raise TdplayError("n-tuple symmetries are not a group (not closed under composition)")
    return gs


def parse_tuples(spec: Any, presets: dict[str, Any] | None = None) -> list[list[int]]:
    """Tuples from a preset name, a text such as ``"0,1,2,3 8,9,10,11"`` (cells by commas, tuples by
    spaces or ``/``) or a list of cell lists."""
    if isinstance(spec, str):
        text = spec.strip()
        if presets and text in presets:
            return parse_tuples(presets[text])
        toks = text.replace("/", " ").split()
        try:
            return [[int(c) for c in tok.split(",") if c] for tok in toks]
        except ValueError:
            known = f"; presets: {', '.join(presets)}" if presets else ""
            raise TdplayError(f"bad n-tuple spec {spec!r}: cells are integers, 0,1,2 8,9,10{known}") from None
    return [[int(c) for c in t] for t in spec]


def tuples_text(tuples: Sequence[Sequence[int]]) -> str:
    """The text form ``parse_tuples`` reads back."""
    return " ".join(",".join(str(c) for c in t) for t in tuples)


# ---- kernels --------------------------------------------------------------------------------
# L = (cells (F, K) int64, pows (F, K) int64, bases (F,) int64): feature f reads board[cells[f, i]] with
# weight pows[f, i] = n_values**i (0 past the tuple's end, where cells is 0), plus its table's base.
@njit(cache=True, inline="always")
def nt_indices_at(L, board, out, o):
    """The F flat weight indices of ``board``'s active features into ``out[o:o + F]`` (feature order)."""
    cells, pows, bases = L
    for f in range(cells.shape[0]):
        idx = bases[f]
        for i in range(cells.shape[1]):
            idx += np.int64(board[cells[f, i]]) * pows[f, i]
        out[o + f] = idx


@njit(cache=True)
def nt_indices(L, board, out):
    """The F flat weight indices of ``board``'s active features into ``out`` (feature order)."""
    nt_indices_at(L, board, out, 0)


@njit(cache=True)
def nt_value(W, L, board):
    """V(board): the F active weights summed in float64 in feature order."""
    cells, pows, bases = L
    v = 0.0
    for f in range(cells.shape[0]):
        idx = bases[f]
        for i in range(cells.shape[1]):
            idx += np.int64(board[cells[f, i]]) * pows[f, i]
        v += W[idx]
    return v


@njit(cache=True)
def nt_value_batch(W, L, boards):
    """V of every row of ``boards`` (n, n_cells)."""
    out = np.empty(boards.shape[0], np.float64)
    for j in range(boards.shape[0]):
        out[j] = nt_value(W, L, boards[j])
    return out


@njit(cache=True)
def nt_indices_batch(L, boards):
    """The (n, F) active feature indices of every row of ``boards``."""
    out = np.empty((boards.shape[0], L[0].shape[0]), np.int64)
    for j in range(boards.shape[0]):
        nt_indices_at(L, boards[j], out[j], 0)
    return out


@njit(cache=True)
def nt_add_batch(W, L, boards, steps):
    """Add ``steps[j]`` (per feature, rounded to float32) to every active weight of board j, in order."""
    idx = np.empty(L[0].shape[0], np.int64)
    for j in range(boards.shape[0]):
        nt_indices_at(L, boards[j], idx, 0)
        s = np.float32(steps[j])
        for f in range(idx.shape[0]):
            W[idx[f]] += s


# ---- the network ----------------------------------------------------------------------------
class NTupleNetwork:
    """Tuples over a board of ``n_cells`` cells with ``n_values`` values each, expanded over a symmetry
    group, plus one flat float32 weight array (the tables of the tuples concatenated)."""

    def __init__(self, n_cells: int, n_values: int, tuples: Sequence[Sequence[int]],
                 symmetries: Sequence[Sequence[int]] | None = None, weights: np.ndarray | None = None):
        self.n_cells, self.n_values = int(n_cells), int(n_values)
        if self.n_cells < 1 or self.n_values < 2:
            raise TdplayError(f"an n-tuple board needs >= 1 cell and >= 2 values, got {n_cells}, {n_values}")
        self.tuples = [list(map(int, t)) for t in tuples]
        if not self.tuples:
            raise TdplayError("an n-tuple network needs at least one tuple")
        for t in self.tuples:
            if not t or len(set(t)) != len(t) or not all(0 <= c < self.n_cells for c in t):
                raise TdplayError(f"bad n-tuple {t}: distinct cells in 0..{self.n_cells - 1}")
            if self.n_values ** len(t) > 2**31:
                raise TdplayError(f"n-tuple {t}: {self.n_values}^{len(t)} weights is too many for one table")
        self.symmetries = check_group(symmetries if symmetries is not None else [list(range(self.n_cells))],
                                      self.n_cells)
        self.offsets = []
        base = 0
        for t in self.tuples:
            self.offsets.append(base)
            base += self.n_values ** len(t)
        self.size = base
        P, G = len(self.tuples), len(self.symmetries)
        K = max(len(t) for t in self.tuples)
        self.num_features = P * G
        cells = np.zeros((P * G, K), np.int64)
        pows = np.zeros((P * G, K), np.int64)
        bases = np.zeros(P * G, np.int64)
        for k, g in enumerate(self.symmetries):
            for p, t in enumerate(self.tuples):
                f = k * P + p
                bases[f] = self.offsets[p]
                for i, c in enumerate(t):
                    cells[f, i] = g[c]
                    pows[f, i] = self.n_values ** i
        self._layout = (cells, pows, bases)
        if weights is None:
            weights = np.zeros(self.size, np.float32)
        weights = np.ascontiguousarray(weights, dtype=np.float32)
        if weights.shape != (self.size,):
            raise TdplayError(f"n-tuple weights have shape {weights.shape}, the tuples need ({self.size},)")
        self.weights = weights

    def layout(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The tuple ``L`` every kernel takes after the weights: (cells, pows, bases)."""
        return self._layout

    def kernel_args(self) -> tuple[np.ndarray, tuple[np.ndarray, np.ndarray, np.ndarray]]:
        return self.weights, self._layout

    def feature_cells(self) -> list[list[int]]:
        """The cells each of the F features reads, in feature order (image-major)."""
        cells, pows, _ = self._layout
        return [[int(c) for c, w in zip(cells[f], pows[f]) if w] for f in range(self.num_features)]

    def _board(self, board: Any) -> np.ndarray:
        b = np.ascontiguousarray(board, dtype=np.int8).reshape(-1)
        if b.shape[0] != self.n_cells:
            raise TdplayError(f"n-tuple board has {b.shape[0]} cells, the network reads {self.n_cells}")
        return b

    def indices(self, board: Any) -> np.ndarray:
        out = np.empty(self.num_features, np.int64)
        nt_indices(self._layout, self._board(board), out)
        return out

    def value(self, board: Any) -> float:
        return float(nt_value(self.weights, self._layout, self._board(board)))

    def values(self, boards: Any) -> np.ndarray:
        b = np.ascontiguousarray(boards, dtype=np.int8).reshape(-1, self.n_cells)
        return nt_value_batch(self.weights, self._layout, b)

    def update(self, board: Any, delta: float, alpha: float) -> None:
        """Move V(board) by ``alpha * delta`` split over the F active weights (each listing once)."""
        nt_add_batch(self.weights, self._layout, self._board(board)[None, :],
                     np.array([alpha * delta / self.num_features], np.float64))

    def reference_indices(self, board: Any) -> list[int]:
        """Pure-Python active features in feature order: every tuple read through each symmetry."""
        b = [int(x) for x in np.asarray(board).reshape(-1)]
        out = []
        for g in self.symmetries:
            for t, base in zip(self.tuples, self.offsets):
                out.append(base + sum(b[g[c]] * self.n_values ** i for i, c in enumerate(t)))
        return out

    def describe(self) -> dict[str, Any]:
        """What defines the layout (saved in model files and checked on load)."""
        return {"n_cells": self.n_cells, "n_values": self.n_values, "tuples": self.tuples,
                "symmetries": self.symmetries, "size": int(self.size)}


# ---- model files ----------------------------------------------------------------------------
def save_network(path: str, net: NTupleNetwork, *, game: str, encoder: str,
                 config: dict[str, Any] | None = None, extra: dict[str, Any] | None = None) -> None:
    """Write ``net`` as an ``.npz`` archive: the float32 weights, stored sparse without loss
    (``engine.sparse``: ``weight_mask`` and ``weight_values``, the untouched weights' value as
    ``meta["fill"]``; files written before hold ``weights`` whole and still load), and ``meta`` (UTF-8
    JSON as uint8: format, version, game, encoder, the layout of ``describe()``, config); atomic, never pickled."""
    fill, mask, values = pack_sparse(net.weights)
    meta = {"format": FORMAT, "version": VERSION, "game": game, "encoder": encoder, **net.describe(),
            "config": config or {}, **(extra or {}), "fill": fill}
    blob = np.frombuffer(json.dumps(meta, sort_keys=True).encode("utf-8"), dtype=np.uint8)
    with atomic_write(path) as f:   # a file object keeps numpy from appending ".npz"
        np.savez(f, weight_mask=mask, weight_values=values, meta=blob)


def load_network(path: str, *, game: str | None = None,
                 expect_encoder: str | None = None) -> tuple[NTupleNetwork, dict[str, Any]]:
    """The network a ``save_network`` file holds and its metadata; a foreign, truncated or mismatched
    file (another game, another encoder) is refused with one line."""
    path = os.fspath(path)
    if not os.path.isfile(path) or not zipfile.is_zipfile(path):
        raise TdplayError(f"{path!r} is not an n-tuple model file (missing, or not an .npz archive)")
    try:
        z = np.load(path, allow_pickle=False)
        meta = json.loads(bytes(z["meta"]).decode("utf-8"))
        if "weight_mask" in z.files:
            fill, size = (meta.get("fill"), meta.get("size")) if isinstance(meta, dict) else (None, None)
            if not isinstance(fill, (int, float)) or not np.isfinite(fill) or not isinstance(size, int):
                raise ValueError("bad fill value or size")
            values = z["weight_values"]
            finite = values.dtype == np.float32 and all_finite(values)    # the fill is checked above
            w = unpack_sparse(z["weight_mask"], values, float(fill), size)
        else:
            w = z["weights"]
            finite = w.dtype == np.float32 and all_finite(w)
    except (OSError, ValueError, KeyError, zipfile.BadZipFile, EOFError, UnicodeDecodeError) as e:
        raise TdplayError(f"{path!r} is not a readable n-tuple model file ({type(e).__name__})") from None
    if not isinstance(meta, dict) or meta.get("format") != FORMAT or meta.get("version") != VERSION:
        raise TdplayError(f"{path!r} is not a {FORMAT} v{VERSION} file")
    if game is not None and meta.get("game") != game:
        raise TdplayError(f"{path!r} is a model for {meta.get('game')!r}, not {game}")
    if expect_encoder is not None and meta.get("encoder") != expect_encoder:
        raise TdplayError(f"{path!r} uses features {meta.get('encoder')!r}, expected {expect_encoder!r}")
    if w.dtype != np.float32 or w.ndim != 1 or not finite:
        raise TdplayError(f"{path!r}: weights must be a finite 1-D float32 array")
    try:
        net = NTupleNetwork(meta["n_cells"], meta["n_values"], meta["tuples"], meta["symmetries"], weights=w)
    except (KeyError, TypeError) as e:
        raise TdplayError(f"{path!r}: incomplete n-tuple metadata ({e})") from None
    return net, meta


# ---- what a board game hands the general learner ---------------------------------------------
@dataclass(frozen=True)
class NTupleBoard:
    """A deterministic board game as the general n-tuple learner (``training.ntuple_learner``) sees it.

    Positions are cell arrays (int8, ``n_cells``) in the view of the side to move. ``expand`` is a numba
    kernel ``expand(cells, kids, rewards, done) -> n`` that writes the n legal afterstates of ``cells``
    (one per full move, a forced pass included; in a fixed move order) into ``kids[:n]`` -- each in the
    view of the side to move *there* -- with the mover's reward of each move in ``rewards[:n]`` (the
    final result from the mover's view where the move ends the game) and ``done[:n]`` true where it
    does; n = 0 only for a terminal position. ``gamma`` is -1 for two players who alternate in a
    zero-sum game (a value in one side's view is minus the other's) and 1 for one player.

    ``encode`` (optional) maps a ``Game`` state to its cells, so the slow Python path and agents can
    play through the Game protocol; ``initial`` holds the start position(s) (one row each; an episode
    starts from a random row when there are several). ``settings`` are the game's own defaults of the
    learner's ``--set`` settings (``alpha``, ``lam`` ... found best for it; ``--set`` overrides them) and
    ``train`` its run defaults (``games``, ``eval_every``, ``eval_opponent`` ...; the command line's
    options override them), so ``tdplay train GAME`` alone trains the game's recipe."""

    name: str                           # versioned feature-set name, e.g. "<game>_cells_v1"
    n_cells: int
    n_values: int
    symmetries: list[list[int]]
    initial: np.ndarray                 # (n_cells,) or (starts, n_cells) int8
    expand: Any                         # numba kernel, see above
    max_moves: int                      # the most afterstates a position can have
    max_length: int                     # the most moves a game can last
    tuples: list[list[int]] = field(default_factory=list)   # default tuples
    presets: dict[str, Any] = field(default_factory=dict)   # named tuple sets
    encode: Callable[[Any], np.ndarray] | None = None
    gamma: float = -1.0
    settings: dict[str, Any] = field(default_factory=dict)   # the game's defaults of the learner's settings
    train: dict[str, Any] = field(default_factory=dict)      # its run defaults (games, eval_opponent, ...)

    def starts(self) -> np.ndarray:
        return np.ascontiguousarray(np.asarray(self.initial, np.int8).reshape(-1, self.n_cells))

    def network(self, tuples: Any = None) -> NTupleNetwork:
        """A zero network over this board with ``tuples`` (a preset name, text or list; default tuples)."""
        spec = self.tuples if tuples is None or tuples == "" else tuples
        return NTupleNetwork(self.n_cells, self.n_values, parse_tuples(spec, self.presets), self.symmetries)


class NTupleAgent:
    """Greedy on afterstates through the Game protocol: the move maximising the mover's
    ``reward + V`` (V from the board's ``encode``, negated where the other side moves next; the outcome
    in the mover's view where the move ends the game, as the learner's ``expand`` rewards are); ties
    to the first legal move. For deterministic games (no chance nodes after a move)."""

    name = "ntuple"

    def __init__(self, net: NTupleNetwork, encode: Callable[[Any], np.ndarray]):
        self.net, self.encode = net, encode

    def reset(self, game: Any, player: int, rng: np.random.Generator) -> None:
        self.game, self.player, self.rng = game, player, rng

    def scores(self, state: Any) -> list[tuple[Any, float]]:
        """(move, the mover's value of its afterstate) for every legal move, in move order."""
        g = self.game
        mover = g.current_player(state)
        out = []
        for m in g.legal_moves(state):
            a = g.afterstate(state, m, check=False)
            nxt = g.current_player(a)
            if nxt == TERMINAL:
                q = float(g.outcome(a).returns[mover])
            else:
                v = self.net.value(self.encode(a))
                q = g.move_reward(state, m) + (v if nxt == mover else -v)
            out.append((m, q))
        return out

    def act(self, state: Any) -> Any:
        best, best_q = None, -np.inf
        for m, q in self.scores(state):
            if q > best_q:
                best, best_q = m, q
        return best
