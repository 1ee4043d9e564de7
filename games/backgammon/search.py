"""Fast 1-, 2- and 3-ply search for backgammon: move generation, encoding and the 198-H-5 (or
200-H-5, tesauro200_v2 with its consistent heads, or 211-H-5, tesauro211_v3 with its hand-made features
and consistent heads) forward pass all in numba, on the same weights as the generic ``td:`` agent.

Ply convention (engine.search): **1-ply** = greedy over afterstates; **2-ply** = for each kept
candidate, the average over the 21 distinct rolls of the opponent's best 1-ply reply; **3-ply** =
for each kept candidate and roll, the opponent's kept replies (ranked at 1-ply, filtered) each
valued by the average over our 21 rolls of our best 1-ply play, the opponent taking its best.

Move filter (gnubg style): at the root the candidates are ranked at 1-ply and at most ``keep``
within ``margin`` equity of the best are searched deeper; inside a 3-ply search the opponent's
replies are filtered the same way with ``deep_keep`` / ``deep_margin`` (fewer and narrower by
default). ``margin=None`` means no margin. With the same settings the values equal those of the
generic ``engine.search.Expectimax`` (tests/test_backgammon_search.py checks this); the generic
search applies one margin everywhere, so compare with ``deep_margin == margin``.

Values are cubeless money equity, exact (+-1, 2, 3) for afterstates that end the game.
"""
from __future__ import annotations

from typing import Any, NamedTuple, Sequence

import numpy as np
from numba import njit

from engine.game import TdplayError
from engine.search import Limits, SearchResult

from . import kernels as K
from .cube import _decide, _efficiency, _cubeful, _win_values
from .game import ROLLS

_ROLL_D1 = np.array([r[0][0] for r in ROLLS], np.int64)
_ROLL_D2 = np.array([r[0][1] for r in ROLLS], np.int64)
_ROLL_P = np.array([r[1] for r in ROLLS], np.float64)
_LEVELS = 3      # move-generation workspaces: root-level replies, their replies, ours
_CAP = K.MAX_MOVES

# default filters: gnubg's "normal"/"world class" style
ROOT_KEEP, ROOT_MARGIN = 8, 0.16
DEEP_KEEP, DEEP_MARGIN = 2, 0.04


# player-0 value of player-0 heads (win, wg, wbg, lg, lbg) as eq[0] + eq[1:] . heads: cubeless money
# equity 2w - 1 + wg + wbg - lg - lbg; a match score gives other weights (``match.equity_weights``)
MONEY_WEIGHTS = np.array([-1.0, 2.0, 1.0, 1.0, -1.0, -1.0])


class SearchWorkspace(NamedTuple):
    """Buffers of the search kernels, by name: one move-generation workspace per level (the fields
    of ``kernels.Workspace``, each with a leading level axis: 0 = the root's replies, 1 = their
    replies, 2 = ours) plus the forward-pass scratch and the node counter."""

    out_me: np.ndarray        # (L, cap, 25) int8: the mover's row after each generated play
    out_opp: np.ndarray       # (L, cap, 25) int8: the opponent's row after each play
    out_steps: np.ndarray     # (L, cap, 4, 2) int8: each play's checker steps
    out_nsteps: np.ndarray    # (L, cap) int8
    hk1: np.ndarray           # (L, hash) int64: duplicate-afterstate hash, keys and generation
    hk2: np.ndarray
    hgen: np.ndarray
    st: np.ndarray            # (L, 4) int64: move generation state
    stk_me: np.ndarray        # (L, 5, 25) int8: depth-first stacks
    stk_opp: np.ndarray
    src: np.ndarray           # (L, 5) int64
    anych: np.ndarray         # (L, 5) bool
    steps: np.ndarray         # (L, 4, 2) int8
    dice: np.ndarray          # (L, 4) int64
    pre: np.ndarray           # (1 + L, H) float64: hidden pre-activations, [0] scratch, [1 + lv] base of level lv
    feats: np.ndarray         # (1 + L, N_FEATURES_V3) float64: tesauro211_v3's features, laid out as ``pre``
    values: np.ndarray        # (L, cap) float64: player-0 values of each level's plays
    hidden: np.ndarray        # (H,) float64: hidden activations
    order: np.ndarray         # (cap,) int64: filter order scratch
    nodes: np.ndarray         # (1,) int64: net evaluations so far
    heads: np.ndarray         # (5,) float64: one evaluation's heads (made consistent on v2 and v3)
    eq: np.ndarray            # (6,) float64: player-0 value = eq[0] + eq[1:] . heads (money: MONEY_WEIGHTS)


def make_workspace(hidden: int) -> SearchWorkspace:
    """Fresh buffers for a net of ``hidden`` units."""
    L, cap, hs = _LEVELS, _CAP, K._HASH_SIZE
    return SearchWorkspace(
        out_me=np.zeros((L, cap, 25), np.int8), out_opp=np.zeros((L, cap, 25), np.int8),
        out_steps=np.zeros((L, cap, 4, 2), np.int8), out_nsteps=np.zeros((L, cap), np.int8),
        hk1=np.zeros((L, hs), np.int64), hk2=np.zeros((L, hs), np.int64), hgen=np.zeros((L, hs), np.int64),
        st=np.zeros((L, 4), np.int64), stk_me=np.zeros((L, 5, 25), np.int8),
        stk_opp=np.zeros((L, 5, 25), np.int8), src=np.zeros((L, 5), np.int64),
        anych=np.zeros((L, 5), np.bool_), steps=np.zeros((L, 4, 2), np.int8), dice=np.zeros((L, 4), np.int64),
        pre=np.zeros((1 + L, hidden), np.float64), feats=np.zeros((1 + L, K.N_FEATURES_V3), np.float64),
        values=np.zeros((L, cap), np.float64),
        hidden=np.zeros(hidden, np.float64), order=np.zeros(cap, np.int64), nodes=np.zeros(1, np.int64),
        heads=np.zeros(5, np.float64), eq=MONEY_WEIGHTS.copy())


