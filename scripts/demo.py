"""``tdplay demo`` / ``make demo``: the TD(λ) core on the random walk, then every game's own part
(``Game.demo``: short arenas of its shipped agents, training where it has any), one after another."""
from __future__ import annotations

import time
from typing import Any

from engine.game import TdplayError


def run_demo(games: int | None, seed: int, services: Any) -> int:
    """The random walk, then the demo of every registered game that has one, each handed the arena
    and trainer in ``services`` (engine.commands.Services)."""
    if games is not None and games < 1:   # each game's demo reads None as "its own default"
        raise TdplayError(f"--games must be at least 1, got {games}")
    from engine.registry import game_names, load_game
    from training.random_walk import run
    t0 = time.perf_counter()
    print("== TD(λ) core: 19-state random walk (Sutton & Barto Fig. 12.6), best α per λ")
    print(run(runs=100, episodes=10, seed=seed).table())
    ran = []
    for name in game_names():
        print(f"\n== {name}", flush=True)
        if load_game(name).demo(games, seed, services):
            ran.append(name)
        else:
            print("  (no demo)")
    print(f"\ndemo finished in {time.perf_counter() - t0:.0f} s; games shown: {', '.join(ran) or 'none yet'}")
    return 0
