"""Afterstate TD learners for 2048 n-tuple networks (the ``engine.learner.Learner`` protocol).

Every episode runs inside one numba kernel that plays greedily — the move maximising
``r + V(afterstate)``, ties to the lowest move id — and learns online:

- **TD(0)** (``lam=0``, Szubert & Jaśkowski 2014): after choosing the next afterstate ``s'`` with reward
  ``r``, ``V(s) += alpha * (r + V(s') - V(s))`` for the previous afterstate ``s``; the last afterstate
  of a game has target 0.
- **TD(lambda)** (``lam>0``, TDL2048 style): a truncated forward-view lambda-return over a window of the
  last ``horizon`` afterstates. When the window is full, the oldest afterstate ``s_t`` moves towards
  ``G_t = r_{t+1} + (1-lam) V(s_{t+1}) + lam G_{t+1}`` cut at ``G_{t+h} = V(s_{t+h})``; the window is
  flushed at the end of the game (the terminal contributes 0). The ``V(s_{t+k})`` are the values the
  net gave when those afterstates were chosen (at most ``horizon`` updates old), as in TDL2048.
- **TC** (``tc=True``, Jaśkowski 2018 temporal coherence): every weight has its own rate
  ``|E_i| / A_i`` (1 until it was first updated), where ``E_i`` sums and ``A_i`` sums the absolute
  values of the weight's past updates; ``alpha`` then plays the role of the meta learning rate
  (1.0 in the paper). Triples the memory.
- **Optimistic initialisation** (``init=V0``, Guei et al. 2021): every weight starts at
  ``V0 / num_features`` so V(any board) starts at ``V0`` (e.g. 320000), which drives exploration.

- **Backward TD(lambda)** (``backward=True``, Matsuzaki 2017; TDL2048's default TD(lambda)): the episode is
  played to its end with the weights fixed, recording the afterstates ``a_0 .. a_{T-1}`` and the rewards
  ``r_t`` of the moves that made them; then the afterstates are updated from the last to the first. The
  last one moves towards 0; ``a_t`` moves towards ``G_t = r_{t+1} + (1-lam) V(a_{t+1}) + lam G_{t+1}``,
  where ``V(a_{t+1})`` is read *after* ``a_{t+1}``'s own update, so what the end of the game taught reaches
  its start in one pass (``lam=0`` gives backward TD(0)). ``horizon`` plays no part. With ``tc=True``
  every update uses the TC step sizes (backward TC(lambda), ``alpha=1.0``).
- **Restart** (``restart=True``, needs ``backward=True``; Matsuzaki 2017, TDL2048's ``restart`` with
  ``L`` = ``restart_min_length`` and ``at`` = ``restart_at``): when an episode made at least
  ``restart_min_length`` moves, the next episode starts from the state (a board with the player to move)
  before move ``floor(restart_at * T)`` of that episode's own ``T`` moves, instead of a new board; an
  episode shorter than that is followed by a new game. Each restarted episode learns only from its own
  moves (the prefix was learned by the episode that played it), so the late game is trained more often.
  A pending restart is part of the learner's state (checkpoints keep it), so a resumed run equals the
  uninterrupted one.

  **What counts as a game with restarts**: ``play_episodes(n)`` plays ``n`` *episodes*, fresh or
  restarted, as TDL2048 counts its training episodes; ``--games`` therefore counts episodes, and the
  number of fresh games is reported separately (``fresh_games``: cumulative, in the metrics). Scores are
  whole-game scores: an episode's return is the score of the game it belongs to, the restarted prefix
  included (prefix score + this episode's moves' score), so ``mean_return`` never reports the score of a
  game's tail as if it were a game; ``lengths`` are the moves the episode itself played (the work done and
  learned). ``fresh_score_mean`` averages only the episodes that began from a new board (NaN in a chunk
  without any), the plain self-play score of the current weights; restarted games share their prefix with
  an earlier episode and are not independent games. With restarts ``mean_return`` is *not* a measure of
  strength: a long game is restarted more often (a chain lasts about log2(T / restart_min_length)
  episodes), so long games are over-represented among episodes (4x6patt, lam=0.5, TC: mean_return about
  330,000 where fresh_score_mean is about 170,000). Judge a net by ``fresh_score_mean`` or a benchmark.

- **Stages** (``stages=16384`` or ``stages=16384,32768``; Jaśkowski 2018's multi-stage weights with weight
  promotion): every stage has its own full set of tables. The stage of a board is the number of boundaries
  at or below its largest tile; as the largest tile never shrinks in a game, that is also the stage the
  episode has reached. An afterstate is valued and learned on its own stage's tables, in learning and in
  search alike. A stage's tables (weights and TC accumulators) start as a copy of the stage below when
  the first afterstate of that stage is learned (``stage_ready`` marks the promoted stages; checkpoints
  keep it); until then a board of that stage is valued with the stage below, the values promotion will
  copy. TD(0) and backward TD(lambda) (restarts included) take stages; the forward lambda-return and
  ``workers=2`` do not. Without ``stages`` nothing changes: the one-stage kernels run as before.

``play_episodes(n, seed)`` seeds the kernels' spawn generator (``kernels.rng_state``) with ``seed``, so
the results depend only on the weights, the traces and the seed. ``workers=2`` runs the chunk on two threads
sharing one weight table without locks (Hogwild!); the updates then race, so that mode is *not*
deterministic — use it for speed, not for reproducible runs.
"""
from __future__ import annotations

import sys
import threading
from typing import Any

import numpy as np
from numba import njit

from engine.game import TdplayError
from engine.learner import EpisodeStats
from games.g2048.kernels import TABLES, _rows, max_exp, move, new_board, rng_state, spawn, stage_of, transpose
from games.g2048 import _preset_kernels as _pk
from games.g2048._prefetch import prefetch
from games.g2048.ntuple import (NTupleNet, nt_indices, nt_indices_at, nt_value, nt_value_at, parse_stages, preset_id,
                                stages_string)