@njit(cache=True)
def _gen(ws, lv, me, opp, d1, d2):
    return K.gen_moves(me, opp, d1, d2, ws.out_me[lv], ws.out_opp[lv], ws.out_steps[lv],
                       ws.out_nsteps[lv], ws.hk1[lv], ws.hk2[lv], ws.hgen[lv], ws.st[lv], ws.stk_me[lv],
                       ws.stk_opp[lv], ws.src[lv], ws.anych[lv], ws.steps[lv], ws.dice[lv])


@njit(cache=True, inline="always")
def _unit(n, u):
    """Tesauro unit ``u`` (0..3) of a point holding ``n`` checkers: n>=1, n>=2, n>=3, (n-3)/2."""
    if u < 3:
        return 1.0 if n > u else 0.0
    return (n - 3) / 2.0 if n > 3 else 0.0


@njit(cache=True, fastmath=True)
def _add_row(W1T, i, d, acc):
    row = W1T[i]
    for j in range(acc.shape[0]):
        acc[j] += d * row[j]


@njit(cache=True)
def _point_delta(W1T, old, new, base, acc):
    for u in range(4):
        d = _unit(new, u) - _unit(old, u)
        if d != 0.0:
            _add_row(W1T, base + u, d, acc)


@njit(cache=True)
def _pre_full(W1T, b1, p0, p1, to_move, acc, feat):
    """Hidden pre-activations b1 + W1 x of the encoding (the input count of W1T names it) of
    (p0, p1, to_move); on tesauro211_v3 its features are left in ``feat`` for ``_pre_delta``."""
    for j in range(acc.shape[0]):
        acc[j] = b1[j]
    n0 = 0
    n1 = 0
    for a in range(24):
        c0 = p0[a]
        c1 = p1[23 - a]
        n0 += c0
        n1 += c1
        if c0 > 0:
            _point_delta(W1T, 0, c0, 4 * a, acc)
        if c1 > 0:
            _point_delta(W1T, 0, c1, 98 + 4 * a, acc)
    n0 += p0[24]
    n1 += p1[24]
    if p0[24] > 0:
        _add_row(W1T, 96, p0[24] / 2.0, acc)
    if n0 < 15:
        _add_row(W1T, 97, (15 - n0) / 15.0, acc)
    if p1[24] > 0:
        _add_row(W1T, 194, p1[24] / 2.0, acc)
    if n1 < 15:
        _add_row(W1T, 195, (15 - n1) / 15.0, acc)
    _add_row(W1T, 196 if to_move == 0 else 197, 1.0, acc)
    if K.has_bg_flags(W1T.shape[0]):     # tesauro200_v2's flags (also tesauro211_v3's)
        if K.can_be_backgammoned(p0):
            _add_row(W1T, 198, 1.0, acc)
        if K.can_be_backgammoned(p1):
            _add_row(W1T, 199, 1.0, acc)
    if W1T.shape[0] == K.N_INPUTS_V3:   # tesauro211_v3's features
        K.features_v3(p0, p1, feat)
        for i in range(K.N_FEATURES_V3):
            if feat[i] != 0.0:
                _add_row(W1T, K.N_INPUTS_V2 + i, feat[i], acc)


@njit(cache=True)
def _pre_delta(W1T, base, b0, b1r, p0, p1, acc, bfeat, feat):
    """Pre-activations of (p0, p1) from those (``base``) of (b0, b1r) with the same side to move:
    only the inputs of points whose counts differ are touched. tesauro211_v3's features are global:
    those of (p0, p1) are computed into ``feat`` (``K.features_v3``: one pass over the points and
    the shots' bitmasks, about twice v2's whole encoding) and the rows of their change from the
    base's (``bfeat``, left by ``_pre_full``) added."""
    for j in range(acc.shape[0]):
        acc[j] = base[j]
    s0 = 0
    s1 = 0
    t0 = 0
    t1 = 0
    for a in range(24):
        o0 = b0[a]
        c0 = p0[a]
        o1 = b1r[23 - a]
        c1 = p1[23 - a]
        s0 += o0
        t0 += c0
        s1 += o1
        t1 += c1
        if c0 != o0:
            _point_delta(W1T, o0, c0, 4 * a, acc)
        if c1 != o1:
            _point_delta(W1T, o1, c1, 98 + 4 * a, acc)
    s0 += b0[24]
    t0 += p0[24]
    s1 += b1r[24]
    t1 += p1[24]
    if p0[24] != b0[24]:
        _add_row(W1T, 96, (p0[24] - b0[24]) / 2.0, acc)
    if t0 != s0:
        _add_row(W1T, 97, (s0 - t0) / 15.0, acc)
    if p1[24] != b1r[24]:
        _add_row(W1T, 194, (p1[24] - b1r[24]) / 2.0, acc)
    if t1 != s1:
        _add_row(W1T, 195, (s1 - t1) / 15.0, acc)
    if K.has_bg_flags(W1T.shape[0]):     # tesauro200_v2's flags (also tesauro211_v3's)
        f = K.can_be_backgammoned(p0) - K.can_be_backgammoned(b0)
        if f != 0:
            _add_row(W1T, 198, float(f), acc)
        f = K.can_be_backgammoned(p1) - K.can_be_backgammoned(b1r)
        if f != 0:
            _add_row(W1T, 199, float(f), acc)
    if W1T.shape[0] == K.N_INPUTS_V3:   # tesauro211_v3's features
        K.features_v3(p0, p1, feat)
        for i in range(K.N_FEATURES_V3):
            d = feat[i] - bfeat[i]
            if d != 0.0:
                _add_row(W1T, K.N_INPUTS_V2 + i, d, acc)


