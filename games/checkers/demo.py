"""``tdplay demo``'s checkers part: the shipped net against the heuristic, both alpha-beta at depth 4,
from ACF three-move ballots with both colours, played in the arena the command line hands in."""
from __future__ import annotations

import os
import time

from engine.commands import Services
from engine.game import TdplayError


def demo(games: int | None, seed: int, services: Services) -> None:
    """``games`` (default 20) games: half as many ballots, each with both colours."""
    from games.checkers import Checkers
    g = Checkers()
    n_open = max(1, (games or 20) // 2)
    model = g.default_model
    if os.path.isfile(model):
        a, b = f"alphabeta:depth=4,eval=td:model={model}", "alphabeta:depth=4"
    else:
        print(f"checkers: {model} is missing (train one with 'tdplay train checkers'); "
              "showing the heuristic at depth 4 vs depth 2 instead")
        a, b = "alphabeta:depth=4", "alphabeta:depth=2"
    t0 = time.perf_counter()
    try:
        summary = services.tournament(g, agents=[a, b], games=2 * n_open, seed=seed,
                                      openings=g.default_openings()[:n_open], bootstrap=0).run()
    except TdplayError as e:
        print(f"checkers demo: {e}")
        return
    print(f"{n_open} ACF three-move ballots x 2 colours")
    print("\n".join(summary.lines()) + f"  [{time.perf_counter() - t0:.0f} s]", flush=True)
