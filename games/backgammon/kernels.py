"""Numba kernels for backgammon: move generation, the 198-unit encoding, the MLP forward pass and a
whole greedy self-play game with online TD(lambda).

Board representation used by every kernel (and by ``State.board``): for each player ``p`` a row of
25 small ints in that player's *own* numbering, ``row[i]`` = checkers on the player's point ``i+1``
(``i`` = 0..23, home board = 0..5) and ``row[24]`` = checkers on the bar; borne-off checkers are
``15 - row.sum()``. This is exactly one half of gnubg's ``2x25`` board. A player's point ``q`` is the
opponent's point ``25 - q`` (index ``i`` <-> ``23 - i``).

Move generation works on (mover row, opponent row) and yields one play per distinct resulting
position. Steps are stored in the mover's point numbers: from 1..24 or 25 (= bar), to 0 (= off) .. 24.
It is iterative (explicit stack); nothing here is recursive, so ``cache=True`` is safe.
"""
from __future__ import annotations

import numpy as np
from numba import njit

MAX_MOVES = 4096          # capacity of the output buffers (gnubg's bound on distinct plays is 3060)
_HASH_SIZE = 8192         # open-addressing dedup table, kept below half full
_HASH_MASK = _HASH_SIZE - 1
# the move generator's counters, ``st``: the best class of play found so far (dice used, then the higher
# die), the number of plays kept of that class, and the generation that marks the dedup table's live slots
BEST_CLASS, N_KEPT, GENERATION = 0, 1, 2
N_INPUTS = 198
N_INPUTS_V2 = 200         # tesauro200_v2: the 198 and two "can still be backgammoned" flags
N_HEADS = 5


# --------------------------------------------------------------------------------------------
# move generation
# --------------------------------------------------------------------------------------------
class Workspace:
    """Buffers reused by ``generate`` (one per thread of use)."""

    def __init__(self, cap: int = MAX_MOVES):
        self.out_me = np.zeros((cap, 25), np.int8)
        self.out_opp = np.zeros((cap, 25), np.int8)
        self.out_steps = np.zeros((cap, 4, 2), np.int8)
        self.out_nsteps = np.zeros(cap, np.int8)
        self.hk1 = np.zeros(_HASH_SIZE, np.int64)
        self.hk2 = np.zeros(_HASH_SIZE, np.int64)
        self.hgen = np.zeros(_HASH_SIZE, np.int64)
        self.st = np.zeros(4, np.int64)        # the counters BEST_CLASS, N_KEPT, GENERATION
        self.stk_me = np.zeros((5, 25), np.int8)
        self.stk_opp = np.zeros((5, 25), np.int8)
        self.src = np.zeros(5, np.int64)
        self.anych = np.zeros(5, np.bool_)
        self.steps = np.zeros((4, 2), np.int8)
        self.dice = np.zeros(4, np.int64)


@njit(cache=True, inline="always")
def _dest(me, opp, s, d, outside):
    """Destination index of moving a checker from index s (24 = bar) by d; -1 = off, -2 = illegal.
    ``outside`` = the mover's checkers on indices 6..24 (not yet home)."""
    if me[s] == 0:
        return -2
    if me[24] > 0 and s != 24:
        return -2
    t = s - d
    if t >= 0:
        if opp[23 - t] >= 2:
            return -2
        return t
    if outside > 0:
        return -2
    if t == -1:
        return -1
    for i in range(s + 1, 6):
        if me[i] > 0:
            return -2
    return -1