@njit(cache=True, inline="always")
def _greedy(W, L, tbl, b):
    """(best afterstate, its reward, r + V(afterstate), found) over the legal moves of ``b``."""
    best_v = -1e300
    best_a = b
    best_r = 0
    found = False
    for d in range(4):
        a, r = move(b, d, tbl)
        if a != b:
            v = r + nt_value(W, L, a)
            if v > best_v:
                best_v = v
                best_a = a
                best_r = r
                found = True
    return best_a, best_r, best_v, found


@njit(cache=True, inline="always")
def _learn(W, E, A, L, idx, b, target, scale, use_tc):
    """Move V(b) towards ``target`` (step ``scale`` = alpha / features per weight); return |error|."""
    nt_indices(L, b, idx)
    v = 0.0
    for f in range(idx.shape[0]):
        v += W[idx[f]]
    step = scale * (target - v)
    if use_tc:
        for f in range(idx.shape[0]):
            i = idx[f]
            a = A[i]
            rate = abs(E[i]) / a if a > 0 else np.float32(1.0)
            W[i] += np.float32(step * rate)
            E[i] += np.float32(step)
            A[i] += np.float32(abs(step))
    else:
        s32 = np.float32(step)
        for f in range(idx.shape[0]):
            W[idx[f]] += s32
    return abs(target - v)


@njit(cache=True)
def _candidates_generic(W, L, tbl, b, buf, base, afters, rews):
    """The greedy step with its feature indices kept: writes each legal afterstate of ``b`` (move order)
    into ``afters``/``rews`` and its F = 8*P indices into ``buf[base + j*F:base + (j+1)*F]``, prefetching
    their weights before any is summed; returns (number of legal moves, index of the best, r + V of it).

    Same choice and the same value, bit for bit, as ``_greedy``: the values are summed in
    ``nt_value``'s order and ties go to the lowest move id. The presets use generated copies with their
    constants (``_preset_kernels.candidates<id>``, same signature)."""
    P = L[3].shape[0]
    F = 8 * P
    t = transpose(b)
    nl = 0
    for d in range(4):  # UP, RIGHT, DOWN, LEFT, with the board transposed once for the vertical moves
        if d == 0:
            x, rr = _rows(t, tbl, 0)
            a = transpose(x)
        elif d == 1:
            a, rr = _rows(b, tbl, 1)
        elif d == 2:
            x, rr = _rows(t, tbl, 1)
            a = transpose(x)
        else:
            a, rr = _rows(b, tbl, 0)
        if a != b:
            afters[nl] = a
            rews[nl] = np.int64(rr)
            o = base + nl * F
            nt_indices_at(L, a, buf, o)
            for f in range(F):
                prefetch(W, buf[o + f])
            nl += 1
    best = 0
    best_v = -1e300
    for j in range(nl):
        v = rews[j] + nt_value_at(W, buf, base + j * F, P)
        if v > best_v:
            best_v = v
            best = j
    return nl, best, best_v


@njit(cache=True)
def _learn_plain_generic(W, idx, o, F, target, scale):
    """``_learn`` without TC on indices already computed (``idx[o:o+F]``): the same arithmetic in the same
    order (the presets use generated copies: ``_preset_kernels.learn_at<id>``)."""
    v = 0.0
    for f in range(F):
        v += W[idx[o + f]]
    s32 = np.float32(scale * (target - v))
    for f in range(F):
        W[idx[o + f]] += s32
    return abs(target - v)


@njit(cache=True, inline="always")
def _learn_tc_at(W, E, A, idx, o, F, target, scale):
    """``_learn`` with TC on indices already computed (``idx[o:o+F]``), the same arithmetic in the same order."""
    v = 0.0
    for f in range(F):
        v += W[idx[o + f]]
    step = scale * (target - v)
    for f in range(F):
        i = idx[o + f]
        a = A[i]
        rate = abs(E[i]) / a if a > 0 else np.float32(1.0)
        W[i] += np.float32(step * rate)
        E[i] += np.float32(step)
        A[i] += np.float32(abs(step))
    return abs(target - v)


@njit(cache=True, nogil=True)
def _td0_loop(cand, learn, W, E, A, L, tbl, n, seed, alpha, use_tc, scores, lengths, maxexp):
    """The TD(0) kernel body, compiled once per (candidates, learn) pair so the presets run with constants."""
    st = rng_state(seed)
    P = L[3].shape[0]
    F = 8 * P
    buf = np.empty(8 * F, np.uint64)    # unsigned indices: no negative-index fix-up (ntuple._index_expr)
    afters = np.zeros(4, np.uint64)
    rews = np.zeros(4, np.int64)
    scale = alpha / F
    err = 0.0
    nupd = 0
    for g in range(n):
        b = new_board(st)
        score = 0
        steps = 0
        have_prev = False
        base = 0
        po = 0
        while True:
            nl, j, v = cand(W, L, tbl, b, buf, base, afters, rews)
            if nl == 0:
                break
            if have_prev:
                if use_tc:
                    err += _learn_tc_at(W, E, A, buf, po, F, v, scale)
                else:
                    err += learn(W, buf, po, F, v, scale)
                nupd += 1
            po = base + j * F      # the chosen afterstate's indices stay where they are ...
            base = 4 * F - base    # ... and the next candidates go to the other half of buf
            have_prev = True
            score += rews[j]
            steps += 1
            b = spawn(afters[j], st)
        if have_prev:
            if use_tc:
                err += _learn_tc_at(W, E, A, buf, po, F, 0.0, scale)
            else:
                err += learn(W, buf, po, F, 0.0, scale)
            nupd += 1
        scores[g] = score
        lengths[g] = steps
        maxexp[g] = max_exp(b)
    return err, nupd


