"""Compile (or load from the cache) the Othello kernels once, on tiny inputs: ``tdplay warmup``."""
from __future__ import annotations

import numpy as np

from engine.game import play_random_game


def warmup(game) -> None:
    from engine.search import Limits
    from games.othello.kernels import perft, perft_divide
    from games.othello.search import OthelloAlphaBeta

    states = play_random_game(game, np.random.default_rng(0))       # move generation, afterstates
    game.encoder().encode(states[:4])                                # othello193_v1
    s = game.new_initial_state()
    own, opp = (np.uint64(x) for x in s.own_opp())
    for keep in (True, False):                                       # tdplay perft [--drop-finished]
        perft(own, opp, 2, keep)
        perft_divide(own, opp, 2, np.zeros(64, np.int64), np.zeros(64, np.int64), keep)
    search = OthelloAlphaBeta(limits=Limits(depth=2))                # heuristic agent and hint
    search.search(s)
    search.analyse(s)
    from games.othello.agents import net_evaluation                 # n-tuple learner and net search
    from games.othello.learner import BOARD, expand
    kids = np.zeros((BOARD.max_moves, 64), np.int8)
    expand(BOARD.starts()[0], kids, np.zeros(BOARD.max_moves), np.zeros(BOARD.max_moves, np.bool_))
    net = BOARD.network("snakes")
    OthelloAlphaBeta(net_evaluation(net), Limits(depth=2)).search(s)
    starts = BOARD.starts()
    net.value(starts[0])                                             # the network's Python API (ntuple agents)
    net.values(starts)
    net.indices(starts[0])
    net.update(starts[0], 0.0, 0.1)
    learner, _ = game.learner()(game)                                # tdplay train othello's self-play
    learner.play_episodes(1, 0)
