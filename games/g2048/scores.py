"""A 2048 model's score distribution (``tdplay bench 2048 --scores MODEL``): whole games played inside
numba by ``games.g2048.search.NTupleExpectimax``, in seeded chunks, on worker processes side by side, each
chunk appended to a resumable JSONL log. The pool and the log come from the command line
(``engine.commands.Services``): games do not import eval."""
from __future__ import annotations

import itertools
import json
import os
import sys
import time
from typing import Any, Callable

import numpy as np

from engine.commands import Services
from engine.game import TdplayError
from engine.inputs import out_file

TILES = (2048, 4096, 8192, 16384, 32768)


def scores_summary(scores, maxexp, label: str, mean_ci: Callable[..., tuple[float, float]]) -> str:
    """The average score (95% CI), max and median score and the rates of reaching 2048 ... 32768."""
    sc = np.asarray(scores, np.float64)
    me = np.asarray(maxexp, np.int64)
    n = sc.size
    mean, ci = mean_ci(sc)
    rates = "  ".join(f"{t}: {100 * float(np.mean(me >= t.bit_length() - 1)):.1f}%" for t in TILES)
    return (f"{label}: {n} games\n  average score {mean:,.0f} ± {ci:,.0f} (95% CI)   max score {sc.max():,.0f}"
            f"   median {np.median(sc):,.0f}\n  reached {rates}")


_SCORER: dict[str, Any] = {}


def _scorer_init(model: str, ply: int, cache_bits: int, net: Any = None, limit: str | None = None,
                 downgrade: int = 0) -> None:
    """A scores worker process (or this one, given the loaded ``net``): load the model once and
    compile the search outside the timing."""
    from games.g2048.model import load_model
    from engine.search import Limits
    from games.g2048.search import NTupleExpectimax
    if net is None:
        net, _ = load_model(model)
    ex = NTupleExpectimax(net, Limits(depth=ply), cache_bits=cache_bits, limit=limit, downgrade=downgrade)
    ex.play(1 if ply <= 3 else 0, 12345)   # deeper: compile only (one game would take minutes)
    ex.reset()
    _SCORER["ex"] = ex


def _scorer_ready() -> int:
    time.sleep(0.2)  # long enough that every worker gets one, after its initializer has run
    return os.getpid()


def _score_chunk(k: int, chunk_seed: int) -> tuple[list, list, list, float]:
    t = time.process_time()
    s, m, e = _SCORER["ex"].play(k, chunk_seed)
    return s.tolist(), m.tolist(), e.tolist(), time.process_time() - t


def _in_order(pool, todo, window: int):
    """``(chunk, result)`` in chunk order, with at most ``window`` chunks submitted at a time (a long
    run neither queues every chunk up front nor waits for all of them when it is interrupted)."""
    from collections import deque
    todo = iter(todo)
    queue = deque((t, pool.submit(_score_chunk, *t[1:])) for t in itertools.islice(todo, window))
    while queue:
        t, fut = queue.popleft()
        result = fut.result()
        for nxt in itertools.islice(todo, 1):
            queue.append((nxt, pool.submit(_score_chunk, *nxt[1:])))
        yield t, result