_this = sys.modules[__name__]   # see the entry kernels below: functions named through a module are cacheable
_PRESET_TD0 = {1: _pk.td0_1, 2: _pk.td0_2, 3: _pk.td0_3, 4: _pk.td0_4}


def train_td0_kernel(W, E, A, L, tbl, n, seed, alpha, use_tc, scores, lengths, maxexp):
    """TD(0) self-play of ``n`` games (see the module docstring); returns (sum of |TD error|, updates).

    Each candidate afterstate's feature indices are computed once and serve its prefetch, its value and,
    if it is chosen, the next update (two halves of the index buffer alternate, so nothing is copied or
    recomputed). Without TC the presets run generated copies of ``_td0_loop`` with their shifts and sizes
    as constants (``_preset_kernels.td0_<id>``). The results are those of ``train_td0_reference_kernel``
    to the last bit (tests check weights, scores and errors). Releases the GIL (``workers=2``)."""
    pid = preset_id(L)
    if not use_tc and pid in _PRESET_TD0:
        return _PRESET_TD0[pid](W, L, tbl, n, seed, alpha, scores, lengths, maxexp)
    return _td0_generic(W, E, A, L, tbl, n, seed, alpha, use_tc, scores, lengths, maxexp)


@njit(cache=True, nogil=True)
def _td0_generic(W, E, A, L, tbl, n, seed, alpha, use_tc, scores, lengths, maxexp):
    return _td0_loop(_this._candidates_generic, _this._learn_plain_generic, W, E, A, L, tbl, n, seed, alpha,
                     use_tc, scores, lengths, maxexp)


# Entry kernels that name their candidates function instead of taking it as an argument: a kernel called
# from Python with a function argument is typed by that function object, which is new in every process,
# so numba's cache never hits and every run compiled the whole loop again (about 35 s). They name it as a
# module attribute (``_pk.candidates1``, ``_this._candidates_generic``): a function read from a module is a
# compile-time constant, whereas one read as a plain global is lowered as the object's address, which numba
# refuses to cache ("dynamic globals").


@njit(cache=True, nogil=True)
def train_td0_reference_kernel(W, E, A, L, tbl, n, seed, alpha, use_tc, scores, lengths, maxexp):
    """The plain TD(0) kernel (phase 1): greedy by ``nt_value``, update through ``nt_indices``. Kept as the
    slow reference the optimised ``train_td0_kernel`` is tested against, and for the bench's before/after."""
    st = rng_state(seed)
    idx = np.empty(8 * L[3].shape[0], np.int64)
    scale = alpha / idx.shape[0]
    err = 0.0
    nupd = 0
    for g in range(n):
        b = new_board(st)
        score = 0
        steps = 0
        prev = b
        have_prev = False
        while True:
            a, r, v, found = _greedy(W, L, tbl, b)
            if not found:
                break
            if have_prev:
                err += _learn(W, E, A, L, idx, prev, v, scale, use_tc)
                nupd += 1
            prev = a
            have_prev = True
            score += r
            steps += 1
            b = spawn(a, st)
        if have_prev:
            err += _learn(W, E, A, L, idx, prev, 0.0, scale, use_tc)
            nupd += 1
        scores[g] = score
        lengths[g] = steps
        maxexp[g] = max_exp(b)
    return err, nupd


@njit(cache=True, inline="always")
def _lambda_return(rs, vs, start, m, cap, lam, terminal):
    """Lambda-return of ring slot ``start`` over the ``m`` slots after it (ring of size ``cap``)."""
    g = 0.0
    if not terminal:
        g = vs[(start + m) % cap]
    for j in range(m, 0, -1):
        k = (start + j) % cap
        g = rs[k] + (1.0 - lam) * vs[k] + lam * g
    return g


@njit(cache=True, nogil=True)
def train_lambda_kernel(W, E, A, L, tbl, n, seed, alpha, lam, horizon, use_tc,
                        scores, lengths, maxexp):
    st = rng_state(seed)
    idx = np.empty(8 * L[3].shape[0], np.int64)
    scale = alpha / idx.shape[0]
    cap = horizon + 1
    bs = np.zeros(cap, np.uint64)
    rs = np.zeros(cap, np.float64)
    vs = np.zeros(cap, np.float64)
    err = 0.0
    nupd = 0
    for g in range(n):
        b = new_board(st)
        score = 0
        steps = 0
        head = 0   # ring slot of the oldest afterstate in the window
        cnt = 0
        while True:
            a, r, v, found = _greedy(W, L, tbl, b)
            if not found:
                break
            k = (head + cnt) % cap
            bs[k] = a
            rs[k] = r
            vs[k] = v - r
            cnt += 1
            if cnt == cap:
                target = _lambda_return(rs, vs, head, horizon, cap, lam, False)
                err += _learn(W, E, A, L, idx, bs[head], target, scale, use_tc)
                nupd += 1
                head = (head + 1) % cap
                cnt -= 1
            score += r
            steps += 1
            b = spawn(a, st)
        while cnt > 0:
            target = _lambda_return(rs, vs, head, cnt - 1, cap, lam, True)
            err += _learn(W, E, A, L, idx, bs[head], target, scale, use_tc)
            nupd += 1
            head = (head + 1) % cap
            cnt -= 1
        scores[g] = score
        lengths[g] = steps
        maxexp[g] = max_exp(b)
    return err, nupd


@njit(cache=True, inline="always")
def _sum_at(W, idx, o, F):
    """V from the indices ``idx[o:o+F]`` summed in feature order (the order the update steps use)."""
    v = 0.0
    for f in range(F):
        v += W[idx[o + f]]
    return v


@njit(cache=True)
def _grow_u64(x):
    y = np.empty(2 * x.shape[0], np.uint64)
    y[:x.shape[0]] = x
    return y


@njit(cache=True)
def _grow_i64(x):
    y = np.empty(2 * x.shape[0], np.int64)
    y[:x.shape[0]] = x
    return y


