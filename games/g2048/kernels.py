"""2048 bitboards: a 4x4 board is one unsigned 64-bit integer, 4 bits (an exponent) per cell.

Layout
    cell ``i = 4*row + col`` (row-major, cell 0 top-left) lives in bits ``4*i .. 4*i+3``, so row
    ``r`` is the 16-bit word ``(board >> 16*r) & 0xFFFF`` with its leftmost cell in the low nibble.
    A nibble ``e`` is the tile ``2**e``; ``0`` is an empty cell. The text form (``board_to_hex``) is
    the 16 exponents as hex digits, cell 0 first — i.e. *not* the integer written in hex.

Moves
    ``UP, RIGHT, DOWN, LEFT = 0, 1, 2, 3`` (the same action ids as OpenSpiel's ``2048``). Every tile
    slides as far as it can; two equal tiles that meet merge into one, each tile merges at most once
    per move, and merges resolve from the far side (the side moved towards): ``2 2 2 .`` moved left
    gives ``4 2 . .``. The reward of a move is the sum of the tiles created by merges. A move that
    changes nothing is illegal.

The cap
    Exponents are 4 bits, so the largest tile is ``2**15 = 32768``. **Two 32768 tiles do not merge**:
    they behave like two different tiles (a row ``32768 32768 . .`` moved left is unchanged, hence that
    move is illegal unless something else moves). The board therefore never overflows; nothing else
    changes near the cap. (A real game reaching two 32768 tiles is far beyond any known agent.)

Kernels
    The row tables hold, for all 65,536 rows, the row after a left and a right slide and the reward of
    each; columns are handled by transposing the board. All kernels take the tables ``tbl`` (shape
    ``(4, 65536)``, uint64: left row, right row, left reward, right reward) as an argument, so compiled
    code never freezes a global array.

Random numbers
    Spawns (and the random player's moves) draw from the kernels' own generator, whose state is a
    one-element uint64 array made by ``rng_state(seed)`` and handed to ``new_board``/``spawn``: splitmix64
    (Steele, Lea & Flood 2014; 64-bit state, passes BigCrush), one draw a spawn. Its high 32 bits pick the
    empty cell by a multiply-shift (``(hi * n) >> 32``: every cell within 2**-32 of 1/n), its low 32 bits
    the tile (a 2 when below ``round(0.9 * 2**32)``). Numba's ``np.random`` took two MT19937 draws a spawn
    through calls it does not inline: 3-4% of a training kernel, 5-8% with the rest of the spawn. Every
    kernel seeds its own state from its ``seed`` argument, so a run's games depend on the seed only, and
    two threads (``workers=2``) never share one.
"""
from __future__ import annotations

import numpy as np
from numba import njit

UP, RIGHT, DOWN, LEFT = 0, 1, 2, 3
MOVE_NAMES = ("up", "right", "down", "left")
MAX_EXP = 15
P_TWO = 0.9  # probability that a spawned tile is a 2 (exponent 1); otherwise a 4 (exponent 2)

_U0 = np.uint64(0)
_U4 = np.uint64(4)
_GOLDEN = np.uint64(0x9E3779B97F4A7C15)
_MIX1 = np.uint64(0xBF58476D1CE4E5B9)
_MIX2 = np.uint64(0x94D049BB133111EB)
_LOW32 = np.uint64(0xFFFFFFFF)
_TWO_BELOW = np.uint64(round(P_TWO * 2 ** 32))   # a spawn is a 2 when the low 32 bits are below this
_U15 = np.uint64(15)
_U16 = np.uint64(16)
_ROW = np.uint64(0xFFFF)
_T1 = np.uint64(0xF0F00F0FF0F00F0F)
_T2 = np.uint64(0x0000F0F00000F0F0)
_T3 = np.uint64(0x0F0F00000F0F0000)
_T4 = np.uint64(0xFF00FF0000FF00FF)
_T5 = np.uint64(0x00FF00FF00000000)
_T6 = np.uint64(0x00000000FF00FF00)
_S12 = np.uint64(12)
_S24 = np.uint64(24)


# ---------------------------------------------------------------------------------------------
# row tables
# ---------------------------------------------------------------------------------------------
@njit(cache=True)
def _slide_left(t):
    """Slide the 4 exponents in ``t`` (index 0 = the side moved towards) in place; return the reward."""
    out = np.zeros(4, np.int64)
    n = 0
    reward = 0
    i = 0
    # compact the non-empty cells, merging a pair as soon as it is found (far side first)
    vals = np.zeros(4, np.int64)
    m = 0
    for j in range(4):
        if t[j] != 0:
            vals[m] = t[j]
            m += 1
    while i < m:
        if i + 1 < m and vals[i] == vals[i + 1] and vals[i] < MAX_EXP:
            out[n] = vals[i] + 1
            reward += 1 << (vals[i] + 1)
            i += 2
        else:
            out[n] = vals[i]
            i += 1
        n += 1
    for j in range(4):
        t[j] = out[j]
    return reward


