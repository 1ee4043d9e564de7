"""An exact one-sided bearoff database: every position of up to 15 checkers on one player's six home
points, the distribution of the number of rolls that player needs to bear them all off when playing
to minimise the expected number of rolls, and that expectation.

A position is ``counts``: checkers on points 1..6 (point p is p pips from off), sum <= 15. There are
C(21, 6) = 54,264 of them. Positions are numbered by the combinatorial number system: the counts are
stars and bars, bar j (j = 1..6) sitting at b_j = counts[0] + ... + counts[j-1] + j - 1, and the
index is sum_j C(b_j, j). Since b_6 = checkers + 5, every position of at most N checkers has an index
below C(N + 6, 6): a table built for fewer checkers is a prefix of the full one, same numbering.

Rules (no contact, one side): two dice, doubles play four times; a die bears off a checker from the
point equal to it, or from the highest occupied point when it is larger than that point; otherwise
it moves a checker down by its value. Some die is always playable while checkers remain, so every
die is played until the checkers run out. Each of the 21 rolls chooses, among all distinct
positions it can reach, the one of least expected rolls; equal expectations (within 1e-10) go to the
lowest index, so the stored distribution is that of one fixed, deterministic optimal policy.

Distributions are ``P(n rolls)`` for n = 0..31 (``SLOTS`` = 32). The most rolls any position can
need is 30 (built and checked: slot 30 of 15 checkers on the 6-point is non-zero, slots 31.. of every
position are exactly 0; the build refuses to return a table whose last slot is used). 32 slots keep a
power of two and one spare zero slot. In memory the table is float64. The ``.npz`` file
(``save_bearoff``) keeps each position's span of non-zero entries, float32 by default (about 2.3 MB:
float64 would be 4.7 MB, as the mantissas do not compress); the expectations stay float64. The full
build takes about 1.3 s on one core with numba's kernels cached (about 6 s more the first time, to
compile them), so a missing file costs little: ``bearoff_table()`` builds the table in memory then.

Adding a checker never lowers the expectation (tested), but moving one down can raise it: a gap can
make a die that would have borne a checker off move one instead (8,0,6 on points 1..3 needs 0.30
more rolls than 7,1,6).

    from games.backgammon.bearoff import expected_rolls, p_win_race
    expected_rolls([3, 2, 2, 0, 0, 1]); p_win_race([0, 0, 0, 5, 5, 5], [0, 0, 0, 5, 5, 5])
"""
from __future__ import annotations

import os
from bisect import bisect_right
from dataclasses import dataclass
from math import comb
from typing import Sequence

import numpy as np
from numba import njit

POINTS = 6
MAX_CHECKERS = 15
SLOTS = 32                 # P(n rolls) for n = 0..31; 30 is the most any position needs
VERSION = 1                # of the .npz layout (bump when the file's fields or their meaning change)
TIE = 1e-10                # expectations this close count as equal: the lowest index wins
DATA_FILE = os.path.join(os.path.dirname(os.path.abspath(__file__)), "data", "bearoff_os15.npz")

# binomials C(n, k) for n < 32, k <= 6 (b_j <= MAX_CHECKERS + 5 = 20)
_BINOM = np.array([[comb(n, k) for k in range(POINTS + 1)] for n in range(32)], np.int64)
_COLUMNS = [[comb(n, k) for n in range(32)] for k in range(POINTS + 1)]     # C(., k), rising in n

# the 21 distinct rolls (high, low) and their weights in 36ths
_ROLLS = [(a, b) for a in range(1, 7) for b in range(1, a + 1)]
_ROLL_HI = np.array([a for a, _ in _ROLLS], np.int64)
_ROLL_LO = np.array([b for _, b in _ROLLS], np.int64)
_ROLL_W = np.array([1.0 if a == b else 2.0 for a, b in _ROLLS], np.float64)


def n_positions(max_checkers: int = MAX_CHECKERS) -> int:
    """Number of positions of at most ``max_checkers`` checkers on six points: C(N + 6, 6)."""
    return comb(max_checkers + POINTS, POINTS)