@njit(cache=True, nogil=True)
def _backward_loop(cand, W, E, A, L, tbl, n, seed, alpha, lam, use_tc, restart, min_len, at,
                   rst_i, rst_b, scores, lengths, maxexp, starts, pscores, pmoves):
    """Backward TD(lambda) / TC(lambda) with optional restarts (see the module docstring), compiled once per
    candidates function so the presets run with their constants.

    ``rst_i = [pending, prefix score, prefix moves]`` and ``rst_b = [board]`` carry a pending restart in and
    out (across calls). Per episode ``g``: ``scores[g]`` the whole-game score (prefix included),
    ``lengths[g]`` the moves this episode played, ``starts[g]`` its first board, ``pscores[g]`` /
    ``pmoves[g]`` the score and moves of the restarted prefix (0 for a new game)."""
    st = rng_state(seed)
    P = L[3].shape[0]
    F = 8 * P
    buf = np.empty(4 * F, np.uint64)
    afters = np.zeros(4, np.uint64)
    rews = np.zeros(4, np.int64)
    ib = np.empty(2 * F, np.uint64)
    sts = np.empty(1 << 14, np.uint64)   # state before move t
    aft = np.empty(1 << 14, np.uint64)   # afterstate of move t
    rw = np.empty(1 << 14, np.int64)     # reward of move t
    cum = np.empty(1 << 14, np.int64)    # this episode's score before move t
    scale = alpha / F
    err = 0.0
    nupd = 0
    for g in range(n):
        if rst_i[0] != 0:
            b = rst_b[0]
            score0 = rst_i[1]
            moves0 = rst_i[2]
        else:
            b = new_board(st)
            score0 = 0
            moves0 = 0
        starts[g] = b
        pscores[g] = score0
        pmoves[g] = moves0
        T = 0
        score = 0
        while True:
            nl, j, v = cand(W, L, tbl, b, buf, 0, afters, rews)
            if nl == 0:
                break
            if T == sts.shape[0]:
                sts = _grow_u64(sts)
                aft = _grow_u64(aft)
                rw = _grow_i64(rw)
                cum = _grow_i64(cum)
            sts[T] = b
            aft[T] = afters[j]
            rw[T] = rews[j]
            cum[T] = score
            score += rews[j]
            T += 1
            b = spawn(afters[j], st)
        if T > 0:
            o = 0
            nt_indices_at(L, aft[T - 1], ib, 0)
            ret = 0.0
            for t in range(T - 1, -1, -1):
                if t > 0:  # the next afterstate's indices, fetched while this one updates
                    o2 = F - o
                    nt_indices_at(L, aft[t - 1], ib, o2)
                    for f in range(F):
                        prefetch(W, ib[o2 + f])
                    if use_tc:
                        for f in range(F):
                            prefetch(E, ib[o2 + f])
                            prefetch(A, ib[o2 + f])
                if use_tc:
                    err += _learn_tc_at(W, E, A, ib, o, F, ret, scale)
                else:
                    err += _learn_plain_generic(W, ib, o, F, ret, scale)
                nupd += 1
                if t > 0:
                    ret = rw[t] + (1.0 - lam) * _sum_at(W, ib, o, F) + lam * ret
                    o = F - o
        scores[g] = score0 + score
        lengths[g] = T
        maxexp[g] = max_exp(b)
        if restart and T >= min_len:
            k = np.int64(T * at)
            if k > T - 1:
                k = T - 1
            rst_i[0] = 1
            rst_b[0] = sts[k]
            rst_i[1] = score0 + cum[k]
            rst_i[2] = moves0 + k
        else:
            rst_i[0] = 0
            rst_b[0] = np.uint64(0)
            rst_i[1] = 0
            rst_i[2] = 0
    return err, nupd


# ---------------------------------------------------------------------------------------------
# multi-stage kernels (``stages=``): W, E, A of shape (stages, size), ``ready`` the promoted stages
# ---------------------------------------------------------------------------------------------
@njit(cache=True)
def _promote(W, E, A, ready, s):
    """Give stage ``s`` (and any unpromoted stage below it) its own tables: a copy of the stage below,
    weights and TC accumulators alike (Jaśkowski 2018's weight promotion), once."""
    for k in range(1, s + 1):
        if ready[k] == 0:
            W[k, :] = W[k - 1, :]
            E[k, :] = E[k - 1, :]
            A[k, :] = A[k - 1, :]
            ready[k] = 1


@njit(cache=True, inline="always")
def _table(ready, s):
    """The table stage ``s`` is valued with: its own once promoted, else the last promoted one below it
    (the values promotion will copy)."""
    while s > 0 and ready[s] == 0:
        s -= 1
    return s


@njit(cache=True, inline="always")
def _learn_staged(W, E, A, ready, s, idx, o, F, target, scale, use_tc):
    """One update of an afterstate of stage ``s`` on its own tables, promoting them first if needed."""
    if ready[s] == 0:
        _promote(W, E, A, ready, s)
    if use_tc:
        return _learn_tc_at(W[s], E[s], A[s], idx, o, F, target, scale)
    return _learn_plain_generic(W[s], idx, o, F, target, scale)


@njit(cache=True)
def _candidates_staged(W, ready, SB, L, tbl, b, buf, base, afters, rews, stg):
    """``_candidates_generic`` on a multi-stage net: each afterstate valued on its stage's table
    (``stg[j]`` gets the stage of afterstate ``j``); the same sums, the same choice rule."""
    P = L[3].shape[0]
    F = 8 * P
    nl = 0
    for d in range(4):
        a, rr = move(b, d, tbl)
        if a != b:
            afters[nl] = a
            rews[nl] = np.int64(rr)
            stg[nl] = stage_of(SB, a)
            nt_indices_at(L, a, buf, base + nl * F)
            nl += 1
    best = 0
    best_v = -1e300
    for j in range(nl):
        v = rews[j] + nt_value_at(W[_table(ready, stg[j])], buf, base + j * F, P)
        if v > best_v:
            best_v = v
            best = j
    return nl, best, best_v


