"""The search layer against exact values on tiny games."""
from functools import lru_cache

import numpy as np
import pytest

from engine.game import CHANCE, TERMINAL
from engine.search import AlphaBeta, Expectimax, Greedy, Limits, for_player
from toygames import ChanceNim, TicTacToe


def zero_eval(states):
    return np.zeros(len(states))


def minimax_value(game, s):
    """Plain exhaustive minimax/expectimax, player-0 view (the obviously-correct reference)."""
    @lru_cache(maxsize=None)
    def v(s):
        p = game.current_player(s)
        if p == TERMINAL:
            return game.outcome(s).returns[0]
        if p == CHANCE:
            return sum(q * v(game.apply_chance(s, c)) for c, q in game.chance_outcomes(s))
        vals = [v(game.afterstate(s, m)) for m in game.legal_moves(s)]
        return max(vals) if p == 0 else min(vals)
    return v(s)


def test_alphabeta_full_depth_solves_tictactoe():
    g = TicTacToe()
    s = g.new_initial_state()
    r = AlphaBeta(g, zero_eval, Limits(depth=9)).search(s)
    assert r.value == pytest.approx(0.0)  # tic-tac-toe is a draw
    assert r.depth == 9
    # a position where X (to move) wins at once by completing the top row
    s = g.from_text("XX.OO.... X")
    r = AlphaBeta(g, zero_eval, Limits(depth=3)).search(s)
    assert r.move == 2 and r.value == pytest.approx(1.0)
    # O to move must block square 3
    s = g.from_text("XX..O.... O")
    r = AlphaBeta(g, zero_eval, Limits(depth=9)).search(s)
    assert r.move == 2
    assert r.value == pytest.approx(for_player(g, 1, minimax_value(g, s)))  # O's view of the exact value


@pytest.mark.parametrize("text", ["X........ O", "XO..X.... O", "X.O.O.X.. X", "XOX.O.... X"])
def test_alphabeta_matches_minimax_on_positions(text):
    g = TicTacToe()
    s = g.from_text(text)
    exact = minimax_value(g, s)
    r = AlphaBeta(g, zero_eval, Limits(depth=9)).search(s)
    assert r.value == pytest.approx(for_player(g, g.current_player(s), exact))
    # the chosen move achieves the value
    assert minimax_value(g, g.afterstate(s, r.move)) == pytest.approx(exact)


def test_alphabeta_respects_node_limit_and_returns_a_legal_move():
    g = TicTacToe()
    s = g.new_initial_state()
    r = AlphaBeta(g, zero_eval, Limits(depth=9, nodes=200)).search(s)
    assert r.move in g.legal_moves(s)
    assert r.depth < 9


@pytest.mark.parametrize("tokens", [1, 2, 3, 4, 5, 6, 7])
def test_expectimax_matches_exact_value_on_chance_nim(tokens):
    g = ChanceNim(start=tokens)
    s = g.new_initial_state()
    exact = minimax_value(g, s)
    # a depth large enough that every line reaches the end, no filtering
    r = Expectimax(g, zero_eval, Limits(depth=12), filter_keep=10).search(s)
    # leaves past the horizon are valued 0, so compare only when the horizon is not reached:
    # the value must lie within the probability mass that can survive 12 plies
    assert abs(r.value - for_player(g, 0, exact)) < 0.05
    best_exact = max(g.legal_moves(s), key=lambda m: minimax_value(g, g.afterstate(s, m)))
    if len(g.legal_moves(s)) > 1:
        vals = [minimax_value(g, g.afterstate(s, m)) for m in g.legal_moves(s)]
        if abs(vals[0] - vals[1]) > 0.1:
            assert r.move == best_exact


def test_greedy_uses_one_batch_and_ranks_all_moves():
    g = TicTacToe()
    s = g.new_initial_state()
    calls = []

    def ev(states):
        calls.append(len(states))
        return np.array([1.0 if st[0][4] == 1 else 0.0 for st in states])  # X likes the centre

    r = Greedy(g, ev).search(s)
    assert calls == [9]
    assert r.move == 4 and len(r.scores) == 9
    # O's view is negated in exactly one place
    s2 = g.afterstate(s, 0)
    r2 = Greedy(g, lambda st: np.array([1.0 if x[0][4] == 2 else 0.0 for x in st]) * -1).search(s2)
    assert r2.move == 4 and r2.value == pytest.approx(1.0)


def test_expectimax_filter_keeps_at_most_k_and_caches():
    g = ChanceNim(start=9)
    s = g.new_initial_state()
    ex = Expectimax(g, zero_eval, Limits(depth=3), filter_keep=1)
    r1 = ex.search(s)
    n1 = ex.nodes
    assert r1.move in g.legal_moves(s)
    ex2 = Expectimax(g, zero_eval, Limits(depth=3), filter_keep=2)
    ex2.search(s)
    assert ex2.nodes > n1  # wider filter searches more
    assert len(ex.cache) > 0
    ex.reset()
    assert len(ex.cache) == 0


def test_expectimax_time_limit_returns_a_move():
    g = ChanceNim(start=30)
    s = g.new_initial_state()
    r = Expectimax(g, zero_eval, Limits(depth=50, time=0.05)).search(s)
    assert r.move in g.legal_moves(s)


def test_limits_depth_defaults_to_one_only_without_other_limits():
    """A depth not given is 1 alone, unlimited beside a node or time limit; a given depth is kept."""
    assert Limits().depth == 1
    assert Limits(nodes=500).depth is None and Limits(time=0.1).depth is None
    assert Limits(depth=3, time=0.1).depth == 3 and Limits(depth=None).depth is None
    # a node limit alone deepens past one ply: tic-tac-toe's 9-ply tree fits in 10**6 nodes
    g = TicTacToe()
    r = AlphaBeta(g, zero_eval, Limits(nodes=10**6)).search(g.from_text("XX..O.... O"))
    assert r.depth > 1 and r.move == 2