@njit(cache=True, fastmath=True)
def _heads_of_pre(W2, b2, acc, h, y, p0, p1, consistent):
    """Player-0 heads (into ``y``) of position (p0, p1) from its hidden pre-activations: sigmoid
    hidden, five sigmoid heads, made consistent when ``consistent`` (tesauro200_v2, tesauro211_v3)."""
    H = acc.shape[0]
    for j in range(H):
        h[j] = 1.0 / (1.0 + np.exp(-acc[j]))
    for k in range(5):
        a = b2[k]
        for j in range(H):
            a += W2[k, j] * h[j]
        y[k] = 1.0 / (1.0 + np.exp(-a))
    if consistent:
        K.make_consistent(p0, p1, y)


@njit(cache=True, fastmath=True)
def _equity_of_pre(W2, b2, acc, h, y, p0, p1, consistent, eq):
    """Player-0 value of position (p0, p1) from its hidden pre-activations (``_heads_of_pre``),
    weighted by ``eq`` (``MONEY_WEIGHTS``: cubeless money equity)."""
    _heads_of_pre(W2, b2, acc, h, y, p0, p1, consistent)
    return _weighted(eq, y)


@njit(cache=True, inline="always")
def _weighted(eq, y):
    """eq[0] + eq[1:] . y: the player-0 value of player-0 heads ``y``."""
    return eq[0] + eq[1] * y[0] + eq[2] * y[1] + eq[3] * y[2] + eq[4] * y[3] + eq[5] * y[4]


@njit(cache=True)
def _result_value0(eq, pts, mover):
    """Player-0 value of a game that ``mover`` has just won by ``pts`` (1, 2, 3) points: the value of
    its exact heads (money weights: +-pts)."""
    g = 1.0 if pts >= 2 else 0.0
    b = 1.0 if pts >= 3 else 0.0
    if mover == 0:
        return eq[0] + eq[1] + eq[2] * g + eq[3] * b
    return eq[0] + eq[4] * g + eq[5] * b


@njit(cache=True)
def _after_value0(W1T, b1, W2, b2, ws, me, opp, mover):
    """Player-0 value of the afterstate (mover's row ``me``, opponent's ``opp``; opponent to roll)."""
    s = 0
    for i in range(25):
        s += me[i]
    if s == 0:
        return _result_value0(ws.eq, K._result_points(me, opp), mover)
    acc = ws.pre[0]
    cons = K.consistent_inputs(W1T.shape[0])
    ws.nodes[0] += 1
    if mover == 0:
        _pre_full(W1T, b1, me, opp, 1, acc, ws.feats[0])
        return _equity_of_pre(W2, b2, acc, ws.hidden, ws.heads, me, opp, cons, ws.eq)
    _pre_full(W1T, b1, opp, me, 0, acc, ws.feats[0])
    return _equity_of_pre(W2, b2, acc, ws.hidden, ws.heads, opp, me, cons, ws.eq)


@njit(cache=True)
def _level_values(W1T, b1, W2, b2, ws, lv, n, me, opp, mover):
    """1-ply player-0 values of the n plays generated at level ``lv`` from (me, opp) into ws.values[lv],
    each net input computed incrementally from the position before the play."""
    vals = ws.values[lv]
    out_me = ws.out_me[lv]
    out_opp = ws.out_opp[lv]
    base = ws.pre[1 + lv]
    bfeat = ws.feats[1 + lv]
    acc = ws.pre[0]
    feat = ws.feats[0]
    h = ws.hidden
    cons = K.consistent_inputs(W1T.shape[0])
    if mover == 0:
        _pre_full(W1T, b1, me, opp, 1, base, bfeat)
    else:
        _pre_full(W1T, b1, opp, me, 0, base, bfeat)
    for k in range(n):
        nme = out_me[k]
        nopp = out_opp[k]
        s = 0
        for i in range(25):
            s += nme[i]
        if s == 0:
            vals[k] = _result_value0(ws.eq, K._result_points(nme, nopp), mover)
            continue
        if mover == 0:
            _pre_delta(W1T, base, me, opp, nme, nopp, acc, bfeat, feat)
            vals[k] = _equity_of_pre(W2, b2, acc, h, ws.heads, nme, nopp, cons, ws.eq)
        else:
            _pre_delta(W1T, base, opp, me, nopp, nme, acc, bfeat, feat)
            vals[k] = _equity_of_pre(W2, b2, acc, h, ws.heads, nopp, nme, cons, ws.eq)
    ws.nodes[0] += n


@njit(cache=True)
def _best1(W1T, b1, W2, b2, ws, lv, me, opp, mover, d1, d2):
    """Player-0 value of ``mover``'s best 1-ply play with (d1, d2)."""
    n = _gen(ws, lv, me, opp, d1, d2)
    _level_values(W1T, b1, W2, b2, ws, lv, n, me, opp, mover)
    vals = ws.values[lv]
    best = vals[0]
    for k in range(1, n):
        v = vals[k]
        if (mover == 0 and v > best) or (mover == 1 and v < best):
            best = v
    return best


@njit(cache=True)
def _chance_best1(W1T, b1, W2, b2, ws, lv, me, opp, mover, rd1, rd2, rp):
    """Player-0 value of a chance node, ``mover`` to roll: the average of its best 1-ply play."""
    tot = 0.0
    for r in range(rd1.shape[0]):
        tot += rp[r] * _best1(W1T, b1, W2, b2, ws, lv, me, opp, mover, rd1[r], rd2[r])
    return tot