@njit(cache=True)
def build_tables():
    """The (4, 65536) uint64 table: left result, right result, left reward, right reward per row."""
    tbl = np.zeros((4, 65536), np.uint64)
    t = np.zeros(4, np.int64)
    for row in range(65536):
        for j in range(4):
            t[j] = (row >> (4 * j)) & 15
        r = _slide_left(t)
        res = 0
        for j in range(4):
            res |= t[j] << (4 * j)
        tbl[0, row] = res
        tbl[2, row] = r
        for j in range(4):  # mirrored: index 0 is the rightmost cell
            t[j] = (row >> (4 * (3 - j))) & 15
        r = _slide_left(t)
        res = 0
        for j in range(4):
            res |= t[j] << (4 * (3 - j))
        tbl[1, row] = res
        tbl[3, row] = r
    return tbl


TABLES = build_tables()


# ---------------------------------------------------------------------------------------------
# board kernels (all boards are uint64)
# ---------------------------------------------------------------------------------------------
@njit(cache=True, inline="always")
def transpose(b):
    """Mirror the board in its main diagonal: cell (r, c) goes to (c, r)."""
    a = (b & _T1) | ((b & _T2) << _S12) | ((b & _T3) >> _S12)
    return (a & _T4) | ((a & _T5) >> _S24) | ((a & _T6) << _S24)


_H1 = np.uint64(0x000F000F000F000F)
_H2 = np.uint64(0x00F000F000F000F0)
_H3 = np.uint64(0x0F000F000F000F00)
_H4 = np.uint64(0xF000F000F000F000)
_V1 = np.uint64(0x000000000000FFFF)
_V2 = np.uint64(0x00000000FFFF0000)
_V3 = np.uint64(0x0000FFFF00000000)
_V4 = np.uint64(0xFFFF000000000000)
_S4 = np.uint64(4)
_S12 = np.uint64(12)
_S16 = np.uint64(16)
_S48 = np.uint64(48)


@njit(cache=True, inline="always")
def mirror_cols(b):
    return ((b & _H1) << _S12) | ((b & _H2) << _S4) | ((b & _H3) >> _S4) | ((b & _H4) >> _S12)


@njit(cache=True, inline="always")
def mirror_rows(b):
    return ((b & _V1) << _S48) | ((b & _V2) << _S16) | ((b & _V3) >> _S16) | ((b & _V4) >> _S48)


@njit(cache=True, inline="always")
def _rows(b, tbl, k):
    res = _U0
    rew = np.uint64(0)
    for r in range(4):
        sh = np.uint64(16 * r)
        row = (b >> sh) & _ROW
        res |= tbl[k, row] << sh
        rew += tbl[k + 2, row]
    return res, rew


@njit(cache=True, inline="always")
def move(b, d, tbl):
    """``(afterstate, reward)`` of sliding ``b`` in direction ``d``; afterstate == b if illegal."""
    if d == LEFT:
        res, rew = _rows(b, tbl, 0)
        return res, np.int64(rew)
    if d == RIGHT:
        res, rew = _rows(b, tbl, 1)
        return res, np.int64(rew)
    t = transpose(b)
    if d == UP:
        res, rew = _rows(t, tbl, 0)
    else:
        res, rew = _rows(t, tbl, 1)
    return transpose(res), np.int64(rew)


@njit(cache=True)
def legal_mask(b, tbl):
    """Bit d set iff direction d changes the board."""
    m = 0
    for d in range(4):
        a, _ = move(b, d, tbl)
        if a != b:
            m |= 1 << d
    return m


@njit(cache=True, inline="always")
def count_empty(b):
    n = 0
    for i in range(16):
        if ((b >> np.uint64(4 * i)) & _U15) == _U0:
            n += 1
    return n


@njit(cache=True, inline="always")
def max_exp(b):
    m = np.uint64(0)
    for i in range(16):
        v = (b >> np.uint64(4 * i)) & _U15
        if v > m:
            m = v
    return np.int64(m)


@njit(cache=True, inline="always")
def stage_of(SB, b):
    """The stage of board ``b`` on a multi-stage net: how many of the boundary exponents ``SB`` (increasing)
    its largest exponent reaches."""
    e = max_exp(b)
    s = 0
    for i in range(SB.shape[0]):
        if e >= SB[i]:
            s += 1
    return s


