"""Bitboard tables and numba kernels for English draughts.

Board geometry (standard diagram, Black at the top):

    row 0:  .  1  .  2  .  3  .  4        bit i  <->  square i + 1
    row 1:  5  .  6  .  7  .  8  .
    ...
    row 7: 29  . 30  . 31  . 32  .

Square s (0-based) lies in row r = s // 4; even rows use columns 1, 3, 5, 7 and odd rows columns
0, 2, 4, 6.  Black (player 0) men move "down" (towards higher squares) and are crowned on row 7
(squares 29-32); White men move "up" and are crowned on row 0 (squares 1-4).  Rotating the board by
180 degrees maps square s to 31 - s.

A position is three 32-bit masks held in int64: ``b`` (black pieces), ``w`` (white pieces) and ``k``
(kings of either colour), plus the side to move ``t`` (0 = Black, 1 = White).

Directions: 0 = down-left, 1 = down-right, 2 = up-left, 3 = up-right ("down" = towards row 7).
Black men use 0/1, White men 2/3, kings all four.

Every kernel here is iterative (no recursion), so all of them can be ``cache=True``.
"""
from __future__ import annotations

import numpy as np
from llvmlite import ir
from numba import njit
from numba.core import types
from numba.extending import intrinsic

FULL = 0xFFFFFFFF
CAP = 512        # move-list capacity per node (no English-draughts position comes close)
MAXPATH = 16     # squares in one move's path (a jump chain captures at most 12 pieces)

BLACK_CROWN = 0xF0000000   # squares 29-32
WHITE_CROWN = 0x0000000F   # squares 1-4


def _rc(s: int) -> tuple[int, int]:
    r = s // 4
    return r, 2 * (s % 4) + (1 if r % 2 == 0 else 0)


def _sq(r: int, c: int) -> int:
    if not (0 <= r < 8 and 0 <= c < 8) or (r + c) % 2 == 0:
        return -1
    return 4 * r + c // 2


_DR = (1, 1, -1, -1)
_DC = (-1, 1, -1, 1)


def _tables():
    step = np.full(32 * 4, -1, np.int64)
    over = np.full(32 * 4, -1, np.int64)
    land = np.full(32 * 4, -1, np.int64)
    for s in range(32):
        r, c = _rc(s)
        for d in range(4):
            step[s * 4 + d] = _sq(r + _DR[d], c + _DC[d])
            t = _sq(r + 2 * _DR[d], c + 2 * _DC[d])
            if t >= 0:
                over[s * 4 + d] = _sq(r + _DR[d], c + _DC[d])
                land[s * 4 + d] = t
    return step, over, land


STEP, JOVER, JLAND = _tables()