def _check_counts(counts: Sequence[int], max_checkers: int = MAX_CHECKERS) -> list[int]:
    c = [int(x) for x in counts]
    if len(c) != POINTS or any(x < 0 for x in c) or sum(c) > max_checkers:
        raise ValueError(f"a bearoff position is {POINTS} checker counts >= 0 for points 1..6 with at most "
                         f"{max_checkers} checkers in all, got {list(counts)}")
    if any(x != y for x, y in zip(c, counts)):
        raise ValueError(f"checker counts must be whole numbers, got {list(counts)}")
    return c


def position_index(counts: Sequence[int]) -> int:
    """The index of ``counts`` (checkers on points 1..6) in the table (0 = no checkers)."""
    c = _check_counts(counts)
    index, s = 0, 0
    for j in range(POINTS):
        s += c[j]
        index += comb(s + j, j + 1)
    return index


def position_of(index: int) -> list[int]:
    """The counts (points 1..6) of table index ``index``; the inverse of ``position_index``."""
    index = int(index)
    if not 0 <= index < n_positions():
        raise ValueError(f"a bearoff index is 0..{n_positions() - 1}, got {index}")
    bars = [0] * POINTS
    for j in range(POINTS, 0, -1):       # greedy: the largest b_j with C(b_j, j) <= what is left
        b = bisect_right(_COLUMNS[j], index) - 1
        bars[j - 1] = b
        index -= _COLUMNS[j][b]
    sums = [b - j for j, b in enumerate(bars)]
    return [sums[0]] + [sums[j] - sums[j - 1] for j in range(1, POINTS)]


@njit(cache=True)
def _index_of(c, binom):
    index, s = 0, 0
    for j in range(6):
        s += c[j]
        index += binom[s + j, j + 1]
    return index


@njit(cache=True)
def _all_positions(max_checkers, binom):
    """(n_positions, 6) int64: the counts of every index, in index order."""
    out = np.zeros((binom[max_checkers + 6, 6], 6), np.int64)
    c = np.zeros(6, np.int64)
    for c0 in range(max_checkers + 1):
        for c1 in range(max_checkers + 1 - c0):
            for c2 in range(max_checkers + 1 - c0 - c1):
                for c3 in range(max_checkers + 1 - c0 - c1 - c2):
                    for c4 in range(max_checkers + 1 - c0 - c1 - c2 - c3):
                        for c5 in range(max_checkers + 1 - c0 - c1 - c2 - c3 - c4):
                            c[0], c[1], c[2], c[3], c[4], c[5] = c0, c1, c2, c3, c4, c5
                            out[_index_of(c, binom)] = c
    return out


@njit(cache=True)
def _expand(cur, ncur, die, nxt, table, binom, stamp, mark, tmp):
    """Every distinct position one die ``die`` reaches from the ``ncur`` positions in ``cur`` (an
    empty position stays as it is: the dice left over are lost), written to ``nxt``; returns the count."""
    n = 0
    for k in range(ncur):
        p = cur[k]
        high = -1
        for q in range(5, -1, -1):
            if table[p, q] > 0:
                high = q
                break
        if high < 0:
            if stamp[p] != mark:
                stamp[p] = mark
                nxt[n] = p
                n += 1
            continue
        for q in range(6):                 # from point q + 1
            if table[p, q] == 0:
                continue
            to = q + 1 - die               # the point it lands on (0: off)
            if to < 0:
                if q != high:              # a larger die bears off only from the highest point
                    continue
                to = 0
            for r in range(6):
                tmp[r] = table[p, r]
            tmp[q] -= 1
            if to > 0:
                tmp[to - 1] += 1
            i = _index_of(tmp, binom)
            if stamp[i] != mark:
                stamp[i] = mark
                nxt[n] = i
                n += 1
    return n


