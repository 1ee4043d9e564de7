"""Compile (or load from the cache) the checkers kernels once, on tiny inputs: ``tdplay warmup``.

Each call below takes the path a command takes, with the same argument types, so that the
signatures compiled here are the ones ``play``, ``hint``, ``arena``, ``train``, ``perft`` and
``bench`` use.
"""
from __future__ import annotations

import numpy as np

from engine.game import play_random_game


def warmup(game) -> None:
    from games.checkers.agents import NetSearch
    from games.checkers.kernels import perft
    from games.checkers.learner import CheckersTDLearner
    from engine.search import Limits
    from games.checkers.search import CheckersAlphaBeta, Net

    states = play_random_game(game, np.random.default_rng(0))       # move generation, afterstates
    game.encoder().encode(states[:4])                                # checkers32_v1 encoding
    s = game.new_initial_state()
    for unique in (False, True):                                     # tdplay perft [--unique]
        perft(s.b, s.w, s.k, s.turn, 2, unique)
    net = Net.random((4,))
    net.evaluate(game.encoder().encode(states[:2]))
    from games.checkers import egdb
    tiny = egdb.tables_of(egdb.build(2, out=""))                     # the search with a database
    from games.checkers.patterns import PatternEval
    pattern = PatternEval.random(0.01, tuples=[[0, 1], [2, 3]])     # the pattern evaluation's kernels
    pattern.value(s)
    for evaluation in (None, net, pattern):                          # material, td and ntuple evaluations
        CheckersAlphaBeta(evaluation, Limits(depth=2), tt_bits=8, game=game).search(s)
        CheckersAlphaBeta(evaluation, Limits(depth=None, time=0.01), tt_bits=8, game=game).search(s)
        CheckersAlphaBeta(evaluation, Limits(depth=2), tt_bits=8, game=game, egdb=tiny).search(s)
    NetSearch(game, net, depth=2).analyse(s, top=1)                  # play's hint
    CheckersTDLearner(game, hidden=4, depth=1, tt_bits=8, max_plies=40).play_episodes(1, 0)
    CheckersTDLearner(game, depth=1, tt_bits=8, max_plies=40, eval="ntuple", init="zero").play_episodes(1, 0)