@njit(cache=True)
def _filter(vals, n, mover, keep, margin, order):
    """Indices of the best ``keep`` plays for ``mover`` (stable: ties keep the lower index), cut to
    those within ``margin`` of the best (margin < 0: no margin). Returns how many, in ``order``."""
    if keep < 1:
        keep = 1
    if keep > n:
        keep = n
    cnt = 0
    best_s = 0.0
    for c in range(keep):
        bi = -1
        bs = 0.0
        for k in range(n):
            s = vals[k] if mover == 0 else -vals[k]
            taken = False
            for q in range(cnt):
                if order[q] == k:
                    taken = True
                    break
            if taken:
                continue
            if bi < 0 or s > bs:
                bi = k
                bs = s
        if c == 0:
            best_s = bs
        elif margin >= 0.0 and bs < best_s - margin:
            break
        order[cnt] = bi
        cnt += 1
    return cnt


@njit(cache=True)
def _chance_3(W1T, b1, W2, b2, ws, me, opp, mover, keep, margin, rd1, rd2, rp):
    """Player-0 value at 2 plies below a chance node: ``mover`` (to roll) answers each roll with its
    kept 1-ply plays, each valued by the other side's average best 1-ply reply; it takes the best."""
    tot = 0.0
    order = ws.order
    for r in range(rd1.shape[0]):
        n = _gen(ws, 1, me, opp, rd1[r], rd2[r])
        _level_values(W1T, b1, W2, b2, ws, 1, n, me, opp, mover)
        cnt = _filter(ws.values[1], n, mover, keep, margin, order)
        kept = order[:cnt].copy()   # level-1 buffers stay intact below (level 2 is used there)
        best = 0.0
        for q in range(cnt):
            k = kept[q]
            nme = ws.out_me[1][k]
            nopp = ws.out_opp[1][k]
            s = 0
            for i in range(25):
                s += nme[i]
            if s == 0:
                v = _result_value0(ws.eq, K._result_points(nme, nopp), mover)
            else:
                v = _chance_best1(W1T, b1, W2, b2, ws, 2, nopp, nme, 1 - mover, rd1, rd2, rp)
            if q == 0 or (mover == 0 and v > best) or (mover == 1 and v < best):
                best = v
        tot += rp[r] * best
    return tot


@njit(cache=True)
def afterstate_values(W1T, b1, W2, b2, ws, boards, mover, ply, keep, margin, rd1, rd2, rp):
    """Player-0 values of the afterstates ``boards`` (n, 2, 25) of ``mover``'s plays searched at
    ``ply`` (1 = the net's 1-ply value, 2 = average over the opponent's rolls of its best 1-ply
    reply, 3 = one more (chance, reply) layer with the (keep, margin) filter on its replies)."""
    n = boards.shape[0]
    out = np.empty(n, np.float64)
    for i in range(n):
        me = boards[i, mover]
        opp = boards[i, 1 - mover]
        s = 0
        for q in range(25):
            s += me[q]
        if s == 0 or ply <= 1:
            out[i] = _after_value0(W1T, b1, W2, b2, ws, me, opp, mover)
        elif ply == 2:
            out[i] = _chance_best1(W1T, b1, W2, b2, ws, 1, opp, me, 1 - mover, rd1, rd2, rp)
        else:
            out[i] = _chance_3(W1T, b1, W2, b2, ws, opp, me, 1 - mover, keep, margin, rd1, rd2, rp)
    return out


@njit(cache=True)
def static_heads(W1T, b1, W2, b2, ws, boards, movers, out):
    """The net's own player-0 heads of each afterstate (boards[i], movers[i] just played, the other to
    roll; exact 0/1 where the game is over): the cubeless chances before the roll with no search."""
    y = ws.heads
    acc = ws.pre[0]
    cons = K.consistent_inputs(W1T.shape[0])
    for i in range(boards.shape[0]):
        mover = movers[i]
        me = boards[i, mover]
        opp = boards[i, 1 - mover]
        s = 0
        for q in range(25):
            s += me[q]
        if s == 0:
            K._targets_into(mover, K._result_points(me, opp), y)
        elif mover == 0:
            _pre_full(W1T, b1, me, opp, 1, acc, ws.feats[0])
            _heads_of_pre(W2, b2, acc, ws.hidden, y, me, opp, cons)
        else:
            _pre_full(W1T, b1, opp, me, 0, acc, ws.feats[0])
            _heads_of_pre(W2, b2, acc, ws.hidden, y, opp, me, cons)
        for k in range(5):
            out[i, k] = y[k]


@njit(cache=True)
def _mean_best_heads(W1T, b1, W2, b2, ws, me, opp, roller, rd1, rd2, rp, out):
    """out = the player-0 heads of the position with ``roller`` to roll (``me`` its row, ``opp`` the
    other's) as the average over the 21 rolls of the heads of the roller's best 1-ply play (by equity;
    exact 0/1 where the play ends the game). Uses generation level 0 and the search scratch buffers."""
    y = ws.heads
    base = ws.pre[1]
    bfeat = ws.feats[1]
    acc = ws.pre[0]
    feat = ws.feats[0]
    h = ws.hidden
    cons = K.consistent_inputs(W1T.shape[0])
    best_y = np.empty(5, np.float64)
    if roller == 0:
        _pre_full(W1T, b1, me, opp, 1, base, bfeat)
    else:
        _pre_full(W1T, b1, opp, me, 0, base, bfeat)
    for k in range(5):
        out[k] = 0.0
    for r in range(rd1.shape[0]):
        n = _gen(ws, 0, me, opp, rd1[r], rd2[r])
        best = 0.0
        for m in range(n):
            nme = ws.out_me[0][m]
            nopp = ws.out_opp[0][m]
            s = 0
            for q in range(25):
                s += nme[q]
            if s == 0:
                K._targets_into(roller, K._result_points(nme, nopp), y)
            elif roller == 0:
                _pre_delta(W1T, base, me, opp, nme, nopp, acc, bfeat, feat)
                _heads_of_pre(W2, b2, acc, h, y, nme, nopp, cons)
            else:
                _pre_delta(W1T, base, opp, me, nopp, nme, acc, bfeat, feat)
                _heads_of_pre(W2, b2, acc, h, y, nopp, nme, cons)
            v = _weighted(ws.eq, y)
            if m == 0 or (roller == 0 and v > best) or (roller == 1 and v < best):
                best = v
                for k in range(5):
                    best_y[k] = y[k]
        ws.nodes[0] += n
        for k in range(5):
            out[k] += rp[r] * best_y[k]