@njit(cache=True, nogil=True)
def train_td0_staged_kernel(W, E, A, ready, SB, L, tbl, n, seed, alpha, use_tc, scores, lengths, maxexp):
    """``_td0_loop`` on a multi-stage net: the previous afterstate learns on its own stage's tables."""
    st = rng_state(seed)
    P = L[3].shape[0]
    F = 8 * P
    buf = np.empty(8 * F, np.uint64)
    afters = np.zeros(4, np.uint64)
    rews = np.zeros(4, np.int64)
    stg = np.zeros(4, np.int64)
    scale = alpha / F
    err = 0.0
    nupd = 0
    for g in range(n):
        b = new_board(st)
        score = 0
        steps = 0
        have_prev = False
        base = 0
        po = 0
        ps = 0
        while True:
            nl, j, v = _candidates_staged(W, ready, SB, L, tbl, b, buf, base, afters, rews, stg)
            if nl == 0:
                break
            if have_prev:
                err += _learn_staged(W, E, A, ready, ps, buf, po, F, v, scale, use_tc)
                nupd += 1
            po = base + j * F
            ps = stg[j]
            base = 4 * F - base
            have_prev = True
            score += rews[j]
            steps += 1
            b = spawn(afters[j], st)
        if have_prev:
            err += _learn_staged(W, E, A, ready, ps, buf, po, F, 0.0, scale, use_tc)
            nupd += 1
        scores[g] = score
        lengths[g] = steps
        maxexp[g] = max_exp(b)
    return err, nupd


@njit(cache=True, nogil=True)
def train_backward_staged_kernel(W, E, A, ready, SB, L, tbl, n, seed, alpha, lam, use_tc, restart, min_len, at,
                                 rst_i, rst_b, scores, lengths, maxexp, starts, pscores, pmoves):
    """``_backward_loop`` on a multi-stage net: the afterstates are chosen on their stages' tables, and
    each learns on (and the return reads) its own stage's tables, promoted at its first update."""
    st = rng_state(seed)
    P = L[3].shape[0]
    F = 8 * P
    buf = np.empty(4 * F, np.uint64)
    afters = np.zeros(4, np.uint64)
    rews = np.zeros(4, np.int64)
    stg = np.zeros(4, np.int64)
    ib = np.empty(F, np.uint64)
    sts = np.empty(1 << 14, np.uint64)
    aft = np.empty(1 << 14, np.uint64)
    rw = np.empty(1 << 14, np.int64)
    cum = np.empty(1 << 14, np.int64)
    scale = alpha / F
    err = 0.0
    nupd = 0
    for g in range(n):
        if rst_i[0] != 0:
            b = rst_b[0]
            score0 = rst_i[1]
            moves0 = rst_i[2]
        else:
            b = new_board(st)
            score0 = 0
            moves0 = 0
        starts[g] = b
        pscores[g] = score0
        pmoves[g] = moves0
        T = 0
        score = 0
        while True:
            nl, j, v = _candidates_staged(W, ready, SB, L, tbl, b, buf, 0, afters, rews, stg)
            if nl == 0:
                break
            if T == sts.shape[0]:
                sts = _grow_u64(sts)
                aft = _grow_u64(aft)
                rw = _grow_i64(rw)
                cum = _grow_i64(cum)
            sts[T] = b
            aft[T] = afters[j]
            rw[T] = rews[j]
            cum[T] = score
            score += rews[j]
            T += 1
            b = spawn(afters[j], st)
        ret = 0.0
        for t in range(T - 1, -1, -1):
            s = stage_of(SB, aft[t])
            nt_indices_at(L, aft[t], ib, 0)
            err += _learn_staged(W, E, A, ready, s, ib, 0, F, ret, scale, use_tc)
            nupd += 1
            if t > 0:
                ret = rw[t] + (1.0 - lam) * _sum_at(W[s], ib, 0, F) + lam * ret
        scores[g] = score0 + score
        lengths[g] = T
        maxexp[g] = max_exp(b)
        if restart and T >= min_len:
            k = np.int64(T * at)
            if k > T - 1:
                k = T - 1
            rst_i[0] = 1
            rst_b[0] = sts[k]
            rst_i[1] = score0 + cum[k]
            rst_i[2] = moves0 + k
        else:
            rst_i[0] = 0
            rst_b[0] = np.uint64(0)
            rst_i[1] = 0
            rst_i[2] = 0
    return err, nupd


@njit(cache=True, nogil=True)
def _backward_preset1(W, E, A, L, tbl, n, seed, alpha, lam, use_tc, restart, min_len, at, rst_i, rst_b, scores,
                      lengths, maxexp, starts, pscores, pmoves):
    return _backward_loop(_pk.candidates1, W, E, A, L, tbl, n, seed, alpha, lam, use_tc, restart, min_len, at,
                          rst_i, rst_b, scores, lengths, maxexp, starts, pscores, pmoves)


@njit(cache=True, nogil=True)
def _backward_preset2(W, E, A, L, tbl, n, seed, alpha, lam, use_tc, restart, min_len, at, rst_i, rst_b, scores,
                      lengths, maxexp, starts, pscores, pmoves):
    return _backward_loop(_pk.candidates2, W, E, A, L, tbl, n, seed, alpha, lam, use_tc, restart, min_len, at,
                          rst_i, rst_b, scores, lengths, maxexp, starts, pscores, pmoves)


@njit(cache=True, nogil=True)
def _backward_preset3(W, E, A, L, tbl, n, seed, alpha, lam, use_tc, restart, min_len, at, rst_i, rst_b, scores,
                      lengths, maxexp, starts, pscores, pmoves):
    return _backward_loop(_pk.candidates3, W, E, A, L, tbl, n, seed, alpha, lam, use_tc, restart, min_len, at,
                          rst_i, rst_b, scores, lengths, maxexp, starts, pscores, pmoves)


