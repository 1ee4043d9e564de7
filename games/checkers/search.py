"""Alpha-beta search for checkers, in numba.

- Negamax alpha-beta with iterative deepening, written iteratively with an explicit stack (so every
  kernel is ``cache=True``).
- Zobrist transposition table (always-replace, 2**tt_bits entries), storing the best move's index in
  the position's generation order (``bitboard.gen_moves`` is deterministic).
- Move ordering: TT move, captures (more pieces first), two killers per ply, history heuristic.
- No horizon cut inside captures: at depth <= 0 a position whose side to move must capture is
  searched on (captures only, they are compulsory) until a quiet position is reached.
- Draws inside the search: the draw rule in force (WCDF: 80 plies without capture or man move;
  openspiel: 40 plies without capture) and, under WCDF, any repetition of a position since the last
  irreversible move (in the search path or the game history) scores 0 — or, with a ``contempt`` c,
  -c for the side that started the search and +c for its opponent (so it plays on where it may).
- Limits: depth, nodes and time (checked every 2048 nodes); the result of the last completed
  iteration is returned (the first iteration always completes).
- Endgame databases (``games.checkers.egdb``, optional): a node below the root with at most the
  database's pieces is not searched, it takes its exact value, a win ``MATE - (ply + distance to
  mate)`` (so the shortest win is preferred), a loss the negation, a draw 0; a root in the database
  is played from it alone (``search_kernel_egdb``). Without one the search is unchanged.

Values are integers from the side to move's view: ``evaluate_material`` units (a man = 100), or
``round(1000 * net)`` for the MLP and the pattern network; a win in ``p`` plies is ``MATE - p``.

Evaluations (``eval_mode``, with the kernels' ``params``/``sizes`` arguments): 0 the material
evaluation (``params``/``sizes`` unused), 1 the MLP below (``params`` its flat weights, ``sizes`` its
layer sizes), 2 an n-tuple pattern network (``games.checkers.patterns``: ``params`` its float32
tables, ``sizes`` its ``engine.ntuple`` layout packed by ``patterns.pack_layout``).

MLP evaluation hook: ``Net(weights)`` with weights ``[W0, b0, W1, b1, ...]`` (torch layout: ``W`` has
shape (out, in), ``y = W x + b``), tanh on every hidden layer and tanh on the single output, read on
the ``checkers32_v1`` features (side-to-move view); its output in [-1, 1] is the side to move's
expected result.
"""
from __future__ import annotations

import time

import numpy as np
from numba import njit, objmode

from engine.game import caused_by_interrupt
from engine.search import Limits, SearchResult
from games.checkers import kernels as bb
from games.checkers.egdb import CODE_BASE, CODE_DRAW, probe_code
from games.checkers.kernels import CAP, FULL, gen_moves, has_capture, popcount, reverse32
from games.checkers.patterns import byte_tables, pattern_value

MATE = 30000
INF = 32000
MAXPLY = 100
NET_SCALE = 1000.0

_rng = np.random.default_rng(0x5EED)
ZOBRIST = _rng.integers(1, 2**62, size=(4, 32), dtype=np.int64)
ZOBRIST_SIDE = np.int64(_rng.integers(1, 2**62))

NFEAT = 134
CENTRE = (1 << 13) | (1 << 14) | (1 << 17) | (1 << 18)      # squares 14, 15, 18, 19
BACK_B = 0x0000000F
BACK_W = 0xF0000000


@njit(cache=True)
def zobrist(b, w, k, t):
    h = np.int64(0)
    x = b & ~k
    while x:
        h ^= ZOBRIST[0, bb.lsb_index(x)]
        x &= x - 1
    x = b & k
    while x:
        h ^= ZOBRIST[1, bb.lsb_index(x)]
        x &= x - 1
    x = w & ~k
    while x:
        h ^= ZOBRIST[2, bb.lsb_index(x)]
        x &= x - 1
    x = w & k
    while x:
        h ^= ZOBRIST[3, bb.lsb_index(x)]
        x &= x - 1
    if t:
        h ^= ZOBRIST_SIDE
    return h


@njit(cache=True)
def evaluate_material(b, w, k, t):
    """Men 100, kings 150, +8 per man still on its own back row, +5 per piece on 14/15/18/19,
    +2 per row a man has advanced; side to move's view."""
    bm = b & ~k
    wm = w & ~k
    adv_b = 0
    x = bm
    while x:
        adv_b += bb.lsb_index(x) >> 2
        x &= x - 1
    adv_w = 0
    x = wm
    while x:
        adv_w += 7 - (bb.lsb_index(x) >> 2)
        x &= x - 1
    sb = (100 * popcount(bm) + 150 * popcount(b & k) + 8 * popcount(bm & BACK_B)
          + 5 * popcount(b & CENTRE) + 2 * adv_b)
    sw = (100 * popcount(wm) + 150 * popcount(w & k) + 8 * popcount(wm & BACK_W)
          + 5 * popcount(w & CENTRE) + 2 * adv_w)
    return sb - sw if t == 0 else sw - sb