@njit(cache=True)
def backup_heads(W1T, b1, W2, b2, ws, boards, movers, rd1, rd2, rp, out):
    """The 2-ply backup of each afterstate: out[i] = the player-0 heads of position i (boards[i] the
    rows of players 0 and 1, movers[i] the player who just played, the other to roll) as the
    average over the 21 rolls of the heads of the roller's best 1-ply reply (by equity; heads
    consistent on tesauro200_v2 and tesauro211_v3, exact 0/1 where the reply ends the game) — the self-play target
    that a search gives instead of one sampled roll."""
    for i in range(boards.shape[0]):
        roller = 1 - movers[i]
        _mean_best_heads(W1T, b1, W2, b2, ws, boards[i, roller], boards[i, 1 - roller], roller, rd1, rd2, rp, out[i])


@njit(cache=True)
def _trial_dice(t, p):
    """The roll of play ``p`` of trial ``t``: the first roll is the ordered pair t mod 36 (the 36 first
    rolls rotated), later ones come from numba's RNG."""
    if p == 0:
        return (t % 36) // 6 + 1, t % 6 + 1
    return np.random.randint(1, 7), np.random.randint(1, 7)


@njit(cache=True)
def _greedy_play(W1T, b1, W2, b2, ws, board, side, d1, d2, ply, rd1, rd2, rp):
    """Play ``side``'s best play with (d1, d2) on ``board`` (rows of players 0 and 1) in place, chosen
    as the search of that ``ply`` chooses it (1: the net's best afterstate; 2 and 3: the best
    ROOT_KEEP within ROOT_MARGIN at 1-ply, each searched one or two (chance, reply) layers deeper);
    True when it bears off the last checker."""
    me = board[side].copy()
    opp = board[1 - side].copy()
    n = _gen(ws, 0, me, opp, d1, d2)
    _level_values(W1T, b1, W2, b2, ws, 0, n, me, opp, side)
    vals = ws.values[0]
    best = 0
    for m in range(1, n):
        if (side == 0 and vals[m] > vals[best]) or (side == 1 and vals[m] < vals[best]):
            best = m
    if ply >= 2 and n > 1:
        cnt = _filter(vals, n, side, ROOT_KEEP, ROOT_MARGIN, ws.order)
        kept = ws.order[:cnt].copy()
        best_v = 0.0
        for q in range(cnt):
            k = kept[q]
            nme = ws.out_me[0][k]
            nopp = ws.out_opp[0][k]
            t = 0
            for i in range(25):
                t += nme[i]
            if t == 0:
                v = _result_value0(ws.eq, K._result_points(nme, nopp), side)
            elif ply == 2:
                v = _chance_best1(W1T, b1, W2, b2, ws, 1, nopp, nme, 1 - side, rd1, rd2, rp)
            else:
                v = _chance_3(W1T, b1, W2, b2, ws, nopp, nme, 1 - side, DEEP_KEEP, DEEP_MARGIN, rd1, rd2, rp)
            if q == 0 or (side == 0 and v > best_v) or (side == 1 and v < best_v):
                best_v = v
                best = k
    board[side, :] = ws.out_me[0][best]
    board[1 - side, :] = ws.out_opp[0][best]
    s = 0
    for q in range(25):
        s += board[side, q]
    return s == 0


@njit(cache=True)
def rollout_heads(W1T, b1, W2, b2, ws, boards, movers, seeds, trials, truncate, luck, ply, rd1, rd2, rp, out):
    """Truncated rollouts of each afterstate under the net's greedy 1-ply policy: out[i] = the mean
    over ``trials`` games, each continued for ``truncate`` plays (the roller first) and then valued
    by the net's heads (exact where a game ends). Trial t's first roll is the ordered pair t mod 36
    (the 36 first rolls rotated: a stratified sample, the usual variance reduction); later rolls come
    from numba's RNG seeded with ``seeds[i]``, so a position's value does not depend on its batch.

    ``luck``: the luck adjustment (GNU Backgammon's variance reduction). Before every roll the net's
    expectation over the 21 rolls of the heads after the roller's best play is taken, and the trial's
    result has subtracted, head by head, the sum of (the heads after the play of the roll that came -
    that expectation). Each term has mean zero whatever came before, so the mean is unchanged while the
    dice's noise, which the net can see, is mostly removed. It costs 21 one-ply plays per play."""
    y = ws.heads
    acc = ws.pre[0]
    h = ws.hidden
    cons = K.consistent_inputs(W1T.shape[0])
    board = np.empty((2, 25), np.int8)
    lk = np.zeros(5, np.float64)
    mean_y = np.empty(5, np.float64)
    act_y = np.empty(5, np.float64)
    for i in range(boards.shape[0]):
        np.random.seed(seeds[i])
        for k in range(5):
            out[i, k] = 0.0
        for t in range(trials):
            board[:, :] = boards[i]
            side = 1 - movers[i]
            ended = False
            for k in range(5):
                lk[k] = 0.0
            for p in range(truncate):
                d1, d2 = _trial_dice(t, p)
                if luck:
                    _mean_best_heads(W1T, b1, W2, b2, ws, board[side].copy(), board[1 - side].copy(), side,
                                     rd1, rd2, rp, mean_y)
                if _greedy_play(W1T, b1, W2, b2, ws, board, side, d1, d2, ply, rd1, rd2, rp):
                    K._targets_into(side, K._result_points(board[side], board[1 - side]), y)
                    ended = True
                    if luck:
                        for k in range(5):
                            lk[k] += y[k] - mean_y[k]
                    break
                if luck:
                    _pre_full(W1T, b1, board[0], board[1], 1 - side, acc, ws.feats[0])
                    _heads_of_pre(W2, b2, acc, h, act_y, board[0], board[1], cons)
                    for k in range(5):
                        lk[k] += act_y[k] - mean_y[k]
                side = 1 - side
            if not ended:
                _pre_full(W1T, b1, board[0], board[1], side, acc, ws.feats[0])
                _heads_of_pre(W2, b2, acc, h, y, board[0], board[1], cons)
                ws.nodes[0] += 1
            for k in range(5):
                out[i, k] += (y[k] - lk[k]) / trials