@njit(cache=True)
def _build(table, order, binom, roll_hi, roll_lo, roll_w, slots):
    """Expected rolls and roll distributions of every position, taken in ``order`` (by pip count:
    every play lowers the pips, so each successor is done first). Returns (expected, dist, most)."""
    npos = table.shape[0]
    expected = np.zeros(npos, np.float64)
    dist = np.zeros((npos, slots), np.float64)
    dist[0, 0] = 1.0
    stamp = np.zeros(npos, np.int64)
    cap = 1296 + 16                        # at most 6 ** 4 sequences of single-checker moves
    a = np.empty(cap, np.int64)
    b = np.empty(cap, np.int64)
    c = np.empty(2 * cap, np.int64)
    d = np.empty(cap, np.int64)
    tmp = np.empty(6, np.int64)
    mark = 0
    most = 0
    for t in range(npos):
        p = order[t]
        if p == 0:
            continue
        e = 0.0
        for r in range(roll_hi.shape[0]):
            hi, lo = roll_hi[r], roll_lo[r]
            a[0] = p
            na = 1
            if hi == lo:
                for _ in range(4):
                    mark += 1
                    nb = _expand(a, na, hi, b, table, binom, stamp, mark, tmp)
                    for k in range(nb):
                        a[k] = b[k]
                    na = nb
                finals, nf = a, na
            else:                          # both orders of the two dice, one set of results
                mark += 1
                nb = _expand(a, 1, hi, b, table, binom, stamp, mark, tmp)
                mark += 1
                nd = _expand(a, 1, lo, d, table, binom, stamp, mark, tmp)
                mark += 1
                nc = _expand(b, nb, lo, c, table, binom, stamp, mark, tmp)
                nc += _expand(d, nd, hi, c[nc:], table, binom, stamp, mark, tmp)
                finals, nf = c, nc
            best_e = expected[finals[0]]
            for k in range(1, nf):
                if expected[finals[k]] < best_e:
                    best_e = expected[finals[k]]
            best = npos
            for k in range(nf):
                if expected[finals[k]] <= best_e + TIE and finals[k] < best:
                    best = finals[k]
            w = roll_w[r]                  # in 36ths: the sums divide by 36 once (1 roll is exactly 1.0)
            e += w * expected[best]
            for n in range(1, slots):
                dist[p, n] += w * dist[best, n - 1]
            if dist[best, slots - 1] != 0.0:
                most = slots                # overflow: refused by the caller
        expected[p] = 1.0 + e / 36.0
        for n in range(slots):
            dist[p, n] /= 36.0
        for n in range(slots - 1, -1, -1):
            if dist[p, n] != 0.0:
                if n > most:
                    most = n
                break
    return expected, dist, most


@dataclass(frozen=True)
class BearoffTable:
    """``expected[i]``: expected rolls of position ``i``; ``dist[i, n]``: P(it needs n rolls)."""
    expected: np.ndarray           # (n_positions,) float64
    dist: np.ndarray               # (n_positions, SLOTS) float64
    max_checkers: int

    def index(self, counts: Sequence[int]) -> int:
        c = _check_counts(counts, self.max_checkers)
        return position_index(c)


def build_bearoff(max_checkers: int = MAX_CHECKERS) -> BearoffTable:
    """Compute the table of every position of at most ``max_checkers`` checkers (15: the full one)."""
    if not 0 <= int(max_checkers) <= MAX_CHECKERS:
        raise ValueError(f"max_checkers is 0..{MAX_CHECKERS}, got {max_checkers}")
    table = _all_positions(int(max_checkers), _BINOM)
    pips = table @ np.arange(1, POINTS + 1)
    order = np.argsort(pips, kind="stable").astype(np.int64)
    expected, dist, most = _build(table, order, _BINOM, _ROLL_HI, _ROLL_LO, _ROLL_W, SLOTS)
    if most >= SLOTS - 1:
        raise RuntimeError(f"a position needs {most} rolls or more: {SLOTS} slots are too few")
    return BearoffTable(expected, dist, int(max_checkers))


def _shuffle(a: np.ndarray) -> np.ndarray:
    """The bytes of ``a`` grouped by their place in each number (exponents together): zlib packs
    them about 10% tighter."""
    return np.ascontiguousarray(a.view(np.uint8).reshape(-1, a.itemsize).T)


def _unshuffle(b: np.ndarray, dtype: type) -> np.ndarray:
    return np.ascontiguousarray(b.T).view(dtype).ravel()