@njit(cache=True)
def encode_into(b, w, k, t, quiet, quiet_limit, out):
    """checkers32_v1 features of one position into ``out[:134]`` (side to move's view).

    The board is seen as if the side to move were Black moving down (White's view is the board
    rotated 180 degrees, square s -> 33 - s): 0-31 own men, 32-63 own kings, 64-95 opponent men,
    96-127 opponent kings (index = square - 1 in that view); 128-131 own men, own kings, opponent
    men, opponent kings, each count / 12; 132 = 1 if the side to move must capture; 133 = the draw
    clock, quiet / quiet_limit.
    """
    if t == 0:
        own, opp, kk = b, w, k
    else:
        own, opp, kk = reverse32(w), reverse32(b), reverse32(k)
    for i in range(NFEAT):
        out[i] = 0.0
    m0 = own & ~kk
    m1 = own & kk
    m2 = opp & ~kk
    m3 = opp & kk
    for i in range(32):
        out[i] = (m0 >> i) & 1
        out[32 + i] = (m1 >> i) & 1
        out[64 + i] = (m2 >> i) & 1
        out[96 + i] = (m3 >> i) & 1
    out[128] = popcount(m0) / 12.0
    out[129] = popcount(m1) / 12.0
    out[130] = popcount(m2) / 12.0
    out[131] = popcount(m3) / 12.0
    out[132] = 1.0 if has_capture(b, w, k, t) else 0.0
    out[133] = quiet / quiet_limit if quiet_limit > 0 else 0.0


@njit(cache=True)
def net_forward(x, params, sizes, buf):
    """MLP forward pass: tanh hidden layers, tanh output; ``params`` = W0,b0,W1,b1,... flattened."""
    nl = sizes.shape[0] - 1
    n_in = sizes[0]
    for i in range(n_in):
        buf[0, i] = x[i]
    off = 0
    src = 0
    for layer in range(nl):
        fi = sizes[layer]
        fo = sizes[layer + 1]
        dst = 1 - src
        boff = off + fi * fo
        for o in range(fo):
            acc = params[boff + o]
            row = off + o * fi
            for i in range(fi):
                acc += params[row + i] * buf[src, i]
            buf[dst, o] = np.tanh(acc)
        off = boff + fo
        src = dst
    return buf[src, 0]


@njit(cache=True)
def net_batch(X, params, sizes):
    n = X.shape[0]
    out = np.empty(n, np.float32)
    buf = np.zeros((2, max(sizes.max(), 1)), np.float32)
    for j in range(n):
        out[j] = net_forward(X[j], params, sizes, buf)
    return out


@njit(cache=True)
def _now():
    with objmode(t="float64"):
        t = time.perf_counter()
    return t


@njit(cache=True)
def _evaluate(b, w, k, t, quiet, quiet_limit, eval_mode, params, sizes, feat, buf, fast):
    if eval_mode == 0:
        return evaluate_material(b, w, k, t)
    if eval_mode == 2:
        return np.int64(np.round(pattern_value(b, w, k, t, params, fast) * NET_SCALE))
    encode_into(b, w, k, t, quiet, quiet_limit, feat)
    v = net_forward(feat, params, sizes, buf)
    return np.int64(np.round(v * NET_SCALE))


@njit(cache=True)
def _move_key(ob, obb, ow, oww, t):
    """from*32 + to of the moving piece (for killers and history)."""
    if t == 0:
        before, after = ob, obb
    else:
        before, after = ow, oww
    fr = before & ~after
    to = after & ~before
    if fr == 0 or to == 0:
        return 0
    return bb.lsb_index(fr) * 32 + bb.lsb_index(to)


@njit(cache=True)
def search_kernel(b, w, k, t, quiet, root_hist, rules_wcdf, max_depth, max_nodes, time_limit,
                  eval_mode, params, sizes, tt_key, tt_val, tt_depth, tt_flag, tt_move, killers,
                  history, pv_out):
    """Iterative-deepening alpha-beta without an endgame database (``search_kernel_egdb`` with
    none); returns (root move index, value, nodes, depth completed, pv length)."""
    return search_kernel_egdb(b, w, k, t, quiet, root_hist, rules_wcdf, max_depth, max_nodes, time_limit,
                              eval_mode, params, sizes, tt_key, tt_val, tt_depth, tt_flag, tt_move, killers,
                              history, pv_out, 0, None, np.full((1, 1, 1, 1), -1, np.int64),
                              np.zeros((1, 1), np.int64), False, 0, 0, 0, False)   # options given: one signature


