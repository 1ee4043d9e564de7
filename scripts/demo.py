"""``tdplay demo`` / ``make demo``: the shipped agents in short arenas, one table per game."""
from __future__ import annotations

import importlib
import time

from engine.game import TdplayError


def run_demo(games: int | None, seed: int, command_modules: dict[str, str]) -> int:
    """The random walk, then the ``demo`` of every game whose command module (game -> module path,
    given by the command line that dispatches to them) has one."""
    if games is not None and games < 1:   # each game's demo reads 0 as "its own default"
        raise TdplayError(f"--games must be at least 1, got {games}")
    from training.random_walk import run
    t0 = time.perf_counter()
    print("== TD(λ) core: 19-state random walk (Sutton & Barto Fig. 12.6), best α per λ")
    print(run(runs=100, episodes=10, seed=seed).table())
    ran = []
    for game, module in command_modules.items():
        try:
            mod = importlib.import_module(module)
        except ModuleNotFoundError:
            continue
        demo = getattr(mod, "demo", None)
        if demo is None:
            continue
        print(f"\n== {game}")
        demo(games, seed)
        ran.append(game)
    print(f"\ndemo finished in {time.perf_counter() - t0:.0f} s; games shown: {', '.join(ran) or 'none yet'}")
    return 0
