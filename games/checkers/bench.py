"""Checkers speed benchmarks and perft counts (the bodies of ``tdplay perft checkers`` and ``tdplay
bench checkers``): perft leaves/s, alpha-beta nodes/s on the material evaluation, a random-weights
numba MLP, the pattern (n-tuple) network at its material start and the shipped pattern net (the
measured speed of what ``tdplay play checkers`` plays), and TD-Leaf self-play games/s."""
from __future__ import annotations

import sys
import time


def perft_count(g, s, depth: int, divide: bool, unique: bool) -> int:
    """Leaves at ``depth`` plies from ``s`` (with ``divide``, each root move's count printed first); the
    time and speed go to stderr."""
    from games.checkers.kernels import perft
    perft(s.b, s.w, s.k, s.turn, 1, unique)       # load the kernel outside the timing
    t0 = time.perf_counter()
    if divide and depth >= 1:
        total = 0
        moves = g.legal_moves(s) if unique else g.all_paths(s)
        for m in moves:
            c = g.afterstate(s, m, check=False)
            n = int(perft(c.b, c.w, c.k, c.turn, depth - 1, unique))
            total += n
            print(f"{m} {n}")
    else:
        total = int(perft(s.b, s.w, s.k, s.turn, depth, unique))
    dt = time.perf_counter() - t0
    rate = total / max(dt, 1e-9)
    speed = f"{rate / 1e6:.1f} M" if rate >= 1e6 else f"{rate / 1e3:.1f} k" if rate >= 1e3 else f"{rate:.0f}"
    print(f"# {dt:.3f} s, {speed} leaves/s", file=sys.stderr)
    return total


def speed(quick: bool) -> None:
    """Perft leaves/s and search nodes/s (material eval, a random-weights numba MLP, the pattern network
    at its material start: the same positions, the pattern's depth the material's; then the shipped
    pattern net, whose tree differs), then training."""
    from games.checkers import Checkers
    from games.checkers.kernels import perft
    from engine.search import Limits
    from games.checkers.learner import pattern_material_weights
    from games.checkers.patterns import PatternEval, load_patterns
    from games.checkers.search import CheckersAlphaBeta, Net
    from games.checkers.terminal import DEFAULT_PATTERNS
    import os

    g = Checkers()
    s = g.new_initial_state()
    perft(s.b, s.w, s.k, s.turn, 2, False)          # compile / load the cache
    CheckersAlphaBeta(None, Limits(depth=2), tt_bits=10, game=g).search(s)
    CheckersAlphaBeta(Net.random((8,)), Limits(depth=2), tt_bits=10, game=g).search(s)
    pattern = PatternEval(pattern_material_weights())
    CheckersAlphaBeta(pattern, Limits(depth=2), tt_bits=10, game=g).search(s)
    depth = 9 if quick else 11
    t0 = time.perf_counter()
    n = int(perft(s.b, s.w, s.k, s.turn, depth, False))
    dt = time.perf_counter() - t0
    print(f"perft depth {depth}: {n} leaves in {dt:.2f} s = {n / dt / 1e6:.1f} M leaves/s")
    fens = [None, "B:W21,26,27,32,K2:B1,4,5,8,10,28,K29", "W:W18,22,23,25,26,27,29,30:B5,6,9,10,11,13,K32"]
    runs = [("material", None, 10 if quick else 13),
            ("mlp 134-64-1 (random weights)", Net.random((64,)), 7 if quick else 9),
            ("pattern 13x8-tuple (material start)", pattern, 10 if quick else 13)]
    if os.path.isfile(DEFAULT_PATTERNS):
        shipped = load_patterns(DEFAULT_PATTERNS)
        CheckersAlphaBeta(shipped, Limits(depth=2), tt_bits=10, game=g).search(s)
        runs.append(("pattern (shipped net)", shipped, 10 if quick else 13))
    for label, net, d in runs:
        nodes, secs = 0, 0.0
        for fen in fens:
            st = g.from_text(fen) if fen else s
            r = CheckersAlphaBeta(net, Limits(depth=d), game=g).search(st)
            nodes, secs = nodes + r.nodes, secs + r.info["seconds"]
        print(f"search {label}, depth {d} on {len(fens)} positions: {nodes} nodes in {secs:.2f} s = "
              f"{nodes / secs / 1e3:.0f} k nodes/s")
    from games.checkers.learner import CheckersTDLearner
    learner = CheckersTDLearner(g, depth=4)
    learner.play_episodes(1, 0)                       # compile / load the cache
    n_games = 10 if quick else 50
    t0 = time.perf_counter()
    st = learner.play_episodes(n_games, 1)
    dt = time.perf_counter() - t0
    print(f"training (TD-Leaf self-play, depth-4 alpha-beta, 134-32-1 net): {n_games} games in {dt:.2f} s = "
          f"{n_games / dt:.1f} games/s, {st.lengths.mean():.0f} plies/game")