@njit(cache=True, nogil=True)
def _backward_preset4(W, E, A, L, tbl, n, seed, alpha, lam, use_tc, restart, min_len, at, rst_i, rst_b, scores,
                      lengths, maxexp, starts, pscores, pmoves):
    return _backward_loop(_pk.candidates4, W, E, A, L, tbl, n, seed, alpha, lam, use_tc, restart, min_len, at,
                          rst_i, rst_b, scores, lengths, maxexp, starts, pscores, pmoves)


_PRESET_BACKWARD = {1: _backward_preset1, 2: _backward_preset2, 3: _backward_preset3, 4: _backward_preset4}


def train_backward_kernel(W, E, A, L, tbl, n: int, seed: int, alpha: float, lam: float, use_tc: bool,
                          restart: bool, min_len: int, at: float, rst_i, rst_b, scores, lengths, maxexp,
                          starts, pscores, pmoves) -> tuple[float, int]:
    """Backward TD(lambda)/TC(lambda) self-play of ``n`` episodes with optional restarts; returns (sum of
    |TD error|, updates). The presets choose their moves with their generated candidate kernels (the same
    choices, bit for bit, as the generic one)."""
    kernel = _PRESET_BACKWARD.get(preset_id(L))
    if kernel is not None:
        return kernel(W, E, A, L, tbl, n, seed, alpha, lam, use_tc, restart, min_len, at,
                      rst_i, rst_b, scores, lengths, maxexp, starts, pscores, pmoves)
    return _backward_generic(W, E, A, L, tbl, n, seed, alpha, lam, use_tc, restart, min_len, at,
                             rst_i, rst_b, scores, lengths, maxexp, starts, pscores, pmoves)


@njit(cache=True, nogil=True)
def _backward_generic(W, E, A, L, tbl, n, seed, alpha, lam, use_tc, restart, min_len, at, rst_i, rst_b, scores,
                      lengths, maxexp, starts, pscores, pmoves):
    return _backward_loop(_this._candidates_generic, W, E, A, L, tbl, n, seed, alpha, lam, use_tc, restart,
                          min_len, at, rst_i, rst_b, scores, lengths, maxexp, starts, pscores, pmoves)