@njit(cache=True)
def _egdb_score(c, ply):
    """A database code (``egdb.probe_code``, not CODE_NONE) as a search score at ``ply``: a win in d
    plies ``MATE - (ply + d)``, a loss ``-(MATE - (ply + d))``, a draw 0."""
    if c == CODE_DRAW:
        return np.int64(0)
    d = np.int64(c) - CODE_BASE
    if d & 1:
        return MATE - (ply + d)
    return -(MATE - (ply + d))


@njit(cache=True)
def search_kernel_egdb(b, w, k, t, quiet, root_hist, rules_wcdf, max_depth, max_nodes, time_limit,
                       eval_mode, params, sizes, tt_key, tt_val, tt_depth, tt_flag, tt_move, killers,
                       history, pv_out, egdb_n, egdb_code, egdb_sig, binom, pvs=False, contempt=0,
                       lmr=0, aspiration=0, partial=False):
    """Iterative-deepening alpha-beta; returns (root move index, value, nodes, depth completed,
    pv length). The root move index is in ``gen_moves(..., unique=True)`` order; ``pv_out`` gets
    the pv's afterstates as rows (b, w, k).

    ``egdb_code`` None: no database (numba prunes the probes from that compilation, so the search
    is the one without them). With an endgame database (``egdb_n`` pieces; ``egdb_code``/
    ``egdb_sig``/``binom`` from ``egdb.search_tables``) every node below the root with at most ``egdb_n`` pieces takes its exact
    value (``_egdb_score``) instead of being searched, except that a position at the draw clock's
    limit is a draw unless it has no move; a root of at most ``egdb_n`` pieces is answered from
    the database alone: a win plays to the successor lost soonest, a loss to the one won latest, a
    draw to the first drawing one (gen order), with nodes = the root's move count and depth 0 (a
    search always completes depth 1).

    ``pvs``: principal-variation search. A node's first move is searched with the node's window, every
    later one with a null window just above alpha, and searched again with the full window only when it
    fails high inside it; the same values at a fixed depth, in fewer nodes where the ordering is good.

    ``contempt``: every draw inside the search (repetition, the draw rule, a database draw) scores
    ``-contempt`` where the root's side is to move and ``+contempt`` where its opponent is, so a side
    that expects to be the stronger avoids drawn lines whose alternatives are worth at least
    ``-contempt`` (the evaluation's units); 0 is the plain search.

    ``lmr``: late-move reductions. Below the root, at a remaining depth of 3 or more and without a
    capture on the board, every move after the first ``lmr`` that is neither the table's move nor a
    killer is searched one ply shallower with a null window just above alpha, and searched again at
    full depth and window when it beats alpha; 0 is the plain search.

    ``aspiration``: from depth 4 on, each iteration searches the root with the window (v - a, v + a)
    around the previous iteration's value v, and searches the same depth again with the full window
    when the value falls outside it; 0 is the full window throughout.

    ``partial``: when the time or node limit stops an iteration after it has finished one or more root
    moves, the best of those (their values are exact at the deeper depth, inside the root's window) is
    played instead of the last finished iteration's move; False plays the last finished iteration's."""
    quiet_limit = 80 if rules_wcdf else 40
    tt_mask = tt_key.shape[0] - 1
    H = root_hist.shape[0]
    hashes = np.empty(H + MAXPLY + 2, np.int64)
    hashes[:H] = root_hist
    PB = np.empty(MAXPLY + 1, np.int64)
    PW = np.empty(MAXPLY + 1, np.int64)
    PK = np.empty(MAXPLY + 1, np.int64)
    PQ = np.empty(MAXPLY + 1, np.int64)
    PD = np.empty(MAXPLY + 1, np.int64)
    PA = np.empty(MAXPLY + 1, np.int64)
    PA0 = np.empty(MAXPLY + 1, np.int64)
    PBe = np.empty(MAXPLY + 1, np.int64)
    BEST = np.empty(MAXPLY + 1, np.int64)
    BIDX = np.empty(MAXPLY + 1, np.int64)
    MC = np.zeros(MAXPLY + 1, np.int64)
    MI = np.zeros(MAXPLY + 1, np.int64)
    MB = np.empty((MAXPLY + 1, CAP), np.int64)
    MW = np.empty((MAXPLY + 1, CAP), np.int64)
    MK = np.empty((MAXPLY + 1, CAP), np.int64)
    MS = np.empty((MAXPLY + 1, CAP), np.int64)
    MO = np.empty((MAXPLY + 1, CAP), np.int64)     # original generation index
    PN = np.zeros(MAXPLY + 1, np.int64)            # pvs: the move being searched has a null window
    PR = np.zeros(MAXPLY + 1, np.int64)            # pvs / lmr: the next move is that one again, in full
    PVB = np.zeros((MAXPLY + 2, MAXPLY + 2), np.int64)
    PVW = np.zeros((MAXPLY + 2, MAXPLY + 2), np.int64)
    PVK = np.zeros((MAXPLY + 2, MAXPLY + 2), np.int64)
    PVL = np.zeros(MAXPLY + 2, np.int64)
    dummy_paths = np.empty((1, 1), np.int64)
    dummy_len = np.empty(1, np.int64)
    feat = np.zeros(NFEAT, np.float32)
    buf = np.zeros((2, max(sizes.max() if eval_mode == 1 else 1, NFEAT)), np.float32)
    fast = byte_tables(eval_mode, sizes)

    t_start = _now() if time_limit > 0 else 0.0     # the clock is Python (objmode): only when timed
    nodes = np.int64(0)
    best_idx = -1
    best_val = 0
    done_depth = 0
    pv_len = 0
    aborted = False
    root_count = gen_moves(b, w, k, t, MB[0], MW[0], MK[0], dummy_paths, dummy_len, 0, False, True)
    if root_count == 0:
        return -1, -(MATE), 1, 0, 0
    if egdb_code is not None:
        if popcount(b | w) <= egdb_n:
            rc = probe_code(b, w, k, t, egdb_code, egdb_sig, binom)
            if rc != 0:
                pick = -1
                pick_v = -INF
                for i in range(root_count):
                    nb = MB[0, i]
                    nw = MW[0, i]
                    if (nw if t == 0 else nb) == 0:
                        v = MATE - 1                 # the opponent has no piece left
                    else:
                        cc = probe_code(nb, nw, MK[0, i], 1 - t, egdb_code, egdb_sig, binom)
                        if cc == 0:
                            pick = -2                # a successor missing from the table: search instead
                            break
                        v = -_egdb_score(cc, 1)
                    if v > pick_v:
                        pick_v = v
                        pick = i
                if pick >= 0:
                    pv_out[0, 0] = MB[0, pick]
                    pv_out[0, 1] = MW[0, pick]
                    pv_out[0, 2] = MK[0, pick]
                    return pick, pick_v, root_count, 0, 1

    depth = 1
    window_lo = -INF               # the root's window: (-INF, INF), or the aspiration window
    window_hi = INF
    while depth <= max_depth:
        # ---- one iteration --------------------------------------------------------------
        root_done = 0                  # root moves this iteration has finished (for ``partial``)
        ply = 0
        PB[0] = b
        PW[0] = w
        PK[0] = k
        PQ[0] = quiet
        PD[0] = depth
        PA[0] = window_lo
        PBe[0] = window_hi
        ret = 0
        mode = 0          # 0 = enter node at ply, 1 = next move at ply, 2 = return `ret` from ply
        while True:
            if mode == 0:
                nodes += 1
                PVL[ply] = 0
                if (nodes & 2047) == 0 and time_limit > 0 and depth > 1:
                    if _now() - t_start >= time_limit:
                        aborted = True
                if max_nodes > 0 and nodes >= max_nodes and depth > 1:
                    aborted = True
                if aborted:
                    break
                cb = PB[ply]
                cw = PW[ply]
                ck = PK[ply]
                ct = t ^ (ply & 1)
                cq = PQ[ply]
                h = zobrist(cb, cw, ck, ct)
                hashes[H - 1 + ply] = h
                d = PD[ply]
                alpha = PA[ply]
                beta = PBe[ply]
                draw = -contempt if (ply & 1) == 0 else contempt    # a draw's score here (contempt)
                if ply > 0:
                    if (not rules_wcdf) and cq >= quiet_limit:
                        ret = draw
                        mode = 2
                        continue
                    if rules_wcdf and cq >= 4:
                        i = H - 1 + ply
                        j = i - 4
                        rep = False
                        lo = i - cq
                        if lo < 0:
                            lo = 0
                        while j >= lo:
                            if hashes[j] == h:
                                rep = True
                                break
                            j -= 2
                        if rep:
                            ret = draw
                            mode = 2
                            continue
                    if egdb_code is not None:
                        if popcount(cb | cw) <= egdb_n:
                            c = probe_code(cb, cw, ck, ct, egdb_code, egdb_sig, binom)
                            if c != 0:
                                if (rules_wcdf and cq >= quiet_limit and c != CODE_BASE) or c == CODE_DRAW:
                                    ret = draw               # the 40-move rule (unless it has no move), a draw
                                else:
                                    ret = _egdb_score(c, ply)
                                mode = 2
                                continue
                slot = h & tt_mask
                tt_idx = -1
                if tt_key[slot] == h:
                    tt_idx = tt_move[slot]
                    if ply > 0 and tt_depth[slot] >= d and d > 0:
                        v = np.int64(tt_val[slot])
                        if v > MATE - 1000:
                            v -= ply
                        elif v < -MATE + 1000:
                            v += ply
                        f = tt_flag[slot]
                        if f == 0 or (f == 1 and v >= beta) or (f == 2 and v <= alpha):
                            ret = v
                            mode = 2
                            continue
                capture = has_capture(cb, cw, ck, ct)
                if d <= 0 and not capture:
                    if bb.count_quiet(cb, cw, ck, ct) == 0:
                        ret = -(MATE - ply)
                    elif rules_wcdf and cq >= quiet_limit:
                        ret = draw
                    else:
                        ret = _evaluate(cb, cw, ck, ct, cq, quiet_limit, eval_mode, params, sizes, feat, buf,
                                        fast)
                    mode = 2
                    continue
                if ply == 0:
                    n = root_count
                else:
                    n = gen_moves(cb, cw, ck, ct, MB[ply], MW[ply], MK[ply], dummy_paths, dummy_len, 0,
                                  False, True)
                if n == 0:
                    ret = -(MATE - ply)
                    mode = 2
                    continue
                if rules_wcdf and cq >= quiet_limit and ply > 0:
                    ret = draw
                    mode = 2
                    continue
                if ply >= MAXPLY - 1:
                    ret = _evaluate(cb, cw, ck, ct, cq, quiet_limit, eval_mode, params, sizes, feat, buf,
                                    fast)
                    mode = 2
                    continue
                # move ordering scores
                own_before = cb if ct == 0 else cw
                opp_before = cw if ct == 0 else cb
                for i in range(n):
                    MO[ply, i] = i
                    if i == tt_idx:
                        MS[ply, i] = 1 << 40
                    elif capture:
                        opp_after = MW[ply, i] if ct == 0 else MB[ply, i]
                        MS[ply, i] = (1 << 30) + popcount(opp_before & ~opp_after)
                    else:
                        mk = _move_key(cb, MB[ply, i], cw, MW[ply, i], ct)
                        if mk == killers[ply, 0]:
                            MS[ply, i] = 1 << 29
                        elif mk == killers[ply, 1]:
                            MS[ply, i] = 1 << 28
                        else:
                            MS[ply, i] = history[ct, mk]
                MC[ply] = n
                MI[ply] = 0
                PN[ply] = 0
                PR[ply] = 0
                BEST[ply] = -INF
                BIDX[ply] = -1
                PA0[ply] = alpha
                PVL[ply] = 0
                mode = 1
                continue

            if mode == 1:
                i = MI[ply]
                n = MC[ply]
                if i >= n or PA[ply] >= PBe[ply]:
                    # node finished
                    v = BEST[ply]
                    d = PD[ply]
                    if d > 0:
                        h = hashes[H - 1 + ply]
                        slot = h & tt_mask
                        sv = v
                        if sv > MATE - 1000:
                            sv += ply
                        elif sv < -MATE + 1000:
                            sv -= ply
                        tt_key[slot] = h
                        tt_val[slot] = sv
                        tt_depth[slot] = d
                        tt_move[slot] = MO[ply, BIDX[ply]] if BIDX[ply] >= 0 else -1
                        if v <= PA0[ply]:
                            tt_flag[slot] = 2
                        elif v >= PBe[ply]:
                            tt_flag[slot] = 1
                        else:
                            tt_flag[slot] = 0
                    ret = v
                    mode = 2
                    continue
                # select the best-scored remaining move
                bi = i
                bs = MS[ply, i]
                for j in range(i + 1, n):
                    if MS[ply, j] > bs:
                        bs = MS[ply, j]
                        bi = j
                if bi != i:
                    MB[ply, i], MB[ply, bi] = MB[ply, bi], MB[ply, i]
                    MW[ply, i], MW[ply, bi] = MW[ply, bi], MW[ply, i]
                    MK[ply, i], MK[ply, bi] = MK[ply, bi], MK[ply, i]
                    MS[ply, i], MS[ply, bi] = MS[ply, bi], MS[ply, i]
                    MO[ply, i], MO[ply, bi] = MO[ply, bi], MO[ply, i]
                MI[ply] = i + 1
                cb = PB[ply]
                cw = PW[ply]
                ck = PK[ply]
                ct = t ^ (ply & 1)
                nb = MB[ply, i]
                nw = MW[ply, i]
                nk = MK[ply, i]
                if ct == 0:
                    cap = cw != nw
                    man_moved = ((cb & ~ck) & ~nb) != 0
                else:
                    cap = cb != nb
                    man_moved = ((cw & ~ck) & ~nw) != 0
                if cap or (rules_wcdf and man_moved):
                    nq = 0
                else:
                    nq = PQ[ply] + 1
                c = ply + 1
                PB[c] = nb
                PW[c] = nw
                PK[c] = nk
                PQ[c] = nq
                PD[c] = PD[ply] - 1
                PN[ply] = 0
                if lmr > 0 and ply > 0 and i >= lmr and PR[ply] == 0 and PD[ply] >= 3 and not cap \
                        and MS[ply, i] < (1 << 28):
                    PD[c] = PD[ply] - 2                # a late quiet move: one ply less, null window
                    PA[c] = -PA[ply] - 1
                    PBe[c] = -PA[ply]
                    PN[ply] = 2
                elif pvs and i > 0 and PR[ply] == 0 and PBe[ply] - PA[ply] > 1:
                    PA[c] = -PA[ply] - 1
                    PBe[c] = -PA[ply]
                    PN[ply] = 1
                else:
                    PA[c] = -PBe[ply]
                    PBe[c] = -PA[ply]
                PR[ply] = 0
                ply = c
                mode = 0
                continue

            # mode == 2: return `ret` from `ply`
            if ply == 0:
                break
            v = -ret
            ply -= 1
            i = MI[ply] - 1
            if PN[ply] == 1 and PA[ply] < v < PBe[ply]:
                PN[ply] = 0                  # a null window failed high inside the window: again, in full
                PR[ply] = 1
                MI[ply] = i
                mode = 1
                continue
            if PN[ply] == 2 and v > PA[ply]:
                PN[ply] = 0                  # a reduced move beat alpha: again at full depth and window
                PR[ply] = 1
                MI[ply] = i
                mode = 1
                continue
            if ply == 0:
                root_done += 1
            if v > BEST[ply]:
                BEST[ply] = v
                BIDX[ply] = i
                # pv
                c = ply + 1
                PVB[ply, 0] = MB[ply, i]
                PVW[ply, 0] = MW[ply, i]
                PVK[ply, 0] = MK[ply, i]
                L = PVL[c] if PVL[c] < MAXPLY else MAXPLY
                for j in range(L):
                    PVB[ply, j + 1] = PVB[c, j]
                    PVW[ply, j + 1] = PVW[c, j]
                    PVK[ply, j + 1] = PVK[c, j]
                PVL[ply] = L + 1
                if v > PA[ply]:
                    PA[ply] = v
                    if v >= PBe[ply]:
                        ct = t ^ (ply & 1)
                        capn = has_capture(PB[ply], PW[ply], PK[ply], ct)
                        if not capn:
                            mk = _move_key(PB[ply], MB[ply, i], PW[ply], MW[ply, i], ct)
                            if killers[ply, 0] != mk:
                                killers[ply, 1] = killers[ply, 0]
                                killers[ply, 0] = mk
                            dd = PD[ply] if PD[ply] > 0 else 1
                            history[ct, mk] += dd * dd
            mode = 1
        if aborted:
            if partial and root_done > 0 and window_lo < BEST[0] < window_hi:
                best_val = BEST[0]           # the deeper iteration's best among the root moves it finished
                best_idx = MO[0, BIDX[0]]
                pv_len = PVL[0]
                for j in range(pv_len):
                    pv_out[j, 0] = PVB[0, j]
                    pv_out[j, 1] = PVW[0, j]
                    pv_out[j, 2] = PVK[0, j]
            break
        if BEST[0] <= window_lo or BEST[0] >= window_hi:
            # the value fell outside the aspiration window: the same depth again, with the full window
            window_lo = -INF
            window_hi = INF
            root_count = gen_moves(b, w, k, t, MB[0], MW[0], MK[0], dummy_paths, dummy_len, 0, False, True)
            continue
        # iteration complete
        best_val = BEST[0]
        best_idx = MO[0, BIDX[0]]
        done_depth = depth
        pv_len = PVL[0]
        for j in range(pv_len):
            pv_out[j, 0] = PVB[0, j]
            pv_out[j, 1] = PVW[0, j]
            pv_out[j, 2] = PVK[0, j]
        # restore generation order at the root for the next iteration's TT index
        root_count = gen_moves(b, w, k, t, MB[0], MW[0], MK[0], dummy_paths, dummy_len, 0, False, True)
        if best_val > MATE - 1000 or best_val < -MATE + 1000:
            break
        if time_limit > 0 and _now() - t_start >= time_limit * 0.5:
            break
        if aspiration > 0 and depth >= 3:
            window_lo = best_val - aspiration
            window_hi = best_val + aspiration
        depth += 1
    return best_idx, best_val, nodes, done_depth, pv_len


