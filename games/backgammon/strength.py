"""Backgammon strength in the arena (``tdplay bench backgammon --strength MODEL``): points per game with
its 95% CI and the win / gammon / backgammon rates. The arena comes from the command line
(``engine.commands.Services``): games do not import eval."""
from __future__ import annotations

import sys
import time

import numpy as np

from engine.commands import Services
from engine.game import TdplayError


def strength_summary(pair, records, label: str, vs: str) -> str:
    """ppg with its 95% CI (the arena's: pairs of games sharing their dice are the independent units)
    and win / gammon / backgammon rates from ``label``'s side; ``pair`` is the arena's PairStats of
    agent 0 (``label``) against agent 1 and ``records`` its game records."""
    pts = np.asarray([float(r["returns"][r["agents"].index(0)]) for r in records])
    n = len(pts)
    win = float(np.mean(pts > 0)) if n else 0.0
    rate = lambda cond: 100.0 * float(np.mean(cond)) if n else 0.0  # noqa: E731
    text = (f"{label} vs {vs}: {n} games (paired dice, seats swapped)\n"
            f"  points per game {pair.points:+.3f} ± {pair.points_ci:.3f} (95% CI)\n"
            f"  wins {100 * win:.1f}%: single {rate(pts == 1):.1f}%, gammon {rate(pts == 2):.1f}%, "
            f"backgammon {rate(pts == 3):.1f}%\n"
            f"  losses {100 * (1 - win):.1f}%: single {rate(pts == -1):.1f}%, gammon {rate(pts == -2):.1f}%, "
            f"backgammon {rate(pts == -3):.1f}%")
    if pair.forfeits:
        text += f"\n  forfeits: {pair.forfeits}"
    return text



def strength_match(services: Services, spec: str, vs: str, games: int, seed: int, out: str | None = None,
                   workers: int = 1, progress=None) -> str:
    """Play (or resume from the folder ``out``) ``games`` backgammon games of ``spec`` against ``vs``
    in the arena; returns the strength summary."""
    t = services.tournament("backgammon", progress=progress, agents=[spec], games=games, vs=vs, seed=seed,
                            workers=workers, out=out, record_moves=False, bootstrap=0)
    pair = t.run().pairs[0]
    return strength_summary(pair, t.records, spec, vs)


def run_strength(model: str, games: int, ply: int, vs: str, seed: int = 0, out: str | None = None,
                 stdout=None, workers: int = 1, *, services: Services) -> int:
    """``tdplay bench backgammon --strength MODEL --games N --ply P --vs SPEC``."""
    out_f = stdout or sys.stdout
    if games < 2:
        raise TdplayError("--games must be at least 2 (pairs of games share their dice)")
    t0 = time.perf_counter()
    text = strength_match(services, f"td:model={model},ply={ply}", vs, games, seed, out, workers,
                          progress=lambda line: print(f"  {line}", file=out_f, flush=True))
    dt = time.perf_counter() - t0
    print(text, file=out_f)
    print(f"  {dt:.0f} s ({dt / max(1, games):.2f} s/game), seed {seed}", file=out_f)
    return 0


def demo(games: int | None, seed: int, services: Services) -> None:
    """The shipped net at 1-ply vs pubeval (200 games by default), then a few games at 2-ply."""
    import os
    from games.backgammon.bench import DEFAULT_MODEL
    n = games or 200
    if not os.path.isfile(DEFAULT_MODEL):
        print(f"backgammon: {DEFAULT_MODEL} is missing; train one with "
              f"'tdplay train backgammon --out runs/backgammon' and copy runs/backgammon/model.pt there")
        return
    try:
        for ply, k in ((1, n), (2, max(2, min(20, n // 10)))):
            t = time.perf_counter()
            text = strength_match(services, f"td:model={DEFAULT_MODEL},ply={ply}", "pubeval", k - k % 2, seed)
            print(f"{text}\n  [{time.perf_counter() - t:.0f} s]", flush=True)
    except TdplayError as e:
        print(f"backgammon demo: {e}")