class NTupleLearner:
    """Afterstate TD(0) / TD(lambda) (forward or backward) / TC learner over an n-tuple network for 2048,
with optional restarts."""

    game_name = "2048"
    model_suffix = ".npz"

    def __init__(self, patterns="4x6patt", alpha: float = 0.1, lam: float = 0.0, horizon: int = 5,
                 tc: bool = False, init: float = 0.0, workers: int = 1, start_from: str = "",
                 backward: bool = False, restart: bool = False, restart_min_length: int = 10,
                 restart_at: float = 0.5, stages: str = ""):
        tiles = parse_stages(stages)
        if tiles and lam > 0 and not backward:
            raise TdplayError("stages need lam=0 (TD(0)) or backward=true (the forward lambda-return has no stages)")
        if tiles and workers != 1:
            raise TdplayError("stages need workers=1 (a stage's promotion must not race)")
        if not alpha > 0:
            raise TdplayError(f"alpha must be > 0, got {alpha}")
        if not 0.0 <= lam <= 1.0:
            raise TdplayError(f"lam must be in [0, 1], got {lam}")
        if horizon < 1:
            raise TdplayError(f"horizon must be >= 1, got {horizon}")
        if workers not in (1, 2):
            raise TdplayError(f"workers must be 1 or 2, got {workers}")
        if restart and not backward:
            raise TdplayError("restart=true needs backward=true (restarts are implemented for backward learning)")
        if backward and workers != 1:
            raise TdplayError("backward=true needs workers=1")
        if restart_min_length < 1:
            raise TdplayError(f"restart_min_length must be >= 1, got {restart_min_length}")
        if not 0.0 <= restart_at < 1.0:
            raise TdplayError(f"restart_at must be in [0, 1), got {restart_at}")
        self.backward, self.restart = bool(backward), bool(restart)
        self.restart_min_length, self.restart_at = int(restart_min_length), float(restart_at)
        # a pending restart: [pending, prefix score, prefix moves] and [board]
        self.restart_state = np.zeros(3, np.int64)
        self.restart_board = np.zeros(1, np.uint64)
        self.fresh_games = 0
        self.last_episodes: dict[str, np.ndarray] = {}
        self.net = NTupleNet(patterns, stages=tiles)
        self.stages = stages_string(tiles)
        self.alpha, self.lam, self.horizon = float(alpha), float(lam), int(horizon)
        self.tc, self.init, self.workers = bool(tc), float(init), int(workers)
        if self.init:
            self.net.weights[:] = np.float32(self.init / self.net.num_features)
        self.start_from = str(start_from)
        start_E = start_A = None
        if self.start_from.endswith(".pt"):  # a run's checkpoint: its weights and its TC accumulators
            start, start_E, start_A = self._read_checkpoint(self.start_from)
        elif self.start_from:  # continue from a model file (e.g. the shipped one), not from zero
            from games.g2048.model import load_model
            start, _ = load_model(self.start_from, expect_encoder=self.net.feature_name)
        if self.start_from:
            if start.stages != self.net.stages and start.stages:
                raise TdplayError(f"start_from={self.start_from!r} has stages {stages_string(start.stages)!r}, "
                                  f"this learner {self.stages or 'none'!r}")
            if not tiles:
                self.net.weights[:] = start.weights
            elif not start.stages:       # a one-stage net becomes stage 0; the later stages promote from it
                self.net.weights[0] = start.weights
            else:
                R = start.weights.shape[0]
                self.net.weights[:R] = start.weights
                self.net.stage_ready[:R] = 1
        S = self.net.num_stages
        if tiles:   # per stage; without TC one dummy value each, so that promotion copies alike
            self.E = np.zeros((S, self.net.size if self.tc else 1), np.float32)
            self.A = np.zeros((S, self.net.size if self.tc else 1), np.float32)
        elif self.tc:
            self.E = np.zeros(self.net.size, np.float32)
            self.A = np.zeros(self.net.size, np.float32)
        else:
            self.E = np.zeros(1, np.float32)
            self.A = np.zeros(1, np.float32)
        if start_E is not None and self.tc:
            if tiles:   # a one-stage run's accumulators go with its weights into stage 0
                R = 1 if start_E.ndim == 1 else start_E.shape[0]
                self.E[:R], self.A[:R] = start_E.reshape(R, -1), start_A.reshape(R, -1)
            else:
                self.E[:], self.A[:] = start_E, start_A
        self.episodes = 0
        self.moves = 0

    def _read_checkpoint(self, path: str) -> tuple[NTupleNet, np.ndarray | None, np.ndarray | None]:
        """The net and TC accumulators of another run's training checkpoint (``start_from=RUN/checkpoint.pt``):
        a new run (other stages, other settings) continues from where that run stands, its per-weight step
        sizes included, instead of from the weights alone with every step size reset to 1."""
        from engine.checkpoint import load_checkpoint
        state = load_checkpoint(path, game=self.game_name, encoder=self.net.feature_name)["learner"]
        cfg = state.get("config", {})
        start = NTupleNet(cfg.get("patterns", self.net.pattern_string), stages=parse_stages(cfg.get("stages", "")))
        w = np.asarray(state["weights"], np.float32)
        if w.shape != start.weights.shape:
            raise TdplayError(f"{path}: weights of shape {w.shape}, expected {start.weights.shape}")
        start.weights[:] = w
        if start.stages:
            start.stage_ready[:] = np.asarray(state["stage_ready"], np.uint8)
        if self.tc and "tc_E" not in state:
            raise TdplayError(f"{path}: no temporal-coherence accumulators to continue with tc=true")
        E = np.asarray(state["tc_E"], np.float32) if "tc_E" in state else None
        A = np.asarray(state["tc_A"], np.float32) if "tc_A" in state else None
        return start, E, A

    @property
    def encoder_name(self) -> str:
        return self.net.feature_name

    def config(self) -> dict[str, Any]:
        return {"patterns": self.net.pattern_string, "alpha": self.alpha, "lam": self.lam,
                "horizon": self.horizon, "tc": self.tc, "init": self.init, "workers": self.workers,
                "start_from": self.start_from, "backward": self.backward, "restart": self.restart,
                "restart_min_length": self.restart_min_length, "restart_at": self.restart_at,
                **({"stages": self.stages} if self.stages else {})}   # one-stage configs stay as they were

    # -- self-play --------------------------------------------------------------------------------
    def _run(self, n: int, seed: int, scores, lengths, maxexp):
        W, L = self.net.kernel_args()
        if self.stages:
            return train_td0_staged_kernel(W, self.E, self.A, self.net.stage_ready, self.net.stage_exps, L, TABLES,
                                           n, seed, self.alpha, self.tc, scores, lengths, maxexp)
        if self.lam == 0.0:
            return train_td0_kernel(W, self.E, self.A, L, TABLES, n, seed, self.alpha, self.tc,
                                    scores, lengths, maxexp)
        return train_lambda_kernel(W, self.E, self.A, L, TABLES, n, seed, self.alpha, self.lam,
                                   self.horizon, self.tc, scores, lengths, maxexp)

    def _play_backward(self, n: int, seed: int) -> EpisodeStats:
        scores = np.zeros(n, np.int64)
        lengths = np.zeros(n, np.int64)
        maxexp = np.zeros(n, np.int64)
        starts = np.zeros(n, np.uint64)
        pscores = np.zeros(n, np.int64)
        pmoves = np.zeros(n, np.int64)
        W, L = self.net.kernel_args()
        if self.stages:
            err, nupd = train_backward_staged_kernel(
                W, self.E, self.A, self.net.stage_ready, self.net.stage_exps, L, TABLES, n, seed, self.alpha,
                self.lam, self.tc, self.restart, self.restart_min_length, self.restart_at, self.restart_state,
                self.restart_board, scores, lengths, maxexp, starts, pscores, pmoves)
        else:
            err, nupd = train_backward_kernel(
                W, self.E, self.A, L, TABLES, n, seed, self.alpha, self.lam, self.tc, self.restart,
                self.restart_min_length, self.restart_at, self.restart_state, self.restart_board,
                scores, lengths, maxexp, starts, pscores, pmoves)
        self.last_episodes = {"scores": scores, "lengths": lengths, "starts": starts,
                              "prefix_scores": pscores, "prefix_moves": pmoves}
        fresh = pmoves == 0
        self.episodes += n
        self.moves += int(lengths.sum())
        self.fresh_games += int(fresh.sum())
        tiles = np.where(maxexp > 0, 1 << maxexp, 0)
        extra = {"max_tile_mean": float(tiles.mean()) if n else 0.0,
                 "rate_2048": float((maxexp >= 11).mean()) if n else 0.0,
                 "max_tile": float(tiles.max()) if n else 0.0}
        if self.restart:
            extra.update({
                "fresh_games": float(self.fresh_games),
                "fresh_score_mean": float(scores[fresh].mean()) if fresh.any() else float("nan"),
                "game_length_mean": float((pmoves + lengths).mean()) if n else 0.0})
        if self.stages:
            extra["stages_promoted"] = float(self.net.stage_ready.sum())
        return EpisodeStats(returns=scores.astype(np.float64), lengths=lengths,
                            td_error=float(err / max(nupd, 1)), extra=extra)

    def play_episodes(self, n: int, seed: int) -> EpisodeStats:
        n = int(n)
        seed = int(seed) % (2**32)
        if self.backward:
            return self._play_backward(n, seed)
        scores = np.zeros(n, np.int64)
        lengths = np.zeros(n, np.int64)
        maxexp = np.zeros(n, np.int64)
        if self.workers == 1 or n < 2:
            err, nupd = self._run(n, seed, scores, lengths, maxexp)
        else:
            h = n // 2
            parts = [(0, h, seed), (h, n, (seed + 0x9E3779B9) % (2**32))]
            res = [None, None]

            def work(j):
                lo, hi, sd = parts[j]
                res[j] = self._run(hi - lo, sd, scores[lo:hi], lengths[lo:hi], maxexp[lo:hi])

            threads = [threading.Thread(target=work, args=(j,)) for j in range(2)]
            for t in threads:
                t.start()
            for t in threads:
                t.join()
            err, nupd = res[0][0] + res[1][0], res[0][1] + res[1][1]
        self.episodes += n
        self.moves += int(lengths.sum())
        tiles = np.where(maxexp > 0, 1 << maxexp, 0)
        extra = {"max_tile_mean": float(tiles.mean()) if n else 0.0,
                 "rate_2048": float((maxexp >= 11).mean()) if n else 0.0,
                 "max_tile": float(tiles.max()) if n else 0.0}
        if self.stages:
            extra["stages_promoted"] = float(self.net.stage_ready.sum())
        return EpisodeStats(
            returns=scores.astype(np.float64), lengths=lengths, td_error=float(err / max(nupd, 1)), extra=extra)

    # -- persistence ------------------------------------------------------------------------------
    def state_dict(self) -> dict[str, Any]:
        d: dict[str, Any] = {"weights": self.net.weights, "episodes": self.episodes, "moves": self.moves,
                             "config": self.config(), "encoder": self.encoder_name}
        if self.tc:
            d["tc_E"], d["tc_A"] = self.E, self.A
        if self.restart:
            # [pending, prefix score, prefix moves, board's 64 bits as int64]
            d["restart_state"] = np.concatenate([self.restart_state, self.restart_board.view(np.int64)])
            d["fresh_games"] = self.fresh_games
        if self.stages:
            d["stage_ready"] = self.net.stage_ready
        return d

    def load_state_dict(self, state: dict[str, Any]) -> None:
        enc = state.get("encoder")
        if enc is not None and enc != self.encoder_name:
            raise TdplayError(f"checkpoint is for features {enc!r}, this learner uses {self.encoder_name!r}")
        w = np.asarray(state["weights"], np.float32)
        if w.shape != self.net.weights.shape:
            raise TdplayError(f"checkpoint weights have shape {w.shape}, expected {self.net.weights.shape}")
        self.net.weights[:] = w
        if self.stages:
            ready = np.asarray(state.get("stage_ready", np.zeros(0, np.uint8)), np.uint8)
            if ready.shape != self.net.stage_ready.shape:
                raise TdplayError(f"checkpoint has no stage flags for {self.net.num_stages} stages")
            self.net.stage_ready[:] = ready
        if self.tc:
            if "tc_E" not in state:
                raise TdplayError("checkpoint has no temporal-coherence accumulators but tc=True")
            self.E[:] = np.asarray(state["tc_E"], np.float32)
            self.A[:] = np.asarray(state["tc_A"], np.float32)
        self.episodes = int(state.get("episodes", 0))
        self.moves = int(state.get("moves", 0))
        rst = np.asarray(state.get("restart_state", np.zeros(4, np.int64)), np.int64)
        self.restart_state[:] = rst[:3]
        self.restart_board[:] = rst[3:4].view(np.uint64)
        self.fresh_games = int(state.get("fresh_games", 0))

    def make_agent(self, ply: int = 1):
        from games.g2048.agents import NTupleAgent
        return NTupleAgent(self.net, ply=ply)

    def save_model(self, path: str, dtype: str = "float32") -> None:
        from games.g2048.model import save_model
        save_model(path, self.net, config=self.config(), dtype=dtype,
                   extra={"episodes": self.episodes, "moves": self.moves})