def flatten_weights(weights) -> tuple[np.ndarray, np.ndarray]:
    """[W0, b0, W1, b1, ...] (W of shape (out, in)) -> (flat float32 params, layer sizes)."""
    if len(weights) % 2 or not weights:
        raise ValueError("weights must be W0, b0, W1, b1, ...")
    sizes = [int(np.asarray(weights[0]).shape[1])]
    flat = []
    for i in range(0, len(weights), 2):
        W = np.asarray(weights[i], np.float32)
        bias = np.asarray(weights[i + 1], np.float32).reshape(-1)
        if W.ndim != 2 or W.shape[1] != sizes[-1] or bias.shape[0] != W.shape[0]:
            raise ValueError(f"layer {i // 2}: W {W.shape} / b {bias.shape} do not chain from {sizes[-1]} inputs")
        sizes.append(W.shape[0])
        flat += [W.reshape(-1), bias]
    if sizes[-1] != 1:
        raise ValueError("the last layer must have a single output")
    return np.concatenate(flat).astype(np.float32), np.asarray(sizes, np.int64)


class Net:
    """A small tanh MLP on checkers32_v1 features, evaluated in numba (see the module docstring)."""

    eval_mode = 1

    def __init__(self, weights):
        self.params, self.sizes = flatten_weights(weights)
        if self.sizes[0] != NFEAT:
            raise ValueError(f"net input size {self.sizes[0]} != checkers32_v1 size {NFEAT}")

    @classmethod
    def random(cls, hidden=(64,), seed=0):
        rng = np.random.default_rng(seed)
        sizes = [NFEAT, *hidden, 1]
        ws = []
        for a, b_ in zip(sizes[:-1], sizes[1:]):
            ws += [rng.normal(0, 1 / np.sqrt(a), (b_, a)).astype(np.float32), np.zeros(b_, np.float32)]
        return cls(ws)

    def evaluate(self, X: np.ndarray) -> np.ndarray:
        return net_batch(np.ascontiguousarray(X, np.float32), self.params, self.sizes)


