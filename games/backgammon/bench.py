"""Backgammon's speed benchmarks (``tdplay bench backgammon``): move generation against gnubg_nn on the
same positions, encoding, self-play TD(lambda) training, and the fast numba search against the generic
engine search at 1/2/3-ply."""
from __future__ import annotations

import os
import time

import numpy as np

from engine.game import TdplayError

DEFAULT_MODEL = "models/backgammon/model.pt"


def _bench_positions(n_games: int, seed: int):
    from games.backgammon import Backgammon
    from engine.game import CHANCE, TERMINAL

    g = Backgammon()
    rng = np.random.default_rng(seed)
    states = []
    for _ in range(n_games):
        s = g.new_initial_state()
        while g.current_player(s) != TERMINAL:
            if g.current_player(s) == CHANCE:
                s = g.sample_chance(s, rng)
                continue
            states.append(s)
            ms = g.legal_moves(s)
            s = g.afterstate(s, ms[int(rng.integers(len(ms)))], check=False)
    return g, states



def speed(model: str | None, hidden: int, positions: int, quick: bool) -> None:
    """Every speed bench: movegen (ours, gnubg_nn), legal_moves, encoding, training and search."""
    from games.backgammon import kernels as K
    from games.backgammon.learner import BackgammonTDLearner
    from games.backgammon.game import gnubg_board

    g, states = _bench_positions(10 if quick else 60, 1)
    boards = np.stack([s.rows() for s in states])
    movers = np.array([s.turn for s in states], np.int64)
    dice = np.array([s.dice for s in states], np.int64)
    ws = K.Workspace()
    wargs = (ws.out_me, ws.out_opp, ws.out_steps, ws.out_nsteps, ws.hk1, ws.hk2, ws.hgen, ws.st,
             ws.stk_me, ws.stk_opp, ws.src, ws.anych, ws.steps, ws.dice)
    K.count_afterstates(boards[:2], movers[:2], dice[:2], *wargs)  # compile / load
    reps = 3 if quick else 10
    t = time.perf_counter()
    for _ in range(reps):
        total = K.count_afterstates(boards, movers, dice, *wargs)
    dt = time.perf_counter() - t
    print(f"movegen (numba)    {len(states)} positions, {total} afterstates: "
          f"{total * reps / dt / 1e6:.2f} M afterstates/s, {len(states) * reps / dt / 1e3:.0f} k positions/s")
    try:
        import gnubg_nn

        gbs = [gnubg_board(s) for s in states]
        t = time.perf_counter()
        gt = 0
        for b, s in zip(gbs, states):
            gt += max(1, len(gnubg_nn.moves(b, s.dice[0], s.dice[1])))
        dt = time.perf_counter() - t
        print(f"movegen (gnubg_nn) same positions, {gt} afterstates: {gt / dt / 1e6:.2f} M afterstates/s "
              f"(includes Python call overhead)")
    except ImportError:
        print("movegen (gnubg_nn) not installed")
    t = time.perf_counter()
    nl = 0
    for s in states:
        nl += len(g.legal_moves(s))
    dt = time.perf_counter() - t
    print(f"legal_moves (Python API, Move objects): {nl / dt / 1e6:.2f} M moves/s")
    enc = np.empty((len(states), K.N_INPUTS), np.float32)
    turns = movers.astype(np.int8)
    K.encode_batch(boards[:2].astype(np.int8), turns[:2], enc[:2])
    t = time.perf_counter()
    for _ in range(reps * 10):
        K.encode_batch(boards, turns, enc)
    dt = time.perf_counter() - t
    print(f"encode tesauro198  {len(states) * reps * 10 / dt / 1e6:.2f} M rows/s")
    n = 50 if quick else 500
    # every mode starts from the same weights (the shipped net if it fits), so the games are alike
    start = model or (DEFAULT_MODEL if os.path.isfile(DEFAULT_MODEL) else "")
    try:
        BackgammonTDLearner(hidden=hidden, start_from=start)
    except TdplayError:   # another hidden size: start from random weights instead
        start = ""
    print(f"training from {start or 'random weights'}:")
    for label, kw in (("TD(lambda=0.7)", dict(lam=0.7)), ("TD(0)", dict(lam=0.0)),
                      ("TD(0) + mirror", dict(lam=0.0, mirror=True))):
        L = BackgammonTDLearner(hidden=hidden, start_from=start, **kw)
        L.play_episodes(1, 0)  # compile / load
        t = time.perf_counter()
        st = L.play_episodes(n, 1)
        dt = time.perf_counter() - t
        print(f"training {label} H={hidden}: {n / dt:.0f} games/s, "
              f"{st.lengths.sum() / dt / 1e3:.1f} k decisions/s ({st.lengths.mean():.1f} decisions/game, one core)")
    for enc in ("tesauro200_v2", "tesauro211_v3"):          # the later encoders, from random weights
        L = BackgammonTDLearner(hidden=hidden, lam=0.0, mirror=True, encoder=enc)
        L.play_episodes(1, 0)
        t = time.perf_counter()
        st = L.play_episodes(n // 2, 1)
        dt = time.perf_counter() - t
        print(f"training TD(0) + mirror on {enc} (random weights) H={hidden}: {n // 2 / dt:.0f} games/s "
              f"({st.lengths.mean():.1f} decisions/game)")
    for target, kw in (("backup2", {}), ("rollout", dict(trials=36, truncate=6))):   # learning from search
        L = BackgammonTDLearner(hidden=hidden, start_from=start, lam=0.0, mirror=True, target=target, **kw)
        L.play_episodes(1, 0)
        games = max(2, n // (12 if target == "backup2" else 80))
        t = time.perf_counter()
        st = L.play_episodes(games, 1)
        dt = time.perf_counter() - t
        extra = f" ({kw['trials']} trials x {kw['truncate']} plays)" if kw else ""
        print(f"training target={target}{extra}: {st.extra['targets_per_s']:.0f} positions/s of targets, "
              f"{games / dt:.1f} games/s in all ({st.extra['positions'] / games:.0f} positions/game)")
    bench_search(model, hidden, 10 if quick else positions, quick)


def _fast_search(model: str | None, hidden: int, ply: int, **kw):
    """(search, net label) for the bench: a model file, or an untrained net of ``hidden`` units."""
    from engine.search import Limits
    from games.backgammon.search import BackgammonSearch

    if model is None and os.path.isfile(DEFAULT_MODEL):
        model = DEFAULT_MODEL
    if model is not None:
        from engine.value import load_model
        net, info = load_model(model, game="backgammon")
        label = f"{model} (198-{net.sizes[1]}-5)"
    else:
        from games.backgammon.learner import BackgammonTDLearner
        L = BackgammonTDLearner(hidden=hidden, init_seed=0)
        net = (L.W1, L.b1, L.W2, L.b2)
        label = f"untrained 198-{hidden}-5 net (no {DEFAULT_MODEL})"
    return BackgammonSearch(net, Limits(depth=ply), **kw), net, label


def midgame_positions(n: int, seed: int, search) -> list:
    """``n`` decision states from decisions 8-40 of 1-ply self-play games of ``search``'s net."""
    from engine.game import CHANCE, TERMINAL
    from games.backgammon import Backgammon

    g = Backgammon()
    rng = np.random.default_rng(seed)
    out: list = []
    while len(out) < n:
        s, k = g.new_initial_state(), 0
        while g.current_player(s) != TERMINAL and len(out) < n:
            if g.current_player(s) == CHANCE:
                s = g.sample_chance(s, rng)
                continue
            if 8 <= k <= 40 and rng.random() < 0.3:
                out.append(s)
            moves = g.legal_moves(s)
            m = moves[int(rng.integers(len(moves)))] if rng.random() < 0.1 else search.search(s).move
            s = g.afterstate(s, m, check=False)
            k += 1
    return out


def bench_search(model: str | None, hidden: int, positions: int, quick: bool) -> dict:
    """Time per move of the fast numba search and the generic engine Expectimax at 1/2/3-ply
    (root filter 8 within 0.16; 3-ply replies 2 within 0.04 for the fast search, the generic one
    uses one margin everywhere: 8 within 0.16). Returns {label: seconds per move}."""
    from engine.search import Expectimax, Greedy, Limits
    from engine.value import NumbaMLP, make_evaluator
    from games.backgammon import Backgammon
    from games.backgammon.search import weights_of

    g = Backgammon()
    s1, net, label = _fast_search(model, hidden, 1)
    states = midgame_positions(positions, 7, s1)
    W1, b1, W2, b2 = weights_of(net)
    ev = make_evaluator(g.encoder(), NumbaMLP([198, W1.shape[0], 5], "sigmoid", "sigmoid", [W1, b1, W2, b2]))
    print(f"search: time per move on {len(states)} mid-game positions, {label}")
    out = {}
    n_generic = {1: len(states), 2: min(len(states), 5 if quick else 20), 3: 1 if quick else 4}
    for ply in (1, 2, 3):
        fast, _, _ = _fast_search(model, hidden, ply)
        fast.search(states[0])  # compile / load
        t = time.perf_counter()
        nodes = 0
        for s in states:
            nodes += fast.search(s).nodes
        dt = (time.perf_counter() - t) / len(states)
        out[f"fast{ply}"] = dt
        gen = Greedy(g, ev) if ply == 1 else Expectimax(g, ev, Limits(depth=ply), filter_keep=8, filter_margin=0.16)
        sub = states[:n_generic[ply]]
        t = time.perf_counter()
        for s in sub:
            gen.reset()
            gen.search(s)
        dg = (time.perf_counter() - t) / len(sub)
        out[f"generic{ply}"] = dg
        same = dt
        if ply == 3:   # the generic search has one margin for all levels: time ours on its filter too
            wide, _, _ = _fast_search(model, hidden, 3, deep_keep=8, deep_margin=0.16)
            t = time.perf_counter()
            for s in sub:
                wide.search(s)
            same = (time.perf_counter() - t) / len(sub)
            out["fast3_wide"] = same
        print(f"  {ply}-ply  numba {1e3 * dt:9.2f} ms/move ({nodes / len(states):6.0f} evals/move)   "
              f"generic engine search {1e3 * dg:9.1f} ms/move (on {len(sub)})"
              + (f"; numba on its filter {1e3 * same:.1f} ms/move" if ply == 3 else "")
              + f"   x{dg / same:.0f}", flush=True)
    print("  filters: root 8 within 0.16; 3-ply replies 2 within 0.04 (numba default), "
          "8 within 0.16 (generic)")
    return out