@njit(cache=True)
def _record(level, quality, k1, k2, me, opp, steps, out_me, out_opp, out_steps, out_nsteps,
            hk1, hk2, hgen, st):
    """Keep a finished play unless a better class of play exists or its position is already kept.
    (k1, k2) is an exact key of the result: the mover's counts in 4-bit fields plus a hit mask."""
    if quality < st[BEST_CLASS]:
        return
    if quality > st[BEST_CLASS]:
        st[BEST_CLASS] = quality
        st[N_KEPT] = 0
        st[GENERATION] += 1
    h = (k1 * np.int64(-7046029254386353131)) ^ (k2 * np.int64(-4658895280553007687))
    slot = (h >> np.int64(29)) & _HASH_MASK
    gen = st[GENERATION]
    while hgen[slot] == gen:
        if hk1[slot] == k1 and hk2[slot] == k2:
            return
        slot = (slot + 1) & _HASH_MASK
    n = st[N_KEPT]
    if n >= out_me.shape[0]:
        return
    hgen[slot] = gen
    hk1[slot] = k1
    hk2[slot] = k2
    out_me[n, :] = me
    out_opp[n, :] = opp
    for k in range(level):
        out_steps[n, k, 0] = steps[k, 0]
        out_steps[n, k, 1] = steps[k, 1]
    out_nsteps[n] = level
    st[N_KEPT] = n + 1


@njit(cache=True, inline="always")
def _field(i):
    """(word, shift) of index i's 4-bit count field in the key."""
    if i < 15:
        return 0, np.int64(4 * i)
    return 1, np.int64(4 * (i - 15))


@njit(cache=True)
def _dfs(ndice, double, hi, dice, stk_me, stk_opp, src, anych, steps,
         out_me, out_opp, out_steps, out_nsteps, hk1, hk2, hgen, st):
    kk = np.empty((5, 2), np.int64)
    outside = np.empty(5, np.int64)
    me0 = stk_me[0]
    k1 = np.int64(0)
    k2 = np.int64(0)
    o = 0
    for i in range(25):
        w, sh = _field(i)
        if w == 0:
            k1 |= np.int64(me0[i]) << sh
        else:
            k2 |= np.int64(me0[i]) << sh
        if i >= 6:
            o += me0[i]
    kk[0, 0] = k1
    kk[0, 1] = k2
    outside[0] = o
    level = 0
    src[0] = 24
    anych[0] = False
    while level >= 0:
        if level == ndice:
            _record(level, 2 * level, kk[level, 0], kk[level, 1], stk_me[level], stk_opp[level],
                    steps, out_me, out_opp, out_steps, out_nsteps, hk1, hk2, hgen, st)
            level -= 1
            continue
        d = dice[level]
        me = stk_me[level]
        opp = stk_opp[level]
        s = src[level]
        t = -2
        while s >= 0:
            t = _dest(me, opp, s, d, outside[level])
            if t != -2:
                break
            s -= 1
        if s >= 0:
            src[level] = s - 1
            anych[level] = True
            nme = stk_me[level + 1]
            nopp = stk_opp[level + 1]
            nme[:] = me
            nopp[:] = opp
            nme[s] -= 1
            a1 = kk[level, 0]
            a2 = kk[level, 1]
            w, sh = _field(s)
            if w == 0:
                a1 -= np.int64(1) << sh
            else:
                a2 -= np.int64(1) << sh
            o = outside[level]
            if t >= 0:
                nme[t] += 1
                w, sh = _field(t)
                if w == 0:
                    a1 += np.int64(1) << sh
                else:
                    a2 += np.int64(1) << sh
                if opp[23 - t] == 1:
                    nopp[23 - t] = 0
                    nopp[24] += 1
                    a2 |= np.int64(1) << np.int64(40 + 23 - t)
                if s >= 6 and t < 6:
                    o -= 1
            elif s >= 6:
                o -= 1
            kk[level + 1, 0] = a1
            kk[level + 1, 1] = a2
            outside[level + 1] = o
            steps[level, 0] = s + 1
            steps[level, 1] = t + 1
            level += 1
            src[level] = s if double else 24
            anych[level] = False
        else:
            if not anych[level]:
                q = 2 * level
                if level == 1 and (not double) and dice[0] == hi:
                    q += 1
                _record(level, q, kk[level, 0], kk[level, 1], stk_me[level], stk_opp[level],
                        steps, out_me, out_opp, out_steps, out_nsteps, hk1, hk2, hgen, st)
            level -= 1


