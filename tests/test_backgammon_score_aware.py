"""Score-aware checker play in backgammon matches: the fast search valued by a match score's weights
(``match.equity_weights``: player 0's match-winning chance after the game, normalised) instead of
money equity, checked against a slow Python reference at 1 and 2 plies, with exact values for
plays that end the game, and the match agent following the score of the state it plays."""
from __future__ import annotations

import numpy as np
import pytest

from engine.registry import load_agent, load_game
from engine.search import Limits
from games.backgammon.game import ROLLS, Backgammon, State
from games.backgammon.match import KAZAROSS_XG2, emg_to_mwc, equity_weights, match_score_after
from games.backgammon.search import MONEY_WEIGHTS, BackgammonSearch, one_ply_heads, weights_of

from backgammon_helpers import pos, pubeval_game_states

MODEL = "models/backgammon/model.pt"
G = Backgammon()


def _net_of(search: BackgammonSearch) -> tuple:
    return search.W1, search.b1, search.W2, search.b2


@pytest.fixture(scope="module")
def net():
    return weights_of(_net_of(load_agent(G, f"td:model={MODEL},ply=1").search))


def _value(w, heads) -> float:
    return float(w[0] + np.dot(w[1:], heads))


def _after_heads(net, boards: np.ndarray, mover: int) -> np.ndarray:
    """Player-0 heads of afterstates, exact where the mover has borne off its last checker."""
    heads = one_ply_heads(net, boards, np.full(len(boards), mover, np.int64))
    for k, b in enumerate(boards):
        if int(b[mover].sum()) == 0:
            pts = abs(G.outcome(State(b.tobytes(), 1 - mover, None)).returns[0])
            won = [1.0, float(pts >= 2), float(pts >= 3)]
            heads[k] = won + [0.0, 0.0] if mover == 0 else [0.0, 0.0, 0.0, won[1], won[2]]
    return heads


def _boards(moves) -> np.ndarray:
    return np.frombuffer(b"".join(m.board for m in moves), np.int8).reshape(len(moves), 2, 25)


def test_weights_are_the_match_winning_chances_of_the_outcomes():
    # at 5-away 3-away with the cube at 2: each exact outcome's value is its MWC, normalised
    w = equity_weights(5, 3, cube=2)
    outcomes = {(1, 0, 0, 0, 0): 2, (1, 1, 0, 0, 0): 4, (1, 1, 1, 0, 0): 6,
                (0, 0, 0, 0, 0): -2, (0, 0, 0, 1, 0): -4, (0, 0, 0, 1, 1): -6}
    for heads, points in outcomes.items():
        mwc = match_score_after(5, 3, points).mwc(KAZAROSS_XG2)
        assert emg_to_mwc(_value(w, heads), 5, 3, cube=2) == pytest.approx(mwc, abs=1e-12)
    assert _value(w, (1, 0, 0, 0, 0)) == pytest.approx(1.0) and _value(w, (0, 0, 0, 0, 0)) == pytest.approx(-1.0)
    # double match point: only winning counts; the trailer at 2-away in the Crawford game gains a
    # whole match from a gammon and risks nothing more by losing one
    assert equity_weights(1, 1) == pytest.approx((-1.0, 2.0, 0.0, 0.0, 0.0, 0.0))
    assert equity_weights(2, 1, crawford=True) == pytest.approx((-1.0, 2.0, 2.0, 0.0, 0.0, 0.0))
    # a long match at 0-0 is close to money play
    assert np.allclose(equity_weights(25, 25), MONEY_WEIGHTS, atol=0.2)


@pytest.mark.parametrize("score", [(1, 1, 1, False), (2, 1, 1, True), (5, 3, 2, False), (4, 6, 1, False)])
def test_one_ply_values_follow_the_weights(net, score):
    a, b, cube, crawford = score
    w = np.array(equity_weights(a, b, cube, crawford))
    search = BackgammonSearch(net, Limits(depth=1))
    search.set_equity_weights(w)
    rng = np.random.default_rng(3)
    for s in pubeval_game_states(rng, 2)[::7]:
        moves = G.legal_moves(s)
        got = search.evaluate_moves(s, moves, 1)
        sign = 1.0 if s.turn == 0 else -1.0
        want = [sign * _value(w, h) for h in _after_heads(net, _boards(moves), s.turn)]
        assert np.allclose(got, want, atol=1e-9)
        assert search.search(s).move == moves[int(np.argmax(want))]


