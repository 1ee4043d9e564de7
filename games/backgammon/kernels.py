"""Numba kernels for backgammon: move generation, the 198-unit encoding (and its successors, 200 units
with the backgammon flags and 211 with the hand-made features of ``features_v3``), the MLP forward pass
and a whole greedy self-play game with online TD(lambda).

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
N_FEATURES_V3 = 11        # tesauro211_v3's hand-made features (``features_v3``)
N_INPUTS_V3 = N_INPUTS_V2 + N_FEATURES_V3   # tesauro211_v3: v2's 200 and the features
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


# --------------------------------------------------------------------------------------------
# encoding: tesauro211_v3 (tesauro200_v2's inputs and 11 hand-made features)
# --------------------------------------------------------------------------------------------
@njit(cache=True, inline="always")
def consistent_inputs(n):
    """Whether a net of ``n`` inputs has its heads made consistent (``make_consistent``):
    tesauro200_v2 and tesauro211_v3 do, tesauro198_v1 does not."""
    return n == N_INPUTS_V2 or n == N_INPUTS_V3


@njit(cache=True, inline="always")
def has_bg_flags(n):
    """Whether inputs [198] / [199] are the two "can still be backgammoned" flags (v2 and v3)."""
    return n == N_INPUTS_V2 or n == N_INPUTS_V3


@njit(cache=True, inline="always")
def pip_of(row):
    """Pip count of a row (own numbering): sum of (point * checkers), the bar counting 25."""
    p = np.int64(25) * row[24]
    for i in range(24):
        p += np.int64(i + 1) * row[i]
    return p


@njit(cache=True, inline="always")
def longest_prime(row):
    """The longest run of consecutive points (own 1..24) holding 2+ of the row's checkers, at most 6."""
    best = 0
    run = 0
    for i in range(24):
        if row[i] >= 2:
            run += 1
            if run > best:
                best = run
        else:
            run = 0
    return min(best, 6)


@njit(cache=True, inline="always")
def home_points(row):
    """The row's made points (2+ checkers) among its own points 1..6."""
    n = 0
    for i in range(6):
        if row[i] >= 2:
            n += 1
    return n


@njit(cache=True, inline="always")
def back_checkers(row):
    """The row's checkers in the opponent's home board (own points 19..24) or on the bar."""
    n = 0
    for i in range(18, 25):
        n += row[i]
    return n


@njit(cache=True, inline="always")
def _roll_bit(a, b):
    """Bit of the roll {a, b} (a >= b) in a 36-bit roll mask."""
    return np.int64(1) << np.int64(6 * (a - 1) + (b - 1))


def _direct_masks():
    m = np.zeros(25, np.int64)
    for dl in range(1, 7):
        for o in range(1, 7):
            m[dl] |= np.int64(1) << np.int64(6 * (max(dl, o) - 1) + (min(dl, o) - 1))
    return m


_DIRECT = _direct_masks()   # _DIRECT[dl]: the rolls with a die dl (a direct shot at distance dl)