@njit(cache=True)
def gen_moves(me0, opp0, d1, d2, out_me, out_opp, out_steps, out_nsteps,
              hk1, hk2, hgen, st, stk_me, stk_opp, src, anych, steps, dice):
    """Fill the output buffers with every distinct legal play of (d1, d2); return their number.

    Rules: bar first; as many dice as possible; with one die playable only, the higher one when
    either could be; doubles play four. Bearing off with the exact die, or a larger die from the
    highest occupied point. A position with no legal play yields one empty play (a pass)."""
    st[BEST_CLASS] = -1
    st[N_KEPT] = 0
    st[GENERATION] += 1
    stk_me[0, :] = me0
    stk_opp[0, :] = opp0
    if d1 == d2:
        for k in range(4):
            dice[k] = d1
        _dfs(4, True, d1, dice, stk_me, stk_opp, src, anych, steps,
             out_me, out_opp, out_steps, out_nsteps, hk1, hk2, hgen, st)
    else:
        hi = max(d1, d2)
        lo = min(d1, d2)
        dice[0] = hi
        dice[1] = lo
        _dfs(2, False, hi, dice, stk_me, stk_opp, src, anych, steps,
             out_me, out_opp, out_steps, out_nsteps, hk1, hk2, hgen, st)
        dice[0] = lo
        dice[1] = hi
        _dfs(2, False, hi, dice, stk_me, stk_opp, src, anych, steps,
             out_me, out_opp, out_steps, out_nsteps, hk1, hk2, hgen, st)
    return st[N_KEPT]


def generate(ws: Workspace, me, opp, d1: int, d2: int) -> int:
    """Python-side convenience: run ``gen_moves`` into ``ws`` and return the number of plays."""
    return gen_moves(me, opp, d1, d2, ws.out_me, ws.out_opp, ws.out_steps, ws.out_nsteps,
                     ws.hk1, ws.hk2, ws.hgen, ws.st, ws.stk_me, ws.stk_opp, ws.src, ws.anych,
                     ws.steps, ws.dice)


@njit(cache=True)
def count_afterstates(boards, movers, dice, ws_out_me, ws_out_opp, ws_out_steps, ws_out_nsteps,
                      hk1, hk2, hgen, st, stk_me, stk_opp, src, anych, steps, dbuf):
    """Benchmark helper: generate the plays of many (board, mover, dice) and return the total."""
    total = 0
    for i in range(boards.shape[0]):
        m = movers[i]
        total += gen_moves(boards[i, m], boards[i, 1 - m], dice[i, 0], dice[i, 1], ws_out_me,
                           ws_out_opp, ws_out_steps, ws_out_nsteps, hk1, hk2, hgen, st, stk_me,
                           stk_opp, src, anych, steps, dbuf)
    return total


# --------------------------------------------------------------------------------------------
# encoding: tesauro198_v1
# --------------------------------------------------------------------------------------------
@njit(cache=True, inline="always")
def _units(n, out, base):
    if n >= 1:
        out[base] = 1.0
    if n >= 2:
        out[base + 1] = 1.0
    if n >= 3:
        out[base + 2] = 1.0
    if n > 3:
        out[base + 3] = (n - 3) / 2.0


@njit(cache=True)
def encode_row(p0, p1, turn, out):
    """TD-Gammon's 198 inputs in a fixed player-0 view.

    Layout: [0:96] player 0's four units for points 1..24 of player 0's numbering, [96] player 0's
    bar / 2, [97] player 0's off / 15, [98:194] the same four units for player 1's checkers on those
    same points (player 0's numbering), [194] player 1's bar / 2, [195] player 1's off / 15,
    [196] 1 if player 0 is to move, [197] 1 if player 1 is to move."""
    for i in range(N_INPUTS):
        out[i] = 0.0
    n0 = 0
    n1 = 0
    for a in range(24):
        c0 = p0[a]
        c1 = p1[23 - a]
        n0 += c0
        n1 += c1
        _units(c0, out, 4 * a)
        _units(c1, out, 98 + 4 * a)
    n0 += p0[24]
    n1 += p1[24]
    out[96] = p0[24] / 2.0
    out[97] = (15 - n0) / 15.0
    out[194] = p1[24] / 2.0
    out[195] = (15 - n1) / 15.0
    if turn == 0:
        out[196] = 1.0
    else:
        out[197] = 1.0


