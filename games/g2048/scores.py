"""A 2048 model's score distribution (``tdplay bench 2048 --scores MODEL``): a one-player tournament of the
``ntuple`` agent whose jobs are batches of whole games played inside numba
(``games.g2048.search.NTupleExpectimax``), on worker processes side by side, each batch appended to the
resumable results file as it ends. The tournament comes from the command line
(``engine.commands.Services``): games do not import eval."""
from __future__ import annotations

import json
import os
import sys
import time
from typing import Any, Callable

import numpy as np

from engine.commands import Services
from engine.files import atomic_write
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


def scores_spec(model: str, ply: int, cache_bits: int = 0, limit: str | None = None, downgrade: int = 0) -> str:
    """The ``ntuple`` agent spec a score run plays (the model by its absolute path, so that the results
    file names what it measured wherever the command is run from)."""
    spec = f"ntuple:model={os.path.abspath(model)},ply={ply}" + (f",cache_bits={cache_bits}" if cache_bits else "")
    return spec + (f",limit={limit}" if limit else "") + (f",downgrade={downgrade}" if downgrade else "")


def _spec_of_file(out: str, spec: str) -> str:
    """The spec a results file already plays when it differs from ``spec`` only by a ``cache_bits=`` (the
    cache's size changes the speed, never a game: files written when it was fixed at 2^22 continue)."""
    try:
        with open(out) as fh:
            header = json.loads(fh.readline())
        recorded = header.get("agents", [])
    except (OSError, ValueError, AttributeError):
        return spec
    if isinstance(recorded, list) and len(recorded) == 1 and isinstance(recorded[0], str):
        import re
        if re.sub(r",cache_bits=\d+", "", recorded[0]) == spec:
            return recorded[0]
    return spec


def _migrate_old_file(out: str, header: dict[str, Any], spec: str, games_per_chunk: int,
                      model: str, ply: int, seed: int, limit: str | None, downgrade: int,
                      batch_seed: Callable[[int], int]) -> None:
    """A scores file written before score runs were tournaments (a header with ``chunk``, rows of
    ``scores`` / ``moves`` / ``maxexp``) is rewritten in place as the tournament's results file of the same
    games; one of another run is refused in one line."""
    with open(out) as fh:
        lines = [ln for ln in fh.read().splitlines() if ln.strip()]
    try:
        old = json.loads(lines[0]) if lines else None
    except json.JSONDecodeError:
        old = None
    if not isinstance(old, dict) or old.get("type") != "header":
        raise TdplayError(f"{out} is not a scores file (its first line is no header); use another --out")
    if "chunk" not in old or "version" in old:
        return                                     # a results file: the tournament judges it
    want = {"model": os.path.abspath(model), "ply": ply, "seed": seed, "chunk": games_per_chunk,
            "limit": limit or "", "downgrade": downgrade}
    have = {k: old.get(k, "" if k == "limit" else 0 if k == "downgrade" else None) for k in want}
    if have != want:
        diff = ", ".join(k for k in want if have[k] != want[k])
        raise TdplayError(f"{out} holds another scores run (its {diff} differ); use another --out")
    rows = []
    for ln in lines[1:]:
        try:
            rows.append(json.loads(ln))
        except json.JSONDecodeError:
            break                                  # a torn last line: that chunk is played again
    with atomic_write(out, "w") as fh:
        fh.write(json.dumps(header) + "\n")
        played = 0
        for c, row in enumerate(rows):
            sc = row["scores"]
            if row.get("chunk") != c or played != c * games_per_chunk:
                break                              # after a short chunk the old chunks are off the batch grid:
            played += len(sc)                      # those games are played again
            rec = {"type": "batch", "id": c, "pair": 0, "index": c * games_per_chunk, "games": len(sc),
                   "agents": [0], "seats": [spec], "seed": seed, "batch_seed": batch_seed(c),
                   "returns": [float(x) for x in sc], "lengths": row["moves"],
                   "summaries": {"score": [float(x) for x in sc], "max_tile": [float(1 << e) for e in row["maxexp"]]},
                   "seconds": 0.0, "cpu": 0.0}
            fh.write(json.dumps(rec, separators=(",", ":")) + "\n")


def run_scores(model: str, games: int, ply: int, seed: int = 0, out: str | None = None, chunk: int = 0,
               cache_bits: int = 0, stdout=None, workers: int = 1, limit: str | None = None,
               downgrade: int = 0, *, services: Services) -> int:
    """``tdplay bench 2048 --scores MODEL --games N --ply P``: a one-player tournament of the ``ntuple``
    agent, N games in batch jobs of ``chunk`` games played inside numba, batch b seeded
    ``seed * 1_000_003 + b``; with ``out`` (the results file) each batch is appended as it ends and a
    rerun continues from it. ``workers`` processes play batches side by side; the games, the file and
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
    spec = scores_spec(model, ply, cache_bits, limit, downgrade)
    if out and os.path.exists(out) and os.path.getsize(out):
        spec = _spec_of_file(out, spec)
    from games.g2048.agents import NTupleAgent
    # one worker: this process plays, with the net already read (a large model is not read twice)
    players = {spec: NTupleAgent(net, ply=ply, cache_bits=cache_bits, limit=limit, downgrade=downgrade)} \
        if workers == 1 else None
    tournament = services.tournament("2048", agents=[spec], games=games, seed=seed, workers=workers, results_file=out,
                                     batch=chunk, record_moves=False, players=players,
                                     progress=lambda line: print(f"  {line}", file=f, flush=True))
    if out and os.path.exists(out) and os.path.getsize(out):
        _migrate_old_file(out, tournament.header(), spec, chunk, model, ply, seed, limit, downgrade,
                          tournament.batch_seed)    # one agent: batch c is job c
    before = {r["id"] for r in tournament.recorded()}
    if before:
        print(f"resuming {out}: {sum(r.get('games', 1) for r in tournament.recorded())} games already played",
              file=f)
    t_wall = time.perf_counter()
    try:
        tournament.run()
    except KeyboardInterrupt:
        if out:
            done = sum(r.get("games", 1) for r in tournament.recorded())
            print(f"\ninterrupted: {done} games are in {out}; run the same command again to continue", file=f)
        raise
    dw = time.perf_counter() - t_wall
    recs = tournament.records
    sc = np.array([r["returns"][0] for r in recs])
    me = np.array([int(r["summary"]["max_tile"]).bit_length() - 1 for r in recs])
    new = [r for r in tournament.job_records if r["id"] not in before]
    moves, cpu = sum(sum(r["lengths"]) for r in new), sum(r["cpu"] for r in new)
    label = f"{os.path.basename(model)} ({meta.get('encoder', '?')}) at {ply}-ply" + (
        f", limit {limit}" if limit else "") + (f", downgrade from {downgrade}" if downgrade else "")
    print(scores_summary(sc, me, label, services.mean_ci), file=f)
    speed = (f"{moves:,} moves, {moves / max(dw, 1e-9):,.0f} moves/s wall ({workers} worker{'s' * (workers > 1)}), "
             f"{moves / max(cpu, 1e-9):,.0f} per CPU second" if moves else "no new games played")
    print(f"  {speed}; {dw:.1f} s; seed {seed}" + (f"; games in {out}" if out else ""), file=f)
    return 0