@njit(cache=True)
def _on_roll_values(y, side):
    """(p, W, L) of player-0 heads ``y`` seen by ``side`` (the player to roll)."""
    if side == 0:
        return _win_values(y[0], y[1], y[2], y[3], y[4])
    return _win_values(1.0 - y[0], y[3], y[4], y[1], y[2])


@njit(cache=True)
def rollout_cubeful(W1T, b1, W2, b2, ws, boards, movers, seeds, trials, truncate, cube0, owner0, live, jacoby,
                    ply, rd1, rd2, rp, out):
    """Cubeful money rollouts of each afterstate: out[i] = the mean over ``trials`` games of player 0's
    points divided by the starting cube ``cube0`` (owned by ``owner0``: -1 centred, 0 or 1). Both sides
    play the net's greedy 1-ply checker play and, with ``live``, the cube by Janowski's formulas on the
    net's chances before each roll (``cube._decide``, x by ``cube._efficiency``): a double is taken
    or passed as those formulas say, a pass ends the trial for the cube. A trial cut after
    ``truncate`` plays is valued by Janowski's cubeful equity of its position times the cube. With
    ``jacoby``, gammons count single while the cube is centred. The dice are ``rollout_heads``' (the
    36 first rolls rotated, then numba's RNG from ``seeds[i]``): without ``live`` and ``jacoby`` every
    trial is the cubeless one."""
    y = ws.heads
    acc = ws.pre[0]
    h = ws.hidden
    cons = K.consistent_inputs(W1T.shape[0])
    board = np.empty((2, 25), np.int8)
    for i in range(boards.shape[0]):
        np.random.seed(seeds[i])
        out[i] = 0.0
        for t in range(trials):
            board[:, :] = boards[i]
            side = 1 - movers[i]
            cube = cube0
            owner = owner0
            result = 0.0
            ended = False
            for p in range(truncate):
                if live and (owner == -1 or owner == side):
                    _pre_full(W1T, b1, board[0], board[1], side, acc, ws.feats[0])
                    _heads_of_pre(W2, b2, acc, h, y, board[0], board[1], cons)
                    pw, W, L = _on_roll_values(y, side)
                    x = _efficiency(board[side], board[1 - side])
                    nd, dt, dp, dbl, take = _decide(pw, W, L, x, 0 if owner == -1 else 1)
                    if dbl:
                        if take:
                            cube *= 2
                            owner = 1 - side
                        else:
                            result = float(cube) if side == 0 else -float(cube)
                            ended = True
                            break
                d1, d2 = _trial_dice(t, p)
                if _greedy_play(W1T, b1, W2, b2, ws, board, side, d1, d2, ply, rd1, rd2, rp):
                    pts = K._result_points(board[side], board[1 - side])
                    if jacoby and owner == -1:
                        pts = 1
                    result = float(pts * cube) if side == 0 else -float(pts * cube)
                    ended = True
                    break
                side = 1 - side
            if not ended:
                _pre_full(W1T, b1, board[0], board[1], side, acc, ws.feats[0])
                _heads_of_pre(W2, b2, acc, h, y, board[0], board[1], cons)
                ws.nodes[0] += 1
                pw, W, L = _on_roll_values(y, side)
                if live:
                    rel = 0 if owner == -1 else (1 if owner == side else 2)
                    e = _cubeful(pw, W, L, _efficiency(board[side], board[1 - side]), rel)
                else:
                    e = pw * (W + L) - L
                result = e * cube if side == 0 else -e * cube
            out[i] += result / cube0 / trials


def rollout_cubeful_equity(net: Any, boards: np.ndarray, movers: np.ndarray, seeds: np.ndarray, trials: int,
                           truncate: int, cube: int = 1, owner: int = -1, live: bool = True, jacoby: bool = True,
                           ws: SearchWorkspace | None = None, ply: int = 1) -> np.ndarray:
    """``rollout_cubeful`` of afterstates under a 198-H-5, 200-H-5 or 211-H-5 sigmoid net: (n,) player-0
    cubeful equities per unit of the starting cube."""
    out = np.empty(len(boards), np.float64)
    rollout_cubeful(*_kernel_args(net, "cubeful rollouts", ws), np.ascontiguousarray(boards, np.int8),
                    np.ascontiguousarray(movers, np.int64), np.ascontiguousarray(seeds, np.int64), int(trials),
                    int(truncate), int(cube), int(owner), bool(live), bool(jacoby), int(ply), _ROLL_D1, _ROLL_D2,
                    _ROLL_P, out)
    return out


def _kernel_args(net: Any, what: str, ws: SearchWorkspace | None) -> tuple:
    """(W1T, b1, W2, b2, ws) for the target kernels from a 198-H-5, 200-H-5 or 211-H-5 sigmoid net,
    with a fresh workspace unless one is given."""
    W = weights_of(net)
    if W is None:
        raise TdplayError(f"{what} need a 198-H-5, 200-H-5 or 211-H-5 sigmoid backgammon net")
    W1, b1, W2, b2 = W
    return np.ascontiguousarray(W1.T), b1, W2, b2, ws if ws is not None else make_workspace(W1.shape[0])