@njit(cache=True, inline="always")
def can_be_backgammoned(row):
    """1 if the player of ``row`` (own numbering) has borne off nothing and has a checker on the bar
    or in the opponent's home board (own points 19..24): a loss now would be a backgammon."""
    n = 0
    for i in range(25):
        n += row[i]
    if n < 15:
        return 0
    if row[24] > 0:
        return 1
    for i in range(18, 24):
        if row[i] > 0:
            return 1
    return 0


@njit(cache=True, inline="always")
def in_contact(p0, p1):
    """Whether some checker of one side still has to pass one of the other's (no race yet)."""
    back0 = -1                      # player 0's rearmost checker, in player 0's numbering (24 = bar)
    for i in range(24, -1, -1):
        if p0[i] > 0:
            back0 = i
            break
    back1 = -1
    for i in range(24, -1, -1):
        if p1[i] > 0:
            back1 = i
            break
    if back0 < 0 or back1 < 0:
        return False
    # player 1's rearmost checker on its point back1 + 1 is player 0's point 24 - back1 (index 23 - back1)
    return back0 > 23 - back1


@njit(cache=True)
def encode_row_v2(p0, p1, turn, out):
    """tesauro200_v2: ``encode_row``'s 198 inputs, then [198] / [199] = 1 if player 0 / player 1
    can still be backgammoned (``can_be_backgammoned``)."""
    encode_row(p0, p1, turn, out)
    out[198] = can_be_backgammoned(p0)
    out[199] = can_be_backgammoned(p1)


@njit(cache=True, inline="always")
def encode_into(p0, p1, turn, out):
    """The encoding the row's length names: 198 (tesauro198_v1) or 200 (tesauro200_v2)."""
    if out.shape[0] > N_INPUTS:
        encode_row_v2(p0, p1, turn, out)
    else:
        encode_row(p0, p1, turn, out)


@njit(cache=True)
def encode_batch(boards, turns, out):
    """boards (n, 2, 25) int8 (row p = player p in own numbering), turns (n,) player to move;
    out (n, 198) or (n, 200) picks the encoding."""
    for r in range(boards.shape[0]):
        encode_into(boards[r, 0], boards[r, 1], turns[r], out[r])


@njit(cache=True)
def make_consistent(p0, p1, y):
    """The rules every set of heads obeys (tesauro200_v2), applied in place to player-0 heads y:
    a gammon never more likely than the win, a backgammon never more than the gammon (both sides);
    no gammon (nor backgammon) for a side whose opponent has borne off a checker; in a race, no
    backgammon against a side that has no checker on the bar or in the winner's home board."""
    if y[1] > y[0]:
        y[1] = y[0]
    if y[2] > y[1]:
        y[2] = y[1]
    lose = 1.0 - y[0]
    if y[3] > lose:
        y[3] = lose
    if y[4] > y[3]:
        y[4] = y[3]
    n0 = 0
    n1 = 0
    for i in range(25):
        n0 += p0[i]
        n1 += p1[i]
    if n1 < 15:                     # player 1 has borne off: player 0 wins single at most
        y[1] = 0.0
        y[2] = 0.0
    if n0 < 15:
        y[3] = 0.0
        y[4] = 0.0
    if not in_contact(p0, p1):
        if can_be_backgammoned(p1) == 0:
            y[2] = 0.0
        if can_be_backgammoned(p0) == 0:
            y[4] = 0.0


@njit(cache=True)
def consistent_batch(boards, Y):
    """``make_consistent`` on each row of heads Y (n, 5) for boards (n, 2, 25)."""
    for r in range(boards.shape[0]):
        make_consistent(boards[r, 0], boards[r, 1], Y[r])


# --------------------------------------------------------------------------------------------
# MLP 198-H-5, sigmoid hidden and outputs
# --------------------------------------------------------------------------------------------
@njit(cache=True, inline="always")
def _sigmoid(a):
    return 1.0 / (1.0 + np.exp(-a))