def test_a_play_that_ends_the_game_is_worth_its_outcome_exactly(net):
    # player 0 bears off its last checker while player 1 has not borne off: a gammon
    s = pos({1: 1}, {24: 15}, dice=(6, 5))
    w = equity_weights(3, 5, cube=1)
    search = BackgammonSearch(net, Limits(depth=2))
    search.set_equity_weights(w)
    res = search.search(s)
    assert res.value == pytest.approx(_value(w, (1, 1, 0, 0, 0)))


def test_two_ply_values_equal_a_slow_reference(net):
    w = np.array(equity_weights(2, 4, cube=1))
    search = BackgammonSearch(net, Limits(depth=2))
    search.set_equity_weights(w)
    rng = np.random.default_rng(11)
    s = pubeval_game_states(rng, 1)[20]
    moves = G.legal_moves(s)[:4]
    got = search.evaluate_moves(s, moves, 2)
    for m, v in zip(moves, got):
        after = State(m.board, 1 - s.turn, None)
        tot = 0.0
        for dice, p in ROLLS:
            reply = State(m.board, 1 - s.turn, dice)
            rs = G.legal_moves(reply)
            vals = [_value(w, h) for h in _after_heads(net, _boards(rs), reply.turn)]
            tot += p * (max(vals) if reply.turn == 0 else min(vals))
        assert after.turn == 1 - s.turn
        assert v == pytest.approx(tot if s.turn == 0 else -tot, abs=1e-9)


def test_money_weights_restore_money_equity(net):
    search = BackgammonSearch(net, Limits(depth=1))
    s = pubeval_game_states(np.random.default_rng(5), 1)[10]
    moves = G.legal_moves(s)
    money = search.evaluate_moves(s, moves, 1)
    search.set_equity_weights(equity_weights(1, 1))
    assert not np.allclose(search.evaluate_moves(s, moves, 1), money)
    search.set_equity_weights(None)
    assert np.array_equal(search.evaluate_moves(s, moves, 1), money)
    with pytest.raises(Exception, match="6 finite numbers"):
        search.set_equity_weights([1.0, 2.0])


def test_match_agent_plays_by_the_score_and_money_agent_by_money():
    from games.backgammon.cubeful import CubeState
    game = load_game("backgammon", match=5)
    agent = load_agent(game, f"td:model={MODEL},ply=1")
    assert agent.score_aware
    agent.reset(game, 0, np.random.default_rng(0))
    rng = np.random.default_rng(2)
    s0 = pubeval_game_states(rng, 1)[30]
    # 4-away 1-away post-Crawford at DMP-like scores: the weights of the state's score are used
    for score, crawford in (((4, 4), False), ((1, 4), True), ((0, 0), False)):
        st = CubeState(s0, score=score, crawford=crawford)
        move = agent.act(st)
        w = equity_weights(5 - score[0], 5 - score[1], 1, crawford)
        assert np.allclose(agent.inner.search.ws.eq, w)
        want = BackgammonSearch(_net_of(agent.inner.search), Limits(depth=1))
        want.set_equity_weights(w)
        assert move == want.search(s0).move
    money = load_agent(load_game("backgammon", cube="money"), f"td:model={MODEL},ply=1")
    assert not money.score_aware
    money.reset(None, 0, np.random.default_rng(0))
    money.act(CubeState(s0))
    assert np.array_equal(money.inner.search.ws.eq, MONEY_WEIGHTS)


def test_some_play_differs_between_money_and_double_match_point(net):
    """Where gammons count differently the chosen play changes: at double match point a gammon is worth
    no more than a single win, so among many positions some play differs from the money play."""
    money = BackgammonSearch(net, Limits(depth=1))
    dmp = BackgammonSearch(net, Limits(depth=1))
    dmp.set_equity_weights(equity_weights(1, 1))
    states = pubeval_game_states(np.random.default_rng(8), 6)
    differ = sum(money.search(s).move != dmp.search(s).move for s in states if len(G.legal_moves(s)) > 1)
    assert differ >= 10


def test_score_aware_false_keeps_money_play_in_a_match():
    from games.backgammon.cubeful import CubeState
    game = load_game("backgammon", match=5)
    agent = load_agent(game, f"td:model={MODEL},ply=1,score_aware=false")
    assert not agent.score_aware
    agent.reset(game, 0, np.random.default_rng(0))
    s0 = pubeval_game_states(np.random.default_rng(2), 1)[30]
    agent.act(CubeState(s0, score=(4, 4)))
    assert np.array_equal(agent.inner.search.ws.eq, MONEY_WEIGHTS)
    from engine.game import TdplayError
    with pytest.raises(TdplayError, match="score_aware"):
        load_agent(game, f"td:model={MODEL},ply=1,score_aware=maybe")