def rollout_targets(net: Any, boards: np.ndarray, movers: np.ndarray, seeds: np.ndarray, trials: int,
                    truncate: int, ws: SearchWorkspace | None = None, luck: bool = False, ply: int = 1) -> np.ndarray:
    """``rollout_heads`` of afterstates under a 198-H-5, 200-H-5 or 211-H-5 sigmoid net: (n, 5) player-0
    heads (luck-adjusted with ``luck``; the plays chosen by the ``ply`` search)."""
    out = np.empty((len(boards), 5), np.float64)
    rollout_heads(*_kernel_args(net, "rollout targets", ws), np.ascontiguousarray(boards, np.int8),
                  np.ascontiguousarray(movers, np.int64), np.ascontiguousarray(seeds, np.int64), int(trials),
                  int(truncate), bool(luck), int(ply), _ROLL_D1, _ROLL_D2, _ROLL_P, out)
    return out


def one_ply_heads(net: Any, boards: np.ndarray, movers: np.ndarray, ws: SearchWorkspace | None = None) -> np.ndarray:
    """``static_heads`` of afterstates under a 198-H-5, 200-H-5 or 211-H-5 sigmoid net: (n, 5) player-0 heads."""
    out = np.empty((len(boards), 5), np.float64)
    static_heads(*_kernel_args(net, "net heads", ws), np.ascontiguousarray(boards, np.int8),
                 np.ascontiguousarray(movers, np.int64), out)
    return out


def two_ply_targets(net: Any, boards: np.ndarray, movers: np.ndarray, ws: SearchWorkspace | None = None) -> np.ndarray:
    """``backup_heads`` of afterstates (boards (n, 2, 25) int8, movers (n,)) under a 198-H-5,
    200-H-5 or 211-H-5 sigmoid net: (n, 5) float64 player-0 heads."""
    out = np.empty((len(boards), 5), np.float64)
    backup_heads(*_kernel_args(net, "two-ply targets", ws), np.ascontiguousarray(boards, np.int8),
                 np.ascontiguousarray(movers, np.int64), _ROLL_D1, _ROLL_D2, _ROLL_P, out)
    return out