@njit(cache=True, inline="always")
def _forward_row(W1, b1, W2, b2, x, nz, h, y):
    """Hidden units h (H,) and heads y (K,) of one input row x, touching only its non-zero inputs
    (about 30 of 198); nz is scratch of length D."""
    m = 0
    for i in range(x.shape[0]):
        if x[i] != 0:
            nz[m] = i
            m += 1
    for j in range(W1.shape[0]):
        a = b1[j]
        for q in range(m):
            i = nz[q]
            a += W1[j, i] * x[i]
        h[j] = _sigmoid(a)
    for k in range(W2.shape[0]):
        a = b2[k]
        for j in range(W1.shape[0]):
            a += W2[k, j] * h[j]
        y[k] = _sigmoid(a)
    return m


@njit(cache=True, fastmath=True)
def forward(W1, b1, W2, b2, X):
    """Heads (n, 5) of a batch X (n, 198): sigmoid(W2 @ sigmoid(W1 @ x + b1) + b2). Skips zero inputs."""
    n = X.shape[0]
    out = np.empty((n, W2.shape[0]), W1.dtype)
    h = np.empty(W1.shape[0], W1.dtype)
    nz = np.empty(X.shape[1], np.int64)
    for r in range(n):
        _forward_row(W1, b1, W2, b2, X[r], nz, h, out[r])
    return out


@njit(cache=True, inline="always")
def equity_row(y):
    """Player-0 cubeless equity of heads (win, win_gammon, win_bg, lose_gammon, lose_bg)."""
    return 2.0 * y[0] - 1.0 + (y[1] - y[3]) + (y[2] - y[4])


# --------------------------------------------------------------------------------------------
# online TD(lambda)
# --------------------------------------------------------------------------------------------
@njit(cache=True, inline="always")
def _td_errors(y, y_next, delta, g):
    """delta_k = y_next[k] - y_k and the sigmoid slopes g_k = y_k (1 - y_k); returns sum |delta_k|."""
    tot = 0.0
    for k in range(y.shape[0]):
        delta[k] = y_next[k] - y[k]
        g[k] = y[k] * (1.0 - y[k])
        tot += abs(delta[k])
    return tot


@njit(cache=True, fastmath=True)
def td_update(W1, b1, W2, b2, eW1, eb1, eW2, eb2, x, y_next, alpha, lam):
    """One online TD(lambda) step at input x (Tesauro's rule, one trace per output head k):

        e_k <- lam * e_k + grad_w y_k(x)
        w   <- w + alpha * sum_k (y_next[k] - y_k(x)) * e_k

    Traces: eW1 (K, H, D), eb1 (K, H), eW2 (K, H) = trace of W2[k, :] for head k (the other rows
    of W2 do not influence y_k), eb2 (K,). Returns sum_k |delta_k|."""
    H = W1.shape[0]
    D = W1.shape[1]
    K = W2.shape[0]
    h = np.empty(H, W1.dtype)
    y = np.empty(K, W1.dtype)
    _forward_row(W1, b1, W2, b2, x, np.empty(D, np.int64), h, y)
    delta = np.empty(K, W1.dtype)
    g = np.empty(K, W1.dtype)
    tot = _td_errors(y, y_next, delta, g)
    # c[k, j] = d y_k / d a1_j, using W2 before the update
    c = np.empty((K, H), W1.dtype)
    for k in range(K):
        for j in range(H):
            c[k, j] = g[k] * W2[k, j] * h[j] * (1.0 - h[j])
    # hidden layer: traces and update in one pass
    for j in range(H):
        accb = 0.0
        for k in range(K):
            eb1[k, j] = lam * eb1[k, j] + c[k, j]
            accb += delta[k] * eb1[k, j]
        b1[j] += alpha * accb
        for k in range(K):
            ck = c[k, j]
            ad = alpha * delta[k]
            row = eW1[k, j]
            for i in range(D):
                v = lam * row[i] + ck * x[i]
                row[i] = v
                W1[j, i] += ad * v
    # output layer
    for k in range(K):
        ad = alpha * delta[k]
        eb2[k] = lam * eb2[k] + g[k]
        b2[k] += ad * eb2[k]
        for j in range(H):
            v = lam * eW2[k, j] + g[k] * h[j]
            eW2[k, j] = v
            W2[k, j] += ad * v
    return tot