TRAIN_DEFAULTS = {"games": 1_000_000, "chunk": 1_000, "checkpoint_every": 20_000, "eval_every": 0,
                  "eval_games": 200, "eval_opponent": None}


def make_learner(game: Any = None, **settings: str) -> tuple[NTupleLearner, dict[str, Any]]:
    """``tdplay train 2048`` entry point: the learner with ``--set`` overrides, and run defaults.

    Settings (``--set KEY=VALUE``; the keyword arguments of ``NTupleLearner``):
        patterns: the n-tuple network: 4x6patt, 8x6patt, ... or TDL2048 pattern text (012345 456789 ...)
        alpha: step size (with tc=true the meta learning rate, 1.0 in the paper)
        lam: lambda of the truncated lambda-return (0: TD(0))
        horizon: afterstates in the truncated lambda-return's window
        tc: temporal coherence: every weight gets its own adaptive step size
        init: optimistic initialisation: the value every board starts with (e.g. 320000)
        workers: 1, or 2 threads sharing the weights without locks (faster, not reproducible)
        start_from: a model file whose weights the run starts from, or another run's checkpoint.pt (weights and TC step sizes; a one-stage run becomes stage 0)
        backward: backward TD(lambda): update the afterstates of a finished episode from its end
        restart: start the next episode inside the last long one (needs backward=true)
        restart_min_length: episodes of at least this many moves are restarted
        restart_at: a restart begins before move floor(restart_at * T) of that episode's T moves
        stages: multi-stage weights: the tiles that start a new stage (16384 or 16384,32768; default none)

    example: tdplay train 2048 --games 100000 --set patterns=4x6patt --out runs/2048
    """
    from engine.params import coerce_settings
    return NTupleLearner(**coerce_settings(NTupleLearner, settings)), dict(TRAIN_DEFAULTS)