class CheckersAlphaBeta:
    """The numba alpha-beta with the shape of ``engine.search.Search``: built from a ``Net`` or a
    ``patterns.PatternEval`` (anything with ``eval_mode``, ``params``, ``sizes``; None: the material evaluation) and ``Limits(depth, nodes, time)``, ``search(state) -> SearchResult``;
    it holds the transposition table and history between calls, ``reset()`` clears them.

    ``result.value`` is the kernel's integer score from the side to move's view (material units or
    1000 x net; ``MATE - p`` = a win in ``p`` plies), ``result.scores`` the chosen move alone,
    ``result.depth`` the last completed iteration, ``result.info["seconds"]`` the time it took.
    ``result.move`` is None at a position without a legal move.

    ``egdb``: an endgame database packed for the search (``egdb.search_tables``/``tables_of``), or
    None (the default: no database, the search as it was). With one, positions of at most
    ``egdb.pieces`` pieces take their database value (see ``search_kernel_egdb``); a root in the
    database is played from it without a search (``result.depth`` 0, ``info["egdb"]`` True).

    ``pvs``: principal-variation search; ``contempt``: the value of a draw to the side searching is
    ``-contempt``; ``lmr``: late-move reductions after that many moves; ``aspiration``: the half-width
    of the root's aspiration window; ``partial``: a stopped iteration's best finished root move is played
    (``search_kernel_egdb``). A search with contempt keeps its table for one side: its
    draw scores are the searching side's."""

    def __init__(self, net: Net | None = None, limits: Limits = Limits(depth=6), *, tt_bits: int = 20,
                 game=None, egdb=None, pvs: bool = False, contempt: int = 0, lmr: int = 0,
                 aspiration: int = 0, partial: bool = False):
        if game is None:
            from games.checkers.game import Checkers
            game = Checkers()
        self.net, self.limits, self.tt_bits, self.game = net, limits, tt_bits, game
        self.egdb = egdb
        self.pvs, self.contempt, self.lmr, self.aspiration = bool(pvs), int(contempt), int(lmr), int(aspiration)
        self.partial = bool(partial)
        self._no_db = (None, np.full((1, 1, 1, 1), -1, np.int64), np.zeros((1, 1), np.int64))
        self.reset()

    def reset(self) -> None:
        n = 1 << self.tt_bits
        self.tt_key = np.zeros(n, np.int64)
        self.tt_val = np.zeros(n, np.int32)
        self.tt_depth = np.zeros(n, np.int16)
        self.tt_flag = np.zeros(n, np.int8)
        self.tt_move = np.zeros(n, np.int16)
        self.killers = np.zeros((MAXPLY + 2, 2), np.int64)
        self.history = np.zeros((2, 32 * 32), np.int64)

    def search(self, s, limits: Limits | None = None) -> SearchResult:
        """Search ``s`` within this search's limits (or ``limits`` for this call: the hint's
        shallower searches share the transposition table)."""
        game = self.game
        lim = self.limits if limits is None else limits
        depth, nodes, time_limit = lim.depth, lim.nodes, lim.time
        if depth is None and nodes is None and time_limit is None:
            depth = 6
        max_depth = min(int(depth), MAXPLY - 2) if depth is not None else MAXPLY - 2
        hist = np.array([zobrist(c & FULL, (c >> 32) & FULL, (c >> 64) & FULL, c >> 96)
                         for c in (s.history or (s.code,))], np.int64)
        if game.rules != "wcdf":
            hist = hist[-1:]
        if self.net is None:
            mode, params, sizes = 0, np.zeros(1, np.float32), np.ones(2, np.int64)
        else:
            mode, params, sizes = self.net.eval_mode, self.net.params, self.net.sizes
        pv = np.zeros((MAXPLY + 2, 3), np.int64)
        self.killers[:] = 0
        t0 = time.perf_counter()
        db = self.egdb
        if db is None:
            db_n, (code, sig, binom) = 0, self._no_db
        else:
            db_n, code, sig, binom = db.pieces, db.code, db.sig_off, db.binom
        try:
            idx, val, n, dd, pvl = search_kernel_egdb(
                s.b, s.w, s.k, s.turn, s.quiet, hist, game.rules == "wcdf", max_depth,
                int(nodes or 0), float(time_limit or 0.0), mode, params, sizes, self.tt_key, self.tt_val,
                self.tt_depth, self.tt_flag, self.tt_move, self.killers, self.history, pv,
                db_n, code, sig, binom, self.pvs, self.contempt, self.lmr, self.aspiration, self.partial)
        except SystemError as e:
            # Ctrl-C (or a kill turned into KeyboardInterrupt) inside the kernel's clock, which runs in
            # objmode, comes out as a SystemError caused by the interrupt: give the interrupt back
            if caused_by_interrupt(e):
                raise KeyboardInterrupt from None
            raise
        info = {"seconds": time.perf_counter() - t0}
        if db_n and idx >= 0 and dd == 0:
            info["egdb"] = True           # played from the database, no search
        if idx < 0 or game.outcome(s) is not None:
            return SearchResult(None, int(val), int(n), [], [], int(dd), info)
        pv_moves = []
        cur = s
        for j in range(int(pvl)):
            target = tuple(int(x) for x in pv[j])
            if game.outcome(cur) is not None:
                break
            found = None
            for m, after in game._moves(cur).items():
                if after == target:
                    found = m
                    break
            if found is None:
                break
            pv_moves.append(found)
            cur = game.afterstate(cur, found, check=False)
        move = pv_moves[0] if pv_moves else None
        if move is None:                   # map the root index through the kernel's order
            ob = np.empty(CAP, np.int64)
            ow = np.empty(CAP, np.int64)
            okk = np.empty(CAP, np.int64)
            gen_moves(s.b, s.w, s.k, s.turn, ob, ow, okk, np.empty((1, 1), np.int64),
                      np.empty(1, np.int64), 0, False, True)
            target = (int(ob[idx]), int(ow[idx]), int(okk[idx]))
            move = next(m for m, a in game._moves(s).items() if a == target)
        return SearchResult(move, int(val), int(n), [(move, int(val))], pv_moves, int(dd), info)