@njit(cache=True, fastmath=True)
def td0_update(W1, b1, W2, b2, x, y_next, alpha):
    """One TD(0) step at input x: w <- w + alpha * sum_k (y_next[k] - y_k(x)) * grad_w y_k(x).

    The same step as ``td_update`` with lam = 0 and no traces, but it touches only the columns of W1
    whose input is non-zero (about 30 of 198 in backgammon), so it costs H * 30 instead of K * H * 198
    multiply-adds. Returns sum_k |delta_k|."""
    H = W1.shape[0]
    K = W2.shape[0]
    nz = np.empty(W1.shape[1], np.int64)
    h = np.empty(H, W1.dtype)
    y = np.empty(K, W1.dtype)
    m = _forward_row(W1, b1, W2, b2, x, nz, h, y)
    delta = np.empty(K, W1.dtype)
    g = np.empty(K, W1.dtype)
    tot = _td_errors(y, y_next, delta, g)
    for j in range(H):
        s = 0.0
        for k in range(K):
            s += delta[k] * g[k] * W2[k, j]   # W2 before its update, as in td_update
        s *= alpha * h[j] * (1.0 - h[j])
        b1[j] += s
        for q in range(m):
            i = nz[q]
            W1[j, i] += s * x[i]
    for k in range(K):
        ad = alpha * delta[k] * g[k]
        b2[k] += ad
        for j in range(H):
            W2[k, j] += ad * h[j]
    return tot


@njit(cache=True, inline="always")
def mirror_heads_into(y, out):
    """Heads of the colour-swapped position: P0 wins <-> P1 wins, win gammons <-> lose gammons."""
    out[0] = 1.0 - y[0]
    out[1] = y[3]
    out[2] = y[4]
    out[3] = y[1]
    out[4] = y[2]


@njit(cache=True, inline="always")
def _result_points(winner_row, loser_row):
    """Points won: 1 single, 2 gammon, 3 backgammon (loser's rows in own numbering)."""
    n = 0
    for i in range(25):
        n += loser_row[i]
    if n < 15:
        return 1
    if loser_row[24] > 0:
        return 3
    for i in range(18, 24):
        if loser_row[i] > 0:
            return 3
    return 2


@njit(cache=True, inline="always")
def _targets_into(winner, pts, out):
    for k in range(5):
        out[k] = 0.0
    if winner == 0:
        out[0] = 1.0
        if pts >= 2:
            out[1] = 1.0
        if pts >= 3:
            out[2] = 1.0
    else:
        if pts >= 2:
            out[3] = 1.0
        if pts >= 3:
            out[4] = 1.0


@njit(cache=True, fastmath=True)
def choose_play(W1, b1, W2, b2, X, out_me, out_opp, n, turn, eps):
    """The 1-ply choice of self-play among the n generated plays of player ``turn``: every afterstate
    encoded (into X, the opponent to move) and evaluated in one batch, its heads made consistent on
    tesauro200_v2 and exact where the play ends the game; the best for the mover by equity or, with
    probability eps, a uniformly random play. Returns (heads (n, 5), index of the play)."""
    for m in range(n):
        if turn == 0:
            encode_into(out_me[m], out_opp[m], 1, X[m])
        else:
            encode_into(out_opp[m], out_me[m], 0, X[m])
    Y = forward(W1, b1, W2, b2, X[:n])
    if X.shape[1] > N_INPUTS:
        for m in range(n):
            if turn == 0:
                make_consistent(out_me[m], out_opp[m], Y[m])
            else:
                make_consistent(out_opp[m], out_me[m], Y[m])
    for m in range(n):
        s = 0
        for i in range(25):
            s += out_me[m, i]
        if s == 0:
            _targets_into(turn, _result_points(out_me[m], out_opp[m]), Y[m])
    best = 0
    if eps > 0.0 and np.random.random() < eps:
        best = np.random.randint(0, n)
    else:
        bv = equity_row(Y[0])
        for m in range(1, n):
            v = equity_row(Y[m])
            if (turn == 0 and v > bv) or (turn == 1 and v < bv):
                bv = v
                best = m
    return Y, best