# masks of the squares from which a shift-based step is valid (see the module docstring)
_EVEN = sum(1 << s for s in range(32) if (s // 4) % 2 == 0)
_ODD = FULL ^ _EVEN
_K0 = sum(1 << s for s in range(32) if s % 4 == 0)
_K3 = sum(1 << s for s in range(32) if s % 4 == 3)
_ROW0 = 0x0000000F
_ROW7 = 0xF0000000
M_D4 = FULL & ~_ROW7                    # down by 4 (down-left from even rows, down-right from odd)
M_D5 = _EVEN & ~_K3 & ~_ROW7            # down-right from even rows
M_D3 = _ODD & ~_K0 & ~_ROW7             # down-left from odd rows
M_U4 = FULL & ~_ROW0                    # up by 4 (up-left from even rows, up-right from odd)
M_U3 = _EVEN & ~_K3 & ~_ROW0            # up-right from even rows
M_U5 = _ODD & ~_K0 & ~_ROW0             # up-left from odd rows
EVEN = _EVEN
ODD = _ODD


@intrinsic
def _ctpop(typingctx, x):
    sig = types.int64(types.int64)

    def codegen(context, builder, signature, args):
        return builder.ctpop(args[0])

    return sig, codegen


@intrinsic
def _cttz(typingctx, x):
    sig = types.int64(types.int64)

    def codegen(context, builder, signature, args):
        return builder.cttz(args[0], ir.Constant(ir.IntType(1), 0))

    return sig, codegen


@njit(cache=True, inline="always")
def popcount(x):
    return _ctpop(x)


@njit(cache=True, inline="always")
def lsb_index(x):
    return _cttz(x)


@njit(cache=True, inline="always")
def down_left(x):
    return (((x & EVEN & M_D4) << 4) | ((x & M_D3) << 3)) & FULL


@njit(cache=True, inline="always")
def down_right(x):
    return (((x & ODD & M_D4) << 4) | ((x & M_D5) << 5)) & FULL


@njit(cache=True, inline="always")
def up_left(x):
    return ((x & EVEN & M_U4) >> 4) | ((x & M_U5) >> 5)


@njit(cache=True, inline="always")
def up_right(x):
    return ((x & ODD & M_U4) >> 4) | ((x & M_U3) >> 3)


@njit(cache=True, inline="always")
def _sides(b, w, k, t):
    """(own, opp, down-movers, up-movers) for the side to move."""
    if t == 0:
        return b, w, b, b & k
    return w, b, w & k, w


@njit(cache=True)
def has_capture(b, w, k, t):
    own, opp, dn, up = _sides(b, w, k, t)
    e = FULL & ~(b | w)
    x = (down_left(down_left(dn) & opp) | down_right(down_right(dn) & opp)
         | up_left(up_left(up) & opp) | up_right(up_right(up) & opp))
    return (x & e) != 0


@njit(cache=True)
def count_quiet(b, w, k, t):
    """Number of non-capture moves (valid as the move count only when no capture exists)."""
    own, opp, dn, up = _sides(b, w, k, t)
    e = FULL & ~(b | w)
    return (popcount(down_left(dn) & e) + popcount(down_right(dn) & e)
            + popcount(up_left(up) & e) + popcount(up_right(up) & e))


@njit(cache=True, inline="always")
def _apply_quiet(b, w, k, t, frm, to):
    fb = np.int64(1) << frm
    tb = np.int64(1) << to
    if t == 0:
        b = (b & ~fb) | tb
        crown = BLACK_CROWN
    else:
        w = (w & ~fb) | tb
        crown = WHITE_CROWN
    if k & fb:
        k = (k & ~fb) | tb
    elif tb & crown:
        k = k | tb
    return b, w, k


@njit(cache=True)
def gen_moves(b, w, k, t, ob, ow, ok, paths, plen, base, want_paths, unique):
    """Write every legal move's afterstate at ``ob/ow/ok[base:]``; return the number written.

    Captures are compulsory, so either all moves are captures or none is.  With ``unique`` capture
    paths that reach the same afterstate are written once (the first path found); otherwise every
    path counts, as in the published perft numbers.  With ``want_paths`` the 0-based squares of
    each move's path go to ``paths[i, :plen[i]]``.
    """
    own, opp, dn, up = _sides(b, w, k, t)
    occ = b | w
    e = FULL & ~occ
    n = base
    if has_capture(b, w, k, t):
        crown = BLACK_CROWN if t == 0 else WHITE_CROWN
        sq = np.empty(MAXPATH, np.int64)
        dr = np.empty(MAXPATH, np.int64)
        capm = np.empty(MAXPATH, np.int64)
        child = np.empty(MAXPATH, np.int64)
        pieces = own
        while pieces:
            s0 = lsb_index(pieces)
            pieces &= pieces - 1
            f0 = np.int64(1) << s0
            king = (k & f0) != 0
            if king:
                dlo, dhi = 0, 4
            elif t == 0:
                dlo, dhi = 0, 2
            else:
                dlo, dhi = 2, 4
            empty = e | f0         # the jumping piece has left its square
            sp = 0
            sq[0] = s0
            dr[0] = dlo
            capm[0] = 0
            child[0] = 0
            while sp >= 0:
                d = dr[sp]
                if d >= dhi:
                    if sp > 0 and child[sp] == 0:
                        # a finished chain: the piece stands on sq[sp] having captured capm[sp]
                        to = sq[sp]
                        tb = np.int64(1) << to
                        cm = capm[sp]
                        if t == 0:
                            nb = (b & ~f0) | tb
                            nw = w & ~cm
                        else:
                            nw = (w & ~f0) | tb
                            nb = b & ~cm
                        nk = k & ~cm
                        if king:
                            nk = (nk & ~f0) | tb
                        elif tb & crown:
                            nk = nk | tb
                        dup = False
                        if unique:
                            for j in range(base, n):
                                if ob[j] == nb and ow[j] == nw and ok[j] == nk:
                                    dup = True
                                    break
                        if not dup:
                            if n >= ob.shape[0]:
                                raise ValueError("checkers move list overflow")
                            ob[n] = nb
                            ow[n] = nw
                            ok[n] = nk
                            if want_paths:
                                for j in range(sp + 1):
                                    paths[n, j] = sq[j]
                                plen[n] = sp + 1
                            n += 1
                    sp -= 1
                    continue
                dr[sp] = d + 1
                cur = sq[sp]
                ov = JOVER[cur * 4 + d]
                if ov < 0:
                    continue
                ld = JLAND[cur * 4 + d]
                cm = capm[sp]
                if ((opp & ~cm) >> ov) & 1 and (empty >> ld) & 1:
                    child[sp] = 1
                    sp += 1
                    sq[sp] = ld
                    capm[sp] = cm | (np.int64(1) << ov)
                    child[sp] = 0
                    if (not king) and ((np.int64(1) << ld) & crown):
                        dr[sp] = dhi      # crowning ends the move
                    else:
                        dr[sp] = dlo
        return n - base
    # quiet moves
    for d in range(4):
        if d == 0:
            tos = down_left(dn) & e
        elif d == 1:
            tos = down_right(dn) & e
        elif d == 2:
            tos = up_left(up) & e
        else:
            tos = up_right(up) & e
        while tos:
            to = lsb_index(tos)
            tos &= tos - 1
            # the reverse step of direction d from `to` (d ^ 3 reverses it: 0<->3, 1<->2)
            frm = STEP[to * 4 + (3 - d)]
            nb, nw, nk = _apply_quiet(b, w, k, t, frm, to)
            if n >= ob.shape[0]:
                raise ValueError("checkers move list overflow")
            ob[n] = nb
            ow[n] = nw
            ok[n] = nk
            if want_paths:
                paths[n, 0] = frm
                paths[n, 1] = to
                plen[n] = 2
            n += 1
    return n - base


@njit(cache=True)
def count_moves(b, w, k, t, unique, sb, sw, sk, spaths, splen):
    if not has_capture(b, w, k, t):
        return count_quiet(b, w, k, t)
    return gen_moves(b, w, k, t, sb, sw, sk, spaths, splen, 0, False, unique)


@njit(cache=True)
def perft(b, w, k, t, depth, unique):
    """Leaf count at ``depth`` plies (bulk counting at the last ply); no draw rules apply."""
    sb = np.empty(CAP, np.int64)
    sw = np.empty(CAP, np.int64)
    sk = np.empty(CAP, np.int64)
    spaths = np.empty((1, MAXPATH), np.int64)
    splen = np.empty(1, np.int64)
    if depth <= 0:
        return np.int64(1)
    if depth == 1:
        return np.int64(count_moves(b, w, k, t, unique, sb, sw, sk, spaths, splen))
    B = np.empty((depth, CAP), np.int64)
    W = np.empty((depth, CAP), np.int64)
    K = np.empty((depth, CAP), np.int64)
    cnt = np.zeros(depth, np.int64)
    idx = np.zeros(depth, np.int64)
    cnt[0] = gen_moves(b, w, k, t, B[0], W[0], K[0], spaths, splen, 0, False, unique)
    total = np.int64(0)
    ply = 0
    while ply >= 0:
        i = idx[ply]
        if i >= cnt[ply]:
            ply -= 1
            continue
        idx[ply] = i + 1
        nb = B[ply, i]
        nw = W[ply, i]
        nk = K[ply, i]
        ct = t ^ ((ply + 1) & 1)
        if depth - ply - 1 == 1:
            total += count_moves(nb, nw, nk, ct, unique, sb, sw, sk, spaths, splen)
        else:
            ply += 1
            cnt[ply] = gen_moves(nb, nw, nk, ct, B[ply], W[ply], K[ply], spaths, splen, 0, False, unique)
            idx[ply] = 0
    return total


@njit(cache=True)
def legal_with_paths(b, w, k, t):
    """All legal moves (every capture path) with afterstates and 0-based paths."""
    ob = np.empty(CAP, np.int64)
    ow = np.empty(CAP, np.int64)
    ok = np.empty(CAP, np.int64)
    paths = np.zeros((CAP, MAXPATH), np.int64)
    plen = np.zeros(CAP, np.int64)
    n = gen_moves(b, w, k, t, ob, ow, ok, paths, plen, 0, True, False)
    return ob[:n].copy(), ow[:n].copy(), ok[:n].copy(), paths[:n].copy(), plen[:n].copy()


@njit(cache=True)
def reverse32(x):
    """Rotate the board 180 degrees: square s -> 31 - s."""
    x = ((x >> 1) & 0x55555555) | ((x & 0x55555555) << 1)
    x = ((x >> 2) & 0x33333333) | ((x & 0x33333333) << 2)
    x = ((x >> 4) & 0x0F0F0F0F) | ((x & 0x0F0F0F0F) << 4)
    x = ((x >> 8) & 0x00FF00FF) | ((x & 0x00FF00FF) << 8)
    x = ((x >> 16) & 0x0000FFFF) | ((x & 0x0000FFFF) << 16)
    return x & FULL