@njit(cache=True)
def _shot_candidates(h, v):
    """A superset of the rolls with which the hitter (row ``h``, own numbering) hits a blot of the
    victim ``v``: bit ``_roll_bit(a, b)`` set where some checker of h (bar included) lies a die, the
    sum of two different dice with one of the two intermediate points open, or 2..4 times a double
    with every intermediate point open, in front of a blot. Ignores the bar rule and which dice must
    be played, so only a necessary condition; ``_roll_hits`` decides."""
    mask = np.int64(0)
    for t in range(24):               # the blot on the hitter's point t + 1 (victim index 23 - t)
        if v[23 - t] != 1:
            continue
        for s in range(t + 1, 25):
            if h[s] == 0:
                continue
            dl = s - t
            if dl <= 6:
                mask |= _DIRECT[dl]
            if 3 <= dl <= 11:
                for a in range(dl // 2 + 1, 7):
                    b = dl - a
                    if b < 1 or b >= a:
                        continue
                    if v[23 - (t + a)] < 2 or v[23 - (t + b)] < 2:
                        mask |= _roll_bit(a, b)
            for d in range(max(1, (dl + 3) // 4), min(6, dl // 2) + 1):
                j = dl // d
                if j * d == dl:
                    ok = True
                    for q in range(1, j):
                        if v[23 - (t + q * d)] >= 2:
                            ok = False
                            break
                    if ok:
                        mask |= _roll_bit(d, d)
    return mask


@njit(cache=True, inline="always")
def _hits_at(v, t):
    """Whether a checker landing on the hitter's index t (-1 = off) hits a blot of v."""
    return t >= 0 and v[23 - t] == 1


@njit(cache=True, inline="always")
def _step(h, s, t, o):
    """Move a checker of h from index s to t (-1 = off); the new count of checkers outside home."""
    h[s] -= 1
    if t >= 0:
        h[t] += 1
        if s >= 6 and t < 6:
            o -= 1
    elif s >= 6:
        o -= 1
    return o


@njit(cache=True, inline="always")
def _unstep(h, s, t):
    h[s] += 1
    if t >= 0:
        h[t] -= 1


@njit(cache=True)
def _double_hits(h, v, d, nd):
    """Whether some legal play of ``nd`` (1..4) steps of the double d by h hits a blot of v (h is
    scratch: left modified). Legal plays are the longest sequences, enumerated with non-increasing
    sources as ``gen_moves`` does; the victim's blocks never change during a play (a hit blot
    blocked nothing), so ``v`` stays as it is."""
    o0 = 0
    for i in range(6, 25):
        o0 += h[i]
    best = 0
    besthit = False
    for s1 in range(24, -1, -1):
        t1 = _dest(h, v, s1, d, o0)
        if t1 == -2:
            continue
        x1 = _hits_at(v, t1)
        if nd == 1:
            if x1:
                return True
            best = 1
            continue
        o1 = _step(h, s1, t1, o0)
        if best < 1:
            best = 1
            besthit = x1
        elif best == 1:
            besthit = besthit or x1
        for s2 in range(s1, -1, -1):
            t2 = _dest(h, v, s2, d, o1)
            if t2 == -2:
                continue
            x2 = x1 or _hits_at(v, t2)
            if nd == 2:
                if x2:
                    return True
                best = 2
                besthit = False
                continue
            o2 = _step(h, s2, t2, o1)
            if best < 2:
                best = 2
                besthit = x2
            elif best == 2:
                besthit = besthit or x2
            for s3 in range(s2, -1, -1):
                t3 = _dest(h, v, s3, d, o2)
                if t3 == -2:
                    continue
                x3 = x2 or _hits_at(v, t3)
                if nd == 3:
                    if x3:
                        return True
                    best = 3
                    besthit = False
                    continue
                o3 = _step(h, s3, t3, o2)
                if best < 3:
                    best = 3
                    besthit = x3
                elif best == 3:
                    besthit = besthit or x3
                for s4 in range(s3, -1, -1):
                    t4 = _dest(h, v, s4, d, o3)
                    if t4 == -2:
                        continue
                    if x3 or _hits_at(v, t4):
                        return True          # a full four-step play that hits
                    best = 4
                    besthit = False
                _unstep(h, s3, t3)
            _unstep(h, s2, t2)
        _unstep(h, s1, t1)
    return besthit


@njit(cache=True)
def _roll_hits(h, v, a, b):
    """Whether some legal play of the roll (a, b) by h hits a blot of v (h is scratch). The rules
    of ``gen_moves``: bar first, both dice if any order allows it, else the higher die if it can be
    played alone, else the lower."""
    if a == b:
        return _double_hits(h, v, a, 4)
    hi = max(a, b)
    lo = min(a, b)
    o = 0
    for i in range(6, 25):
        o += h[i]
    any2 = False
    hi1 = False
    hit_hi1 = False
    hit_lo1 = False
    for order in range(2):
        x = hi if order == 0 else lo
        y = lo if order == 0 else hi
        for s in range(24, -1, -1):
            t = _dest(h, v, s, x, o)
            if t == -2:
                continue
            hit = _hits_at(v, t)
            if order == 0:
                hi1 = True
                hit_hi1 = hit_hi1 or hit
            else:
                hit_lo1 = hit_lo1 or hit
            o1 = _step(h, s, t, o)
            found = False
            for s2 in range(24, -1, -1):
                t2 = _dest(h, v, s2, y, o1)
                if t2 == -2:
                    continue
                any2 = True
                if hit or _hits_at(v, t2):
                    found = True
                    break
            _unstep(h, s, t)
            if found:
                return True
    if any2:
        return False
    if hi1:
        return hit_hi1
    return hit_lo1


@njit(cache=True)
def _sure_hit(h, v, a, b, w, nd):
    """A quick proof that some legal play of (a, b) by h (no checker on its bar) hits a blot of v:
    a combination shot of both dice, a direct shot after which the other die can still be played,
    or a double's shot after which the rest of its ``nd`` steps can be played. False = no proof
    (``_roll_hits`` decides). ``w`` is int8 scratch of 25."""
    o0 = 0
    for i in range(6, 25):
        o0 += h[i]
    for s in range(23, -1, -1):
        if h[s] == 0:
            continue
        if a == b:
            t = s
            j = 0
            hit = False
            while j < nd:
                t2 = t - a
                if t2 < 0 or v[23 - t2] >= 2:
                    break
                j += 1
                t = t2
                if v[23 - t] == 1:
                    hit = True
                    break
            if not hit:
                continue
            if j == nd:
                return True
            w[:] = h
            w[s] -= 1
            w[t] += 1
            o = o0 - (1 if s >= 6 and t < 6 else 0)
            need = nd - j
            while need > 0:
                moved = False
                for s2 in range(24, -1, -1):
                    t2 = _dest(w, v, s2, a, o)
                    if t2 != -2:
                        o = _step(w, s2, t2, o)
                        moved = True
                        break
                if not moved:
                    break
                need -= 1
            if need == 0:
                return True
            continue
        for order in range(2):
            x = a if order == 0 else b
            y = b if order == 0 else a
            t1 = s - x
            if t1 < 0 or v[23 - t1] >= 2:
                continue
            t2 = t1 - y
            if v[23 - t1] == 1:                  # a direct shot with x: is y still playable?
                if t2 >= 0 and v[23 - t2] < 2:
                    return True
                w[:] = h
                o = _step(w, s, t1, o0)
                for s2 in range(24, -1, -1):
                    if _dest(w, v, s2, y, o) != -2:
                        return True
            elif t2 >= 0 and v[23 - t2] == 1:    # a combination shot: both dice, always legal
                return True
    return False


@njit(cache=True)
def _sure_nondoubles(h, v):
    """The non-double rolls proven to hit by some legal play of h (no checker on its bar): a
    combination shot (both dice, always legal), or a direct shot with one die after which the other
    can still be played, by the hitter going on or by a checker that could play it before (moving
    one checker down never makes another's step illegal: blocks are the victim's and do not
    change, the count outside home only falls). A bitmask of ``_roll_bit``."""
    o0 = 0
    for i in range(6, 25):
        o0 += h[i]
    play = np.zeros(7, np.int64)     # play[o]: bitmask of the sources with a legal step of o
    have_play = False
    sure = np.int64(0)
    for t in range(24):
        if v[23 - t] != 1:
            continue
        for s in range(t + 1, 24):
            if h[s] == 0:
                continue
            dl = s - t
            if dl <= 6:
                for o in range(1, 7):
                    if o == dl:
                        continue
                    bit = _roll_bit(max(dl, o), min(dl, o))
                    if sure & bit:
                        continue
                    c = t - o
                    ok = c >= 0 and v[23 - c] < 2
                    if not ok:
                        if not have_play:
                            for s2 in range(24):
                                if h[s2] > 0:
                                    for o2 in range(1, 7):
                                        if _dest(h, v, s2, o2, o0) != -2:
                                            play[o2] |= np.int64(1) << np.int64(s2)
                            have_play = True
                        me = np.int64(1) << np.int64(s)
                        pm = play[o]
                        ok = (pm & ~me) != 0 or ((pm & me) != 0 and h[s] >= 2)
                    if ok:
                        sure |= bit
            if 3 <= dl <= 11:
                for a in range(dl // 2 + 1, 7):
                    b = dl - a
                    if b < 1 or b >= a:
                        continue
                    if v[23 - (t + a)] < 2 or v[23 - (t + b)] < 2:
                        sure |= _roll_bit(a, b)
    return sure


@njit(cache=True)
def shots_against_search(v, h, work):
    """``shots_against`` by the roll-by-roll search (``_shot_candidates``, ``_sure_nondoubles``,
    ``_sure_hit``, then ``_roll_hits`` / ``_double_hits``): the slower, plainer statement of the same
    count, kept as the reference ``shots_against`` is tested against. ``work`` is int8 scratch of 50."""
    mask = _shot_candidates(h, v)
    if mask == 0:
        return 0
    n = 0
    k = h[24]
    sure = _sure_nondoubles(h, v) if k == 0 else np.int64(0)
    for a in range(1, 7):
        for b in range(1, a + 1):
            bit = _roll_bit(a, b)
            if not mask & bit:
                continue
            if a != b:
                if k >= 2:        # both dice can only enter: a hit iff an entry point holds a blot
                    hit = _hits_at(v, 24 - a) or _hits_at(v, 24 - b)
                elif sure & bit:
                    hit = True
                else:
                    work[:25] = h
                    hit = _roll_hits(work[:25], v, a, b)
            else:
                e = 24 - a        # the entry point
                if k == 0:
                    hit = _sure_hit(h, v, a, a, work[:25], 4)
                    if not hit:
                        work[:25] = h
                        hit = _double_hits(work[:25], v, a, 4)
                elif v[23 - e] >= 2:
                    hit = False   # nothing can be played
                elif k >= 4 or v[23 - e] == 1:
                    hit = v[23 - e] == 1   # entering hits, in every play
                else:             # the k entries are forced; then 4 - k free steps
                    ent = work[25:]
                    ent[:] = h
                    ent[24] = 0
                    ent[e] += k
                    hit = _sure_hit(ent, v, a, a, work[:25], 4 - k)
                    if not hit:
                        work[:25] = ent
                        hit = _double_hits(work[:25], v, a, 4 - k)
            if hit:
                n += 1 if a == b else 2
    return n


_LOW24 = (1 << 24) - 1


@njit(cache=True, inline="always")
def _two_bits(m):
    """Whether the bitmask m has at least two bits set."""
    return (m & (m - np.int64(1))) != 0


@njit(cache=True, inline="always")
def _others_play(src, p, m2):
    """Whether, for some hitter source s in ``src``, another checker can make the step whose legal
    sources (in the position before) are ``p``: a source other than s, or s itself holding 2+
    checkers (``m2``)."""
    if p == 0 or src == 0:
        return False
    return _two_bits(p) or (src & ~p) != 0 or (src & p & m2) != 0


@njit(cache=True, inline="always")
def _nondouble_hits(h, v, occ, m2, opn, blt, hi, a, b):
    """Whether some legal play of the non-double (a, b) by h, no checker on its bar, hits a blot of v
    (bitmasks over the hitter's indices 0..23: ``occ`` its points, ``m2`` those with 2+ checkers,
    ``opn`` the points v does not block, ``blt`` v's blots; ``hi`` the highest occupied index).
    A combination shot plays both dice, so it is legal; a direct shot with one die is when the other
    die can still be played by a checker that could play it before (moving a checker down never
    makes another's step illegal: blocks are the victim's and do not change, the count outside home
    only falls). Otherwise (the other die only playable by the hitter bearing off, or by a bear-off
    the move enables, or not at all) the exact ``_roll_hits`` decides."""
    if (occ & ((opn << a) | (opn << b)) & (blt << (a + b))) != 0:
        return True
    sa = occ & (blt << a)
    sb = occ & (blt << b)
    if sa == 0 and sb == 0:
        return False
    pa = occ & (opn << a)
    pb = occ & (opn << b)
    if (occ >> 6) == 0:       # all home: bear-offs, the exact die or a larger one from the highest point
        if (occ >> (a - 1)) & 1:
            pa |= np.int64(1) << np.int64(a - 1)
        elif hi < a - 1:
            pa |= np.int64(1) << np.int64(hi)
        if (occ >> (b - 1)) & 1:
            pb |= np.int64(1) << np.int64(b - 1)
        elif hi < b - 1:
            pb |= np.int64(1) << np.int64(hi)
    if _others_play(sa, pb, m2) or _others_play(sb, pa, m2):
        return True
    return _roll_hits(h.copy(), v, a, b)


@njit(cache=True, inline="always")
def _bar1_hits(occ, opn, blt, a, b):
    """Whether some legal play of the non-double (a, b) hits, by a hitter with exactly one checker on
    its bar (``occ`` its board points, ``opn`` / ``blt`` as in ``_nondouble_hits``). The first die
    played must enter (index 24 - x); the second is then playable by the entered checker (its
    landing is on the board) or another one (no bear-off: the entered checker is not home). With
    both dice playable in some order, a play hits iff its entry or its second step lands on a blot;
    else the one die played is the higher if it can enter, and hits iff it enters on a blot."""
    any2 = False
    ea = False
    eb = False
    for order in range(2):
        x = a if order == 0 else b
        y = b if order == 0 else a
        e = 24 - x
        if ((opn >> e) & 1) == 0:
            continue
        if order == 0:
            ea = True
        else:
            eb = True
        q = ((opn >> (e - y)) & 1) != 0 or (occ & (opn << y)) != 0
        if not q:
            continue
        any2 = True
        if ((blt >> e) & 1) != 0 or ((blt >> (e - y)) & 1) != 0 or (occ & (blt << y)) != 0:
            return True
    if any2:
        return False
    if ea:
        return ((blt >> (24 - a)) & 1) != 0
    if eb:
        return ((blt >> (24 - b)) & 1) != 0
    return False


@njit(cache=True, inline="always")
def _bits_upto(m, cap):
    """The number of bits set in m, counted up to ``cap``."""
    n = 0
    while m != 0 and n < cap:
        m &= m - np.int64(1)
        n += 1
    return n


@njit(cache=True, inline="always")
def _double_walks(occ, m2, opn, blt, d, nd):
    """(sure, any) for the double d with ``nd`` free steps (no checker on the bar; ``occ``, ``m2``,
    ``opn``, ``blt`` as in ``_nondouble_hits``). ``any``: some checker meets a blot within nd steps
    over open points (without it no play hits). ``sure``: besides, the checkers can make at least nd
    steps on the board in all (each along its own open points, counted as a lower bound: one or two
    checkers a point), so the hitter's walk and nd minus its length others' (or its own further)
    steps make a legal play of every step that hits: with no checker on the bar a step on the board
    needs only its source and an open landing, and blocks never change. No proof (``sure`` False
    with ``any``) sends the roll to the exact search."""
    cur = occ
    anyh = np.int64(0)
    cnt = 0
    for i in range(1, nd + 1):
        sh = np.int64(i * d)
        cur &= opn << sh
        if cur == 0:
            break
        anyh |= cur & (blt << sh)
        if cnt < nd:
            cnt += _bits_upto(cur, nd - cnt)
        if cnt < nd:
            cnt += _bits_upto(cur & m2, nd - cnt)
    return anyh != 0 and cnt >= nd, anyh != 0


@njit(cache=True)
def _double_search(h, v, d, k):
    """The exact decision of the double d for ``shots_against``'s rare undecided cases: h with k
    (0..3) checkers on its bar whose entry point is open and holds no blot; the k entries are forced,
    then 4 - k free steps (``_sure_hit``, then ``_double_hits``)."""
    ent = h.copy()
    if k > 0:
        ent[24] = 0
        ent[24 - d] += k
    w = np.empty(25, np.int8)
    if _sure_hit(ent, v, d, d, w, 4 - k):
        return True
    return _double_hits(ent, v, d, 4 - k)


@njit(cache=True, inline="always")
def _step_sources(occ, opn, hi, d):
    """The hitter's sources with a legal step of d when none of its checkers is on the bar (masks as
    in ``_nondouble_hits``): a landing on an open point, or, all checkers home, a bear-off with
    the exact die or a larger one from the highest point."""
    p = occ & (opn << np.int64(d))
    if (occ >> 6) == 0:
        if (occ >> np.int64(d - 1)) & 1:
            p |= np.int64(1) << np.int64(d - 1)
        elif hi < d - 1:
            p |= np.int64(1) << np.int64(hi)
    return p


@njit(cache=True, inline="always")
def _shots_of_masks(v, h, k, occ, m2, opn, blt, dist, hi):
    """``shots_against`` from the masks over the hitter's indices 0..23 (``occ`` its points, ``m2``
    those with 2+ checkers, ``opn`` the points the victim does not block, ``blt`` the victim's
    blots), ``k`` the hitter's checkers on the bar, ``hi`` its highest point index (-1: none) and
    ``dist``: bit dl set where some checker of the hitter, the bar (index 24) included, lies dl pips
    behind a blot. A roll is looked at only if one of its dice, their sum or a double's multiple
    is such a distance; rows v and h are read by the rare exact searches only."""
    if dist == 0:
        return 0
    n = 0
    if k == 0:
        c1 = occ & (opn << 1)
        c2 = occ & (opn << 2)
        c3 = occ & (opn << 3)
        c4 = occ & (opn << 4)
        c5 = occ & (opn << 5)
        c6 = occ & (opn << 6)
        cs = (c1, c2, c3, c4, c5, c6)         # sources with a step of d onto the board, d = 1..6
        ss = (occ & (blt << 1), occ & (blt << 2), occ & (blt << 3), occ & (blt << 4),
              occ & (blt << 5), occ & (blt << 6))   # sources of a direct shot of d
        if (occ >> 6) == 0:
            ps = (_step_sources(occ, opn, hi, 1), _step_sources(occ, opn, hi, 2),
                  _step_sources(occ, opn, hi, 3), _step_sources(occ, opn, hi, 4),
                  _step_sources(occ, opn, hi, 5), _step_sources(occ, opn, hi, 6))
        else:
            ps = cs
        for a in range(1, 7):
            ca = cs[a - 1]
            sa = ss[a - 1]
            pa = ps[a - 1]
            da = (dist >> a) & 1
            for b in range(1, a):
                if ((da | (dist >> b) | (dist >> (a + b))) & 1) == 0:
                    continue
                # _nondouble_hits, with the dice's masks computed once
                if ((ca | cs[b - 1]) & (blt << (a + b))) != 0:
                    n += 2
                    continue
                sb = ss[b - 1]
                if sa == 0 and sb == 0:
                    continue
                if _others_play(sa, ps[b - 1], m2) or _others_play(sb, pa, m2) or _roll_hits(h.copy(), v, a, b):
                    n += 2
            if ((da | (dist >> (2 * a)) | (dist >> (3 * a)) | (dist >> (4 * a))) & 1) == 0:
                continue
            sure, anyh = _double_walks(occ, m2, opn, blt, a, 4)
            if sure or (anyh and _double_search(h, v, a, 0)):
                n += 1
        return n
    for a in range(1, 7):
        da = (dist >> a) & 1
        for b in range(1, a):
            if ((da | (dist >> b) | (dist >> (a + b))) & 1) == 0:
                continue
            if k == 1:
                hit = _bar1_hits(occ, opn, blt, a, b)
            else:                 # both dice can only enter: a hit iff an entry point holds a blot
                hit = ((blt >> (24 - a)) & 1) != 0 or ((blt >> (24 - b)) & 1) != 0
            if hit:
                n += 2
        if ((da | (dist >> (2 * a)) | (dist >> (3 * a)) | (dist >> (4 * a))) & 1) == 0:
            continue
        e = 24 - a                # the double a-a; e its entry point
        if ((opn >> e) & 1) == 0:
            hit = False           # nothing can be played
        elif k >= 4 or ((blt >> e) & 1) != 0:
            hit = ((blt >> e) & 1) != 0   # entering hits, in every play
        else:                     # the k entries are forced; then 4 - k free steps
            eb = np.int64(1) << np.int64(e)
            e2 = eb if h[e] + k >= 2 else np.int64(0)
            sure, anyh = _double_walks(occ | eb, m2 | e2, opn, blt, a, 4 - k)
            hit = sure or (anyh and _double_search(h, v, a, k))
        if hit:
            n += 1
    return n


@njit(cache=True)
def shots_against(v, h, work=None):
    """The number of the 36 rolls with which the hitter ``h`` (own numbering) can hit at least one
    blot (a single checker on a point) of the victim ``v`` on its next roll, direct or combination
    shots, from the bar first: a roll counts when some legal play of it (``gen_moves``' rules)
    hits. (``work`` is not needed: the rare exact searches take their own scratch.)

    Bitmasks of the hitter's points, the open points and the blots decide nearly every roll in a few
    operations (``_shots_of_masks``: ``_nondouble_hits``' rules, ``_bar1_hits``, ``_double_walks``)
    after a filter on the distances from the hitter's checkers to the blots; the rare rest goes to
    the exact searches that ``shots_against_search`` makes for every roll (``_roll_hits``,
    ``_sure_hit``, ``_double_hits``)."""
    k = h[24]
    occ = np.int64(k > 0) << np.int64(24)   # the bar, for the distances
    m2 = np.int64(0)
    blk = np.int64(0)
    blt = np.int64(0)
    dist = np.int64(0)
    hi = -1
    for t in range(23, -1, -1):   # without branches: these masks are on every encoding's path
        c = h[t]
        x = v[23 - t]
        sh = np.int64(t)
        occ |= np.int64(c > 0) << sh
        hi = max(hi, (t + 1) * np.int64(c > 0) - 1)
        m2 |= np.int64(c > 1) << sh
        blk |= np.int64(x > 1) << sh
        bl = np.int64(x == 1)
        blt |= bl << sh
        dist |= (occ >> sh) & -bl
    return _shots_of_masks(v, h, k, occ & _LOW24, m2, ~blk & _LOW24, blt, dist, hi)


@njit(cache=True, inline="always")
def _run_length(m):
    """The longest run of consecutive set bits in m, at most 6."""
    n = 0
    while m != 0 and n < 6:
        m &= m >> np.int64(1)
        n += 1
    return n


@njit(cache=True)
def features_v3_parts(p0, p1, out):
    """``features_v3`` feature by feature (``pip_of``, ``in_contact``, ``shots_against_search``,
    ``longest_prime``, ``home_points``, ``back_checkers``): the plain statement the one-pass
    ``features_v3`` is tested against."""
    out[0] = pip_of(p0) / 167.0
    out[1] = pip_of(p1) / 167.0
    c = in_contact(p0, p1)
    out[2] = 1.0 if c else 0.0
    if c:
        work = np.empty(50, np.int8)
        out[3] = shots_against_search(p0, p1, work) / 36.0
        out[4] = shots_against_search(p1, p0, work) / 36.0
    else:
        out[3] = 0.0
        out[4] = 0.0
    out[5] = longest_prime(p0) / 6.0
    out[6] = longest_prime(p1) / 6.0
    out[7] = home_points(p0) / 6.0
    out[8] = home_points(p1) / 6.0
    out[9] = min(back_checkers(p0), 5) / 5.0
    out[10] = min(back_checkers(p1), 5) / 5.0


@njit(cache=True)
def features_v3(p0, p1, out):
    """tesauro211_v3's 11 features of (p0, p1) into out[0:11], player 0's then player 1's:
    [0] / [1] pip count / 167, [2] contact (``in_contact``), [3] / [4] shots against the side
    (``shots_against``) / 36, [5] / [6] longest prime / 6, [7] / [8] made home points / 6,
    [9] / [10] back checkers (opponent's home board and bar) / 5, at most 1.

    One pass over the 24 points gathers every count and both sides' shot masks (each side's in its
    own numbering: player 0's index t is player 1's 23 - t); ``features_v3_parts`` computes the
    same values one feature at a time."""
    k0 = p0[24]
    k1 = p1[24]
    pip0 = np.int64(25) * k0
    pip1 = np.int64(25) * k1
    back0 = np.int64(k0)
    back1 = np.int64(k1)
    occ0 = np.int64(k0 > 0) << np.int64(24)   # hitter p0's masks, p0's numbering (bar for distances)
    occ1 = np.int64(0)                         # hitter p1's, p1's numbering (its bar added after)
    m20 = np.int64(0)
    m21 = np.int64(0)
    blk0 = np.int64(0)
    blk1 = np.int64(0)
    blt0 = np.int64(0)        # player 1's blots in player 0's numbering: the blots p0 hits
    blt1 = np.int64(0)        # player 0's blots in player 1's numbering
    rb0 = np.int64(0)         # player 0's blots in player 0's numbering, for p1's distances
    dist0 = np.int64(0)
    dist1 = np.int64(0)
    hi0 = -1
    lo1 = 24                  # the lowest p0 index holding a checker of p1
    for t in range(23, -1, -1):
        c0 = p0[t]
        u = 23 - t
        c1 = p1[u]
        st = np.int64(t)
        su = np.int64(u)
        pip0 += (t + 1) * np.int64(c0)
        pip1 += (u + 1) * np.int64(c1)
        if t >= 18:
            back0 += c0
        if u >= 18:
            back1 += c1
        o0 = np.int64(c0 > 0)
        o1 = np.int64(c1 > 0)
        occ0 |= o0 << st
        occ1 |= o1 << su
        hi0 = max(hi0, (t + 1) * o0 - 1)
        lo1 = min(lo1, t + (1 - o1) * 24)
        d0 = np.int64(c0 > 1)
        d1 = np.int64(c1 > 1)
        m20 |= d0 << st
        m21 |= d1 << su
        blk0 |= d1 << st                      # p1's points, the blocks p0 meets
        blk1 |= d0 << su
        b0 = np.int64(c0 == 1)
        b1 = np.int64(c1 == 1)
        blt0 |= b1 << st
        blt1 |= b0 << su
        rb0 |= b0 << st
        dist0 |= (occ0 >> st) & -b1           # p0's checkers behind (above) p1's blot here
        dist1 |= (rb0 >> st) & -o1            # p0's blots above t: behind, for p1's checker here
    if k1 > 0:
        dist1 |= rb0 << np.int64(1)           # from p1's bar (its index 24) to p0's blot at index t': 24 - (23 - t')
    out[0] = pip0 / 167.0
    out[1] = pip1 / 167.0
    r0 = 24 if k0 > 0 else hi0                # rearmost checkers (in_contact)
    r1 = 24 if k1 > 0 else (23 - lo1 if lo1 < 24 else -1)
    c = r0 >= 0 and r1 >= 0 and r0 > 23 - r1
    out[2] = 1.0 if c else 0.0
    if c:
        occ0 &= _LOW24
        hi1 = 23 - lo1 if lo1 < 24 else -1
        out[3] = _shots_of_masks(p0, p1, k1, occ1, m21, ~blk1 & _LOW24, blt1, dist1, hi1) / 36.0
        out[4] = _shots_of_masks(p1, p0, k0, occ0, m20, ~blk0 & _LOW24, blt0, dist0, hi0) / 36.0
    else:                      # no contact: nobody can reach the other's checkers
        out[3] = 0.0
        out[4] = 0.0
    out[5] = _run_length(m20 & _LOW24) / 6.0
    out[6] = _run_length(m21 & _LOW24) / 6.0
    out[7] = _bits_upto(m20 & 63, 6) / 6.0
    out[8] = _bits_upto(m21 & 63, 6) / 6.0
    out[9] = min(back0, 5) / 5.0
    out[10] = min(back1, 5) / 5.0


@njit(cache=True)
def encode_row_v3(p0, p1, turn, out):
    """tesauro211_v3: ``encode_row_v2``'s 200 inputs, then [200:211] = ``features_v3``."""
    encode_row_v2(p0, p1, turn, out)
    features_v3(p0, p1, out[N_INPUTS_V2:])


@njit(cache=True, inline="always")
def encode_into(p0, p1, turn, out):
    """The encoding the row's length names: 198 (tesauro198_v1), 200 (tesauro200_v2) or
    211 (tesauro211_v3)."""
    n = out.shape[0]
    if n == N_INPUTS_V3:
        encode_row_v3(p0, p1, turn, out)
    elif n == N_INPUTS_V2:
        encode_row_v2(p0, p1, turn, out)
    else:
        encode_row(p0, p1, turn, out)


@njit(cache=True)
def encode_batch(boards, turns, out):
    """boards (n, 2, 25) int8 (row p = player p in own numbering), turns (n,) player to move;
    out (n, 198), (n, 200) or (n, 211) picks the encoding."""
    for r in range(boards.shape[0]):
        encode_into(boards[r, 0], boards[r, 1], turns[r], out[r])


@njit(cache=True)
def make_consistent(p0, p1, y):
    """The rules every set of heads obeys (tesauro200_v2 and tesauro211_v3), applied in place to player-0 heads y:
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
    tesauro200_v2 and tesauro211_v3 and exact where the play ends the game; the best for the mover by equity or, with
    probability eps, a uniformly random play. Returns (heads (n, 5), index of the play)."""
    for m in range(n):
        if turn == 0:
            encode_into(out_me[m], out_opp[m], 1, X[m])
        else:
            encode_into(out_opp[m], out_me[m], 0, X[m])
    Y = forward(W1, b1, W2, b2, X[:n])
    if consistent_inputs(X.shape[1]):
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
    A net of 200 inputs is on tesauro200_v2, one of 211 on tesauro211_v3: their heads are made
    consistent (``make_consistent``) before they are compared or used as targets.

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