def run_scores(model: str, games: int, ply: int, seed: int = 0, out: str | None = None, chunk: int = 0,
               cache_bits: int = 22, stdout=None, workers: int = 1, limit: str | None = None,
               downgrade: int = 0, *, services: Services) -> int:
    """``tdplay bench 2048 --scores MODEL --games N --ply P``: N games inside numba, in chunks of ``chunk``
    games seeded ``seed * 1_000_003 + chunk number``; with ``out`` each chunk is appended to a JSONL file
    and a rerun continues from it (the same seed, ply and chunk size give the same games). ``workers``
    processes play chunks side by side; the chunks are recorded in order, so the games, the file and
    the figures do not depend on the number of workers."""
    from games.g2048.model import load_model

    f = stdout or sys.stdout
    if games < 1:
        raise TdplayError("--games must be at least 1")
    from games.g2048.search import MAX_PLY, depth_limits
    if not 1 <= ply <= MAX_PLY:
        raise TdplayError(f"--ply must be 1..{MAX_PLY}, got {ply}")
    depth_limits(limit, ply)
    if workers < 1:
        raise TdplayError(f"--workers must be at least 1, got {workers}")
    if chunk < 0:
        raise TdplayError(f"--chunk must be at least 0 (0: the default), got {chunk}")
    if out:
        out_file(out)   # a folder, or a file in the way of its folder, before any work
    chunk = chunk or {1: 100, 2: 10, 3: 2}.get(ply, 1)
    net, meta = load_model(model)        # refuse a bad file before starting any worker
    header = {"type": "header", "model": os.path.abspath(model), "ply": ply, "seed": seed, "chunk": chunk}
    if limit or downgrade:               # files of plain fixed-depth runs keep their old header
        header.update(limit=limit or "", downgrade=downgrade)
    rows = services.resume_log(out, header, "scores file", "run", lambda row, i: row.get("chunk") == i)
    if rows:
        print(f"resuming {out}: {sum(len(r['scores']) for r in rows)} games already played", file=f)
    done = sum(len(r["scores"]) for r in rows)
    starts = range(done, games, chunk)   # the first game of each chunk still to play
    todo = ((c, min(chunk, games - first), (seed * 1_000_003 + c) % (2 ** 32))   # (chunk, games, seed)
            for c, first in enumerate(starts, start=len(rows)))
    pool = None
    if workers > 1 and len(starts) > 1:
        net = None                       # each worker loads its own copy
        pool = services.process_pool(workers, _scorer_init, (model, ply, cache_bits, None, limit, downgrade))
        [x.result() for x in [pool.submit(_scorer_ready) for _ in range(2 * workers)]]  # warm-ups done
    else:
        _scorer_init(model, ply, cache_bits, net, limit, downgrade)
    t_wall, cpu, moves = time.perf_counter(), 0.0, 0
    last = t_wall
    interrupted = False
    try:
        results = _in_order(pool, todo, 4 * workers) if pool else ((t, _score_chunk(*t[1:])) for t in todo)
        for (c, k, _), (s, m, e, dt) in results:   # in chunk order, whatever finished first
            row = {"chunk": c, "scores": s, "moves": m, "maxexp": e}
            rows.append(row)
            done += k
            moves += int(sum(m))
            cpu += dt
            if out:
                with open(out, "a") as fh:
                    fh.write(json.dumps(row) + "\n")
            if time.perf_counter() - last > 15 and done < games:
                last = time.perf_counter()
                sc = np.concatenate([r["scores"] for r in rows])
                print(f"  {done}/{games} games, mean {sc.mean():,.0f}, {last - t_wall:.0f} s", file=f, flush=True)
    except BaseException as e:           # interrupted or failed: the chunks in flight are not waited for
        interrupted = True
        if out and isinstance(e, KeyboardInterrupt):
            print(f"\ninterrupted: {done} games are in {out}; run the same command again to continue", file=f)
        raise
    finally:
        if pool:
            services.close_pool(pool, now=interrupted)
    dw = time.perf_counter() - t_wall
    sc = np.concatenate([r["scores"] for r in rows])[:games]
    me = np.concatenate([r["maxexp"] for r in rows])[:games]
    label = f"{os.path.basename(model)} ({meta.get('encoder', '?')}) at {ply}-ply" + (
        f", limit {limit}" if limit else "") + (f", downgrade from {downgrade}" if downgrade else "")
    print(scores_summary(sc, me, label, services.mean_ci), file=f)
    speed = (f"{moves / max(dw, 1e-9):,.0f} moves/s wall ({workers} worker{'s' * (workers > 1)}), "
             f"{moves / max(cpu, 1e-9):,.0f} per CPU second" if moves else "no new games played")
    print(f"  {speed}; {dw:.1f} s; seed {seed}" + (f"; games in {out}" if out else ""), file=f)
    return 0
