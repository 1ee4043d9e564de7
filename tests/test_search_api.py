"""Every game's fast search has the shape of engine.search.Search: built from its net and a Limits,
``search(state)`` returns the one engine SearchResult, ``reset()`` starts afresh."""
from __future__ import annotations

import numpy as np
import pytest

from engine.game import TdplayError
from engine.registry import load_game
from engine.search import Limits, SearchResult


def _decision_state(game, seed: int = 0, skip: int = 6):
    from engine.game import CHANCE
    rng = np.random.default_rng(seed)
    s = game.new_initial_state()
    seen = 0
    while True:
        if game.current_player(s) == CHANCE:
            s = game.sample_chance(s, rng)
            continue
        if seen == skip:
            return s
        moves = game.legal_moves(s)
        s = game.afterstate(s, moves[int(rng.integers(len(moves)))])
        seen += 1


def _check(search, state, legal):
    r = search.search(state)
    assert isinstance(r, SearchResult) and r.move in legal and r.nodes >= 0
    assert r.scores and r.scores[0][0] == r.move and r.pv[0] == r.move and isinstance(r.info, dict)
    search.reset()
    again = search.search(state)
    assert (again.move, again.value) == (r.move, r.value)      # deterministic, before and after reset
    return r


def test_backgammon_search_shape():
    from games.backgammon.learner import BackgammonTDLearner
    from games.backgammon.search import BackgammonSearch
    g = load_game("backgammon")
    L = BackgammonTDLearner(hidden=5, init_seed=1)
    s = _decision_state(g)
    for ply in (1, 2):
        r = _check(BackgammonSearch((L.W1, L.b1, L.W2, L.b2), Limits(depth=ply), game=g), s, g.legal_moves(s))
        assert r.depth == ply and len(r.info["shallow"]) == len(g.legal_moves(s))
    with pytest.raises(TdplayError, match="depth"):
        BackgammonSearch((L.W1, L.b1, L.W2, L.b2), Limits(depth=2, time=1.0))


def test_checkers_search_shape():
    from games.checkers.search import CheckersAlphaBeta
    g = load_game("checkers")
    s = _decision_state(g)
    r = _check(CheckersAlphaBeta(None, Limits(depth=3), tt_bits=10, game=g), s, g.legal_moves(s))
    assert r.depth == 3 and r.info["seconds"] >= 0


def test_2048_search_shape():
    from games.g2048.learner import NTupleLearner
    from games.g2048.search import NTupleExpectimax
    g = load_game("2048")
    L = NTupleLearner("0123 4567")
    L.play_episodes(20, seed=1)
    s = _decision_state(g)
    ex = NTupleExpectimax(L.net, Limits(depth=2), cache_bits=10)
    r = _check(ex, s, g.legal_moves(s))
    assert r.depth == 2 and r.move == ex.best_move(s.board)
    assert [v for _, v in r.scores] == sorted((v for v in ex.scores(s.board) if v != -np.inf), reverse=True)
    timed = NTupleExpectimax(L.net, Limits(depth=3, time=5.0), cache_bits=10).search(s)
    assert timed.move in g.legal_moves(s) and 1 <= timed.depth <= 3
    with pytest.raises(TdplayError, match="nodes"):
        NTupleExpectimax(L.net, Limits(depth=2, nodes=100))