def save_bearoff(path: str, table: BearoffTable | None = None, dtype: type = np.float32) -> str:
    """Write ``table`` (default: a fresh full build) to ``path`` as a compressed ``.npz``.

    Kept per position: the span of roll counts with non-zero probability and those probabilities, in
    ``dtype``. float32 (the default, about 2.3 MB for the full table) rounds each probability to
    about 1e-7 relative; float64 (about 4.7 MB) keeps the table bit for bit. The expectations are
    float64 either way (computed in float64 before any rounding)."""
    t = build_bearoff() if table is None else table
    if np.dtype(dtype) not in (np.float32, np.float64):
        raise ValueError(f"dtype is float32 or float64, got {dtype}")
    nz = t.dist != 0.0
    lo = np.argmax(nz, axis=1).astype(np.uint8)
    hi = (SLOTS - np.argmax(nz[:, ::-1], axis=1)).astype(np.uint8)
    values = np.concatenate([t.dist[i, lo[i]:hi[i]] for i in range(len(lo))]).astype(dtype)
    with open(path, "wb") as f:            # a file object: numpy adds no ".npz" to the name
        np.savez_compressed(f, version=np.int64(VERSION), max_checkers=np.int64(t.max_checkers),
                            slots=np.int64(SLOTS), dtype=np.array(np.dtype(dtype).name), lo=lo, hi=hi,
                            expected=_shuffle(t.expected), values=_shuffle(values))
    return path


def load_bearoff(path: str) -> BearoffTable:
    """Read a table written by ``save_bearoff``; a file of another layout version is refused."""
    with np.load(path) as f:
        version = int(f["version"]) if "version" in f.files else None
        if version != VERSION:
            raise ValueError(f"{path}: bearoff file version {version}, this code reads version {VERSION}")
        n, slots, dtype = int(f["max_checkers"]), int(f["slots"]), np.dtype(str(f["dtype"]))
        lo, hi = f["lo"].astype(np.int64), f["hi"].astype(np.int64)
        expected, values = _unshuffle(f["expected"], np.float64), _unshuffle(f["values"], dtype)
    if slots != SLOTS or len(expected) != n_positions(n) or len(lo) != len(expected) \
            or int((hi - lo).sum()) != len(values):
        raise ValueError(f"{path}: not a consistent bearoff table")
    dist = np.zeros((len(expected), SLOTS), np.float64)
    starts = np.cumsum(hi - lo) - (hi - lo)
    for i in range(len(expected)):
        dist[i, lo[i]:hi[i]] = values[starts[i]:starts[i] + hi[i] - lo[i]]
    return BearoffTable(expected, dist, n)


_CACHED: BearoffTable | None = None


def bearoff_table() -> BearoffTable:
    """The full table, once per process: read from ``data/bearoff_os15.npz`` next to this module if
    that file exists, else built in memory (nothing is written)."""
    global _CACHED
    if _CACHED is None:
        t = load_bearoff(DATA_FILE) if os.path.exists(DATA_FILE) else build_bearoff()
        if t.max_checkers != MAX_CHECKERS:
            raise ValueError(f"{DATA_FILE}: a table of {t.max_checkers} checkers, not {MAX_CHECKERS}")
        _CACHED = t
    return _CACHED


def expected_rolls(counts: Sequence[int], table: BearoffTable | None = None) -> float:
    """Expected number of rolls to bear off ``counts`` (points 1..6) playing to minimise it."""
    t = bearoff_table() if table is None else table
    return float(t.expected[t.index(counts)])


def roll_distribution(counts: Sequence[int], table: BearoffTable | None = None) -> np.ndarray:
    """P(bearing ``counts`` off takes n rolls), n = 0..SLOTS-1 (a copy)."""
    t = bearoff_table() if table is None else table
    return t.dist[t.index(counts)].copy()


def p_win_race(me_counts: Sequence[int], opp_counts: Sequence[int], table: BearoffTable | None = None) -> float:
    """P(the side on roll, ``me``, bears off first), each side playing its own one-sided optimum
    (least expected rolls; the standard one-sided approximation, not the play that maximises the
    win chance). Me rolls first, so me wins when it needs no more rolls than the opponent:
    P = sum_n P(me needs n) * P(opp needs >= n)."""
    t = bearoff_table() if table is None else table
    i, j = t.index(me_counts), t.index(opp_counts)
    if i == 0 or j == 0:                               # someone is already off: exact, no rounding
        return 1.0 if i == 0 else 0.0
    opp_at_least = np.cumsum(t.dist[j, ::-1])[::-1]    # P(opp needs >= n)
    return float(min(1.0, max(0.0, np.dot(t.dist[i], opp_at_least))))