@njit(cache=True, fastmath=True)
def selfplay_positions(W1, b1, W2, b2, eps, seed, start_board, out_boards, out_movers):
    """Play one greedy 1-ply self-play game (``choose_play``, no learning; numba's RNG seeded with
    ``seed``) and record each chosen afterstate that does not end the game: out_boards[i] (2, 25)
    the rows of players 0 and 1, out_movers[i] the player who made the play (the other rolls next).
    Stops recording when the buffers are full. Returns (positions recorded, player-0 points, plays)."""
    np.random.seed(seed)
    D = W1.shape[1]
    cap = MAX_MOVES
    out_me = np.zeros((cap, 25), np.int8)
    out_opp = np.zeros((cap, 25), np.int8)
    out_steps = np.zeros((cap, 4, 2), np.int8)
    out_nsteps = np.zeros(cap, np.int8)
    hk1 = np.zeros(_HASH_SIZE, np.int64)
    hk2 = np.zeros(_HASH_SIZE, np.int64)
    hgen = np.zeros(_HASH_SIZE, np.int64)
    st = np.zeros(4, np.int64)
    stk_me = np.zeros((5, 25), np.int8)
    stk_opp = np.zeros((5, 25), np.int8)
    src = np.zeros(5, np.int64)
    anych = np.zeros(5, np.bool_)
    steps = np.zeros((4, 2), np.int8)
    dbuf = np.zeros(4, np.int64)
    X = np.empty((256, D), W1.dtype)
    board = start_board.copy()
    while True:
        d1 = np.random.randint(1, 7)
        d2 = np.random.randint(1, 7)
        if d1 != d2:
            break
    turn = 0 if d1 > d2 else 1
    rec = 0
    length = 0
    while True:
        n = gen_moves(board[turn], board[1 - turn], d1, d2, out_me, out_opp, out_steps, out_nsteps,
                      hk1, hk2, hgen, st, stk_me, stk_opp, src, anych, steps, dbuf)
        if n > X.shape[0]:
            X = np.empty((n, D), W1.dtype)
        Y, best = choose_play(W1, b1, W2, b2, X, out_me, out_opp, n, turn, eps)
        board[turn, :] = out_me[best]
        board[1 - turn, :] = out_opp[best]
        length += 1
        s = 0
        for i in range(25):
            s += out_me[best, i]
        if s == 0:
            pts = _result_points(out_me[best], out_opp[best])
            return rec, (pts if turn == 0 else -pts), length
        if rec < out_boards.shape[0]:
            out_boards[rec] = board
            out_movers[rec] = turn
            rec += 1
        if length > 100000:
            return rec, 0, length
        turn = 1 - turn
        d1 = np.random.randint(1, 7)
        d2 = np.random.randint(1, 7)