# --------------------------------------------------------------------------------------------
# the Search-compatible class
# --------------------------------------------------------------------------------------------
def weights_of(net: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None:
    """(W1, b1, W2, b2) float64 of a 198-H-5 (tesauro198_v1), 200-H-5 (tesauro200_v2) or 211-H-5
    (tesauro211_v3) sigmoid MLP given as a torch ``build_mlp`` net, an
    ``engine.value.NumbaMLP`` or a 4-tuple of arrays; None if it is some other network."""
    if isinstance(net, (tuple, list)) and len(net) == 4:
        ws = [np.ascontiguousarray(np.asarray(w, np.float64)) for w in net]
    elif hasattr(net, "params") and hasattr(net, "sizes"):   # NumbaMLP
        from engine.value import ACTIVATIONS
        sizes = [int(v) for v in net.sizes]
        if len(sizes) != 3 or net.hidden != ACTIVATIONS["sigmoid"] or net.output != ACTIVATIONS["sigmoid"]:
            return None
        D, H, O = sizes
        p = np.asarray(net.params, np.float64)
        a, b = D * H, D * H + H
        ws = [p[:a].reshape(H, D), p[a:b], p[b:b + H * O].reshape(O, H), p[b + H * O:]]
        ws = [np.ascontiguousarray(w) for w in ws]
    elif hasattr(net, "layers") and hasattr(net, "config"):  # torch MLP of engine.value.build_mlp
        cfg = net.config()
        if len(net.layers) != 2 or cfg.get("hidden") != "sigmoid" or cfg.get("output") != "sigmoid":
            return None
        ws = []
        for layer in net.layers:
            ws += [np.ascontiguousarray(layer.weight.detach().cpu().numpy(), np.float64),
                   np.ascontiguousarray(layer.bias.detach().cpu().numpy(), np.float64)]
    else:
        return None
    W1, b1, W2, b2 = ws
    if W1.ndim != 2 or W1.shape[1] not in (K.N_INPUTS, K.N_INPUTS_V2, K.N_INPUTS_V3) or W2.shape != (5, W1.shape[0]) \
            or b1.shape != (W1.shape[0],) or b2.shape != (5,):
        return None
    return W1, b1, W2, b2


class BackgammonSearch:
    """The whole 1/2/3-ply expectimax in numba, with the shape of ``engine.search.Search``: built from
    a 198-H-5, 200-H-5 or 211-H-5 net (the input count names the encoder) and ``Limits(depth=ply)`` (depth only: 1, 2 or 3), ``search(state) -> SearchResult``,
    ``reset()``.

    ``result.scores`` ranks the root candidates searched at full depth (mover's view, best first),
    like ``Expectimax``; ``result.info["shallow"]`` ranks every legal play at 1-ply."""

    def __init__(self, net: Any, limits: Limits = Limits(depth=2), *, keep: int | None = None,
                 margin: float | None = ROOT_MARGIN, deep_keep: int | None = None,
                 deep_margin: float | None = DEEP_MARGIN, game: Any = None):
        ws = weights_of(net)
        if ws is None:
            raise TdplayError("the fast backgammon search needs a 198-H-5, 200-H-5 or 211-H-5 sigmoid net")
        if limits.time is not None or limits.nodes is not None:
            raise TdplayError("the fast backgammon search is limited by depth only; "
                              "engine.search.Expectimax takes time and node limits")
        if limits.depth is None or int(limits.depth) not in (1, 2, 3):
            raise TdplayError(f"backgammon search: ply must be 1, 2 or 3, not {limits.depth}")
        from .game import Backgammon
        self.W1, self.b1, self.W2, self.b2 = ws
        self.W1T = np.ascontiguousarray(self.W1.T)
        self.limits = limits
        self.ply = int(limits.depth)
        self.keep = int(keep) if keep is not None else ROOT_KEEP
        self.margin = margin
        self.deep_keep = int(deep_keep) if deep_keep is not None else DEEP_KEEP
        self.deep_margin = deep_margin
        if self.keep < 1 or self.deep_keep < 1:
            raise TdplayError("backgammon search: keep must be at least 1")
        self.game = game if game is not None else Backgammon()
        self.ws = make_workspace(self.W1.shape[0])
        self.nodes = 0

    def reset(self) -> None:
        self.nodes = 0

    def set_equity_weights(self, weights: Sequence[float] | None) -> None:
        """Value positions as ``weights[0] + weights[1:] . heads`` (player-0 heads win, wg, wbg, lg,
        lbg) instead of cubeless money equity: a match score's weights (``match.equity_weights``,
        normalised match-winning chances) make every ply of the search score-aware; None = money."""
        w = MONEY_WEIGHTS if weights is None else np.asarray(weights, np.float64)
        if w.shape != (6,) or not np.all(np.isfinite(w)):
            raise TdplayError("backgammon search: equity weights are 6 finite numbers (constant + 5 heads)")
        self.ws.eq[:] = w

    def _values(self, state, moves: Sequence[Any], ply: int) -> np.ndarray:
        """Player-0 values of ``moves`` (plays of ``state``) searched at ``ply``."""
        if not moves:
            return np.zeros(0)
        boards = np.frombuffer(b"".join(m.board for m in moves), np.int8).reshape(len(moves), 2, 25)
        dm = -1.0 if self.deep_margin is None else float(self.deep_margin)
        return afterstate_values(self.W1T, self.b1, self.W2, self.b2, self.ws, boards, int(state.turn),
                                 int(ply), self.deep_keep, dm, _ROLL_D1, _ROLL_D2, _ROLL_P)

    def evaluate_moves(self, state, moves: Sequence[Any], ply: int | None = None) -> np.ndarray:
        """The mover's-view values of the given plays, each searched at ``ply`` (default: this
        search's), without the root filter: the coach uses it to value a play the filter dropped."""
        v = self._values(state, moves, self.ply if ply is None else ply)
        return v if state.turn == 0 else -v

    def _result(self, scores: list, shallow: list) -> SearchResult:
        res = SearchResult(scores[0][0], scores[0][1], int(self.ws.nodes[0]), scores, [scores[0][0]],
                           self.ply, {"shallow": shallow})
        self.nodes = res.nodes
        return res

    def search(self, state) -> SearchResult:
        g = self.game
        if g.current_player(state) not in (0, 1):
            raise TdplayError("backgammon search: not a decision node")
        self.ws.nodes[0] = 0
        moves = g.legal_moves(state)
        sign = 1.0 if state.turn == 0 else -1.0
        shallow = sign * self._values(state, moves, 1)
        order = np.argsort(-shallow, kind="stable")
        ranked1 = [(moves[i], float(shallow[i])) for i in order]
        if self.ply == 1:
            return self._result(ranked1, ranked1)
        if len(moves) == 1:
            return self._result([(moves[0], float(sign * self._values(state, moves, self.ply)[0]))], ranked1)
        kept = order[:max(1, self.keep)]
        if self.margin is not None:
            kept = kept[shallow[kept] >= shallow[kept[0]] - self.margin]
        deep = sign * self._values(state, [moves[i] for i in kept], self.ply)
        idx = sorted(range(len(kept)), key=lambda q: -deep[q])   # stable: shallow order on ties
        scores = [(moves[int(kept[q])], float(deep[q])) for q in idx]
        return self._result(scores, ranked1)


def make_search(net: Any, ply: int, *, time_s: float | None = None, keep: int | None = None,
                margin: float | None = None, game: Any = None) -> BackgammonSearch | None:
    """The game hook: the fast search for a ``td:`` agent, or None where it does not apply (a time
    limit, a net that is not a 198/200/211-H-5 sigmoid one, ply outside 1..3), so the caller falls back to the
    generic search. ``keep`` / ``margin`` None = gnubg-style defaults (8 within 0.16 at the root,
    2 within 0.04 for the replies inside a 3-ply search); a given ``margin`` applies to both levels,
    a given ``keep`` to the root only."""
    if time_s is not None or int(ply) not in (1, 2, 3) or weights_of(net) is None:
        return None
    return BackgammonSearch(net, Limits(depth=int(ply)), keep=keep,
                            margin=ROOT_MARGIN if margin is None else margin,
                            deep_margin=DEEP_MARGIN if margin is None else margin, game=game)


DEFAULT_MODEL = "models/backgammon/model.pt"


def td_search(game: Any, net: Any, ply: int, *, time_s: float | None = None, keep: int | None = None,
              margin: float | None = None, encoder: str | None = None) -> BackgammonSearch | None:
    """The game's ``make_search`` capability for ``td:`` agents: the numba 1/2/3-ply search on ``net``
    (a 198-H-5 sigmoid MLP on tesauro198_v1, 200-H-5 on tesauro200_v2 or 211-H-5 on tesauro211_v3), or None where it does not
    apply (the generic search then)."""
    from games.backgammon.encoding import ENCODERS
    ws = weights_of(net)   # its input count names the encoder; a named one must agree
    if ws is None or (encoder is not None and (encoder not in ENCODERS or ENCODERS[encoder].size != ws[0].shape[1])):
        return None
    return make_search(net, ply, time_s=time_s, keep=keep, margin=margin, game=game)