@njit(cache=True, inline="always")
def place(b, k, e):
    """Put exponent ``e`` into the ``k``-th empty cell (counting from cell 0)."""
    for i in range(16):
        sh = np.uint64(4 * i)
        if ((b >> sh) & _U15) == _U0:
            if k == 0:
                return b | (np.uint64(e) << sh)
            k -= 1
    return b


@njit(cache=True, inline="always")
def _mix(z):
    z = (z ^ (z >> np.uint64(30))) * _MIX1
    z = (z ^ (z >> np.uint64(27))) * _MIX2
    return z ^ (z >> np.uint64(31))


@njit(cache=True)
def rng_state(seed):
    """A fresh generator state for ``seed`` (see the module docstring): a one-element uint64 array."""
    st = np.empty(1, np.uint64)
    st[0] = _mix(np.uint64(seed) + _GOLDEN)
    return st


@njit(cache=True, inline="always")
def rng_next(st):
    """The next 64 random bits of state ``st`` (splitmix64), advancing it."""
    s = st[0] + _GOLDEN
    st[0] = s
    return _mix(s)


@njit(cache=True, inline="always")
def _below(z, n):
    """An integer in [0, n) (n < 2**32) from the high 32 bits of the draw ``z``: (high * n) >> 32."""
    return np.int64(((z >> np.uint64(32)) * np.uint64(n)) >> np.uint64(32))


@njit(cache=True, inline="always")
def rng_below(st, n):
    """A uniform integer in [0, n) (n < 2**32) from one draw."""
    return _below(rng_next(st), n)


@njit(cache=True, inline="always")
def spawn(b, st):
    """Spawn a tile from generator state ``st``: a uniform empty cell, a 2 w.p. 0.9, else a 4."""
    n = count_empty(b)
    if n == 0:
        return b
    z = rng_next(st)       # one draw: its high bits pick the cell, its low bits the tile
    e = 1 if (z & _LOW32) < _TWO_BELOW else 2
    return place(b, _below(z, n), e)


@njit(cache=True)
def new_board(st):
    return spawn(spawn(_U0, st), st)


@njit(cache=True)
def move_many(boards, dirs, tbl, out_after, out_reward):
    """Vectorised ``move`` (used by tests and the bench)."""
    for i in range(boards.shape[0]):
        a, r = move(boards[i], dirs[i], tbl)
        out_after[i] = a
        out_reward[i] = r


@njit(cache=True)
def random_games_kernel(n, seed, tbl):
    """Play ``n`` uniformly random games; return (total moves, sum of scores). Bench of the raw kernels."""
    st = rng_state(seed)
    moves = 0
    total = 0
    for _ in range(n):
        b = new_board(st)
        while True:
            m = legal_mask(b, tbl)
            if m == 0:
                break
            k = rng_below(st, 4)
            while not (m >> k) & 1:
                k = (k + 1) & 3
            a, r = move(b, k, tbl)
            total += r
            moves += 1
            b = spawn(a, st)
    return moves, total


@njit(cache=True)
def random_boards_kernel(n, seed, tbl):
    """``n`` boards visited by random play (decision nodes), for tests and benches."""
    st = rng_state(seed)
    out = np.zeros(n, np.uint64)
    i = 0
    while i < n:
        b = new_board(st)
        while i < n:
            out[i] = b
            i += 1
            m = legal_mask(b, tbl)
            if m == 0:
                break
            k = rng_below(st, 4)
            while not (m >> k) & 1:
                k = (k + 1) & 3
            a, _ = move(b, k, tbl)
            b = spawn(a, st)
    return out


# ---------------------------------------------------------------------------------------------
# Python-level helpers (boards as Python ints)
# ---------------------------------------------------------------------------------------------
@njit(cache=True)
def _move_py(b, d, tbl):
    return move(b, d, tbl)


@njit(cache=True)
def _legal_py(b, tbl):
    return legal_mask(b, tbl)


def move_int(board: int, d: int) -> tuple[int, int]:
    a, r = _move_py(np.uint64(board), d, TABLES)
    return int(a), int(r)


def legal_mask_int(board: int) -> int:
    return int(_legal_py(np.uint64(board), TABLES))


def cells(board: int) -> list[int]:
    """The 16 exponents, cell 0 (top-left) first."""
    return [(board >> (4 * i)) & 15 for i in range(16)]


def from_cells(exps) -> int:
    b = 0
    for i, e in enumerate(exps):
        b |= int(e) << (4 * i)
    return b


def board_to_hex(board: int) -> str:
    return "".join("0123456789abcdef"[e] for e in cells(board))


def hex_to_board(text: str) -> int:
    return from_cells(int(ch, 16) for ch in text)
