"""2048's speed benchmarks (``tdplay bench 2048``): (a) the raw move kernel, (b) TD(0) training on one
core, with the optimised kernel against the reference one, (c) expectimax at ply 2 and 3, (d) the
2-worker training speed-up."""
from __future__ import annotations

import time

import numpy as np


def _rate(n: float, seconds: float) -> str:
    return f"{n / max(seconds, 1e-9):,.0f}"


def _td0_before_after(L, rounds: int, games: int, seed: int):
    """CPU-time moves/s of the optimised and the reference TD(0) kernels on copies of ``L``'s weights,
    alternated round by round so that a loaded machine hurts both alike; returns ((fast, ref), rounds)."""
    from games.g2048.kernels import TABLES
    from games.g2048.learner import train_td0_kernel, train_td0_reference_kernel
    W = L.net.weights.copy()
    Lay = L.net.layout()
    one = np.zeros(1, np.float32)
    rates: dict[str, list[float]] = {"fast": [], "ref": []}
    for r in range(rounds + 1):
        for name, kern in (("fast", train_td0_kernel), ("ref", train_td0_reference_kernel)):
            sc, ln, mx = (np.zeros(games, np.int64) for _ in range(3))
            t = time.process_time()
            kern(W, one, one, Lay, TABLES, games if r else 2, seed + r, 0.1, False, sc, ln, mx)
            dt = time.process_time() - t
            if r:  # round 0 compiles
                rates[name].append(ln.sum() / max(dt, 1e-9))
    return (float(np.median(rates["fast"])), float(np.median(rates["ref"]))), rounds


def speed(quick: bool, patterns: str, seed: int, skip_workers: bool) -> None:
    """Every speed bench, (a) to (d); CPU seconds of this process for (a)-(c), wall seconds for (d)."""
    from games.g2048 import kernels as B
    from games.g2048.learner import NTupleLearner
    from engine.search import Limits
    from games.g2048.search import CACHE_HITS, NTupleExpectimax
    q = quick
    B.random_games_kernel(2, 0, B.TABLES)
    n = 2000 if q else 20000
    t = time.process_time()
    moves, _ = B.random_games_kernel(n, seed, B.TABLES)
    dt = time.process_time() - t
    # each random-game move is: legal mask (4 slides) + 1 slide + 1 spawn
    print(f"(a) random play, legal mask + move + spawn: {_rate(moves, dt)} moves/s "
          f"({_rate(5 * moves, dt)} slides/s)")

    L = NTupleLearner(patterns, alpha=0.1)
    L.play_episodes(2, seed)
    warm = 500 if q else 5000
    L.play_episodes(warm, seed + 1)
    n = 1000 if q else 10000
    t = time.process_time()
    st = L.play_episodes(n, seed + 2)
    dt = time.process_time() - t
    print(f"(b) TD(0) {patterns} training, 1 core: {_rate(st.lengths.sum(), dt)} moves/s "
          f"(after {warm} warm-up games; {n} games, mean score {st.returns.mean():.0f})")
    (fast, ref), rounds = _td0_before_after(L, 3 if q else 5, 60 if q else 200, seed + 7)
    print(f"    before/after the kernel optimisation (same weights and seeds, alternated): reference "
          f"{ref:,.0f}, optimised {fast:,.0f} moves/s (medians of {rounds} rounds; x{fast / ref:.2f})")

    for ply, games in ((2, 2 if q else 10), (3, 1 if q else 2)):
        ex = NTupleExpectimax(L.net, Limits(depth=ply))
        ex.play(1, 0) if ply == 2 else None
        ex.reset()
        t = time.process_time()
        scores, mv, _ = ex.play(games, seed + 3)
        dt = time.process_time() - t
        print(f"(c) expectimax ply {ply}: {_rate(mv.sum(), dt)} moves/s over {games} game(s), "
              f"mean score {scores.mean():.0f}, cache hits {ex.stats[CACHE_HITS]:,} of {ex.stats.sum():,} chance nodes")

    if not skip_workers:
        n = 1000 if q else 6000
        rates = []
        for w in (1, 2):
            L.workers = w
            L.play_episodes(4, seed)  # compile / warm
            t = time.perf_counter()
            st = L.play_episodes(n, seed + 5)
            rates.append(st.lengths.sum() / (time.perf_counter() - t))
        print(f"(d) Hogwild 2 threads: {rates[1]:,.0f} moves/s vs {rates[0]:,.0f} with 1 "
              f"(speed-up x{rates[1] / rates[0]:.2f}, wall clock; depends on free cores)")


def sample_boards(net, seed: int, every: int) -> list[int]:
    """Every ``every``-th decision board of two games of ``net`` (one at 1 ply, one at 3, so that
    the crowded late boards a strong game reaches are in), spawns drawn from ``seed`` by the game's
    own chance step."""
    from engine.search import Limits
    from games.g2048.game import G2048
    from games.g2048.search import NTupleExpectimax
    game, rng = G2048(), np.random.default_rng(seed)
    boards: list[int] = []
    for ply in (1, 3):
        ex = NTupleExpectimax(net, Limits(depth=ply))
        s, seen = game.new_initial_state(rng), []
        while (d := ex.best_move(s.board)) >= 0:
            seen.append(s.board)
            s = game.sample_chance(game.afterstate(s, d, check=False), rng)
        boards += seen[::every]
    return boards


def move_times(model: str, ply: int, limit: str | None, downgrade: int, seed: int, every: int = 100,
               cache_bits: int = 0, out=None) -> dict[str, float]:
    """``tdplay bench 2048 --scores MODEL --move-times --ply P``: the wall time of one search at ``ply``
    (with ``limit``/``downgrade``) on every ``every``-th board of two games, one search after another
    with the cache kept, as an agent's moves are: mean, 99th percentile and slowest, to choose the
    deepest setting that answers within a second."""
    import sys
    from engine.search import Limits
    from games.g2048.model import load_model
    from games.g2048.search import NTupleExpectimax
    f = out or sys.stdout
    net, _ = load_model(model)
    boards = sample_boards(net, seed, every)
    ex = NTupleExpectimax(net, Limits(depth=ply), cache_bits=cache_bits, limit=limit, downgrade=downgrade)
    ex.best_move(boards[0])                              # compiled outside the timing
    times = []
    for b in boards:
        t = time.perf_counter()
        ex.best_move(b)
        times.append(time.perf_counter() - t)
    ts = np.asarray(times)
    row = {"boards": len(ts), "mean_s": float(ts.mean()), "p99_s": float(np.quantile(ts, 0.99)),
           "max_s": float(ts.max()), "over_1s": int(np.sum(ts > 1.0))}
    setting = f"{ply}-ply" + (f", limit {limit}" if limit else "") + (f", downgrade from {downgrade}" if downgrade else "")
    print(f"{setting}: {row['boards']} boards (every {every}th of a 1-ply and a 3-ply game, seed {seed}): "
          f"mean {1e3 * row['mean_s']:.1f} ms, 99th percentile {1e3 * row['p99_s']:.1f} ms, slowest "
          f"{1e3 * row['max_s']:.1f} ms; {row['over_1s']} over 1 s", file=f)
    return row