@njit(cache=True, fastmath=True)
def selfplay_td_game(W1, b1, W2, b2, alpha, lam, eps, seed, start_board, mirror):
    """Play one greedy 1-ply self-play game, learning online with TD(lambda); weights updated in place.

    At each decision all distinct plays are generated, their afterstates encoded (the side-to-move
    units name the player to roll next) and evaluated in one batch; the mover takes the best for
    itself (player 0 the highest player-0 equity, player 1 the lowest) or, with probability eps, a
    uniformly random play. The previous chosen afterstate x_t is then updated towards the new one's
    heads y(x_{t+1}) (towards the exact 0/1 result heads when the game ends); afterstates that end the
    game are scored with their exact result. The opening roll is one die per side, ties re-rolled.
    ``start_board`` (2, 25) int8 is the starting position. Numba's RNG is seeded with ``seed``.
    With lam = 0 the trace-free ``td0_update`` is used (the same step, far cheaper). With ``mirror``
    every update is made a second time on the colour-swapped afterstate towards the colour-swapped
    target (its own traces), which teaches the net the game's colour symmetry and doubles the updates.
    A net of 200 inputs is on tesauro200_v2: its heads are made consistent (``make_consistent``)
    before they are compared or used as targets.

    Returns (player-0 points, decisions, sum of |delta| over heads and updates, number of updates)."""
    np.random.seed(seed)
    H = W1.shape[0]
    D = W1.shape[1]
    K = W2.shape[0]
    eW1 = np.zeros((K, H, D) if lam > 0.0 else (1, 1, 1), W1.dtype)
    eb1 = np.zeros((K, H), W1.dtype)
    eW2 = np.zeros((K, H), W1.dtype)
    eb2 = np.zeros(K, W1.dtype)
    cap = MAX_MOVES
    out_me = np.zeros((cap, 25), np.int8)
    out_opp = np.zeros((cap, 25), np.int8)
    out_steps = np.zeros((cap, 4, 2), np.int8)
    out_nsteps = np.zeros(cap, np.int8)
    hk1 = np.zeros(_HASH_SIZE, np.int64)
    hk2 = np.zeros(_HASH_SIZE, np.int64)
    hgen = np.zeros(_HASH_SIZE, np.int64)
    st = np.zeros(4, np.int64)
    stk_me = np.zeros((5, 25), np.int8)
    stk_opp = np.zeros((5, 25), np.int8)
    src = np.zeros(5, np.int64)
    anych = np.zeros(5, np.bool_)
    steps = np.zeros((4, 2), np.int8)
    dbuf = np.zeros(4, np.int64)
    mW1 = np.zeros((K, H, D) if (mirror and lam > 0.0) else (1, 1, 1), W1.dtype)
    mb1 = np.zeros((K, H), W1.dtype)
    mW2 = np.zeros((K, H), W1.dtype)
    mb2 = np.zeros(K, W1.dtype)
    X = np.empty((256, D), W1.dtype)
    x_prev = np.zeros(D, W1.dtype)
    xm_prev = np.zeros(D, W1.dtype)
    tgt = np.zeros(K, W1.dtype)
    tgt_m = np.zeros(K, W1.dtype)
    board = start_board.copy()

    while True:
        d1 = np.random.randint(1, 7)
        d2 = np.random.randint(1, 7)
        if d1 != d2:
            break
    turn = 0 if d1 > d2 else 1
    have_prev = False
    length = 0
    tot_delta = 0.0
    n_upd = 0
    while True:
        n = gen_moves(board[turn], board[1 - turn], d1, d2, out_me, out_opp, out_steps, out_nsteps,
                      hk1, hk2, hgen, st, stk_me, stk_opp, src, anych, steps, dbuf)
        if n > X.shape[0]:
            X = np.empty((n, D), W1.dtype)
        Y, best = choose_play(W1, b1, W2, b2, X, out_me, out_opp, n, turn, eps)
        final = -1
        s = 0
        for i in range(25):
            s += out_me[best, i]
        if s == 0:
            final = _result_points(out_me[best], out_opp[best])
        for k in range(K):
            tgt[k] = Y[best, k]
        if have_prev:
            if lam == 0.0:
                tot_delta += td0_update(W1, b1, W2, b2, x_prev, tgt, alpha)
            else:
                tot_delta += td_update(W1, b1, W2, b2, eW1, eb1, eW2, eb2, x_prev, tgt, alpha, lam)
            n_upd += 1
            if mirror:
                mirror_heads_into(tgt, tgt_m)
                if lam == 0.0:
                    td0_update(W1, b1, W2, b2, xm_prev, tgt_m, alpha)
                else:
                    td_update(W1, b1, W2, b2, mW1, mb1, mW2, mb2, xm_prev, tgt_m, alpha, lam)
        x_prev[:] = X[best]
        if mirror:  # the same afterstate with the colours swapped
            if turn == 0:
                encode_into(out_opp[best], out_me[best], 0, xm_prev)
            else:
                encode_into(out_me[best], out_opp[best], 1, xm_prev)
        have_prev = True
        board[turn, :] = out_me[best]
        board[1 - turn, :] = out_opp[best]
        length += 1
        if final >= 0:
            pts0 = final if turn == 0 else -final
            return pts0, length, tot_delta, n_upd
        if length > 100000:
            return 0, length, tot_delta, n_upd
        turn = 1 - turn
        d1 = np.random.randint(1, 7)
        d2 = np.random.randint(1, 7)
