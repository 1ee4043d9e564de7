"""The numba 1/2/3-ply backgammon search against the generic engine search on the same weights."""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).parent))
from backgammon_helpers import G, pos, random_game_states  # noqa: E402

pytest.importorskip("torch")

from engine.search import Expectimax, Greedy, Limits  # noqa: E402
from engine.value import NumbaMLP, load_model, make_evaluator  # noqa: E402
from games.backgammon.search import BackgammonSearch, make_search, weights_of  # noqa: E402


@pytest.fixture(scope="module", params=["tesauro198_v1", "tesauro200_v2", "tesauro211_v3"])
def model(tmp_path_factory, request):
    """A small trained net on each encoder (the search makes v2's and v3's heads consistent and
    computes v3's features incrementally)."""
    from games.backgammon.learner import BackgammonTDLearner

    L = BackgammonTDLearner(hidden=10, init_seed=2, encoder=request.param)
    L.play_episodes(200, seed=5)
    path = tmp_path_factory.mktemp("bg") / "h10.pt"
    L.save_model(str(path))
    return str(path)


@pytest.fixture(scope="module")
def net_eval(model):
    net, info = load_model(model, game="backgammon")
    return net, make_evaluator(G.encoder(info["encoder"]), NumbaMLP.from_torch(net))


def _positions(n, seed=11):
    states = random_game_states(np.random.default_rng(seed), 3)
    picked = states[7::9][:n - 2]
    # plus a race with bear-offs (terminal afterstates) and a position with a checker on the bar
    picked.append(pos({1: 2, 2: 1, 4: 1}, {20: 3, 23: 2}, dice=(4, 2)))
    picked.append(pos({25: 1, 13: 5, 8: 3, 6: 5, 24: 1}, {1: 2, 2: 2, 3: 2, 5: 3, 12: 5, 17: 1}, dice=(5, 3), turn=1))
    return picked


def _same(r_gen, r_fast, tol=1e-6):
    assert r_fast.move == r_gen.move
    assert r_fast.value == pytest.approx(r_gen.value, abs=tol)
    assert [m for m, _ in r_fast.scores] == [m for m, _ in r_gen.scores]
    np.testing.assert_allclose([v for _, v in r_fast.scores], [v for _, v in r_gen.scores], atol=tol)


def test_one_ply_equals_greedy(net_eval):
    net, ev = net_eval
    fast = BackgammonSearch(net, Limits(depth=1))
    for s in _positions(10):
        _same(Greedy(G, ev).search(s), fast.search(s))


@pytest.mark.parametrize("keep,margin", [(8, 0.16), (4, None)])
def test_two_ply_equals_generic_expectimax(net_eval, keep, margin):
    net, ev = net_eval
    fast = BackgammonSearch(net, Limits(depth=2), keep=keep, margin=margin)
    for s in _positions(10):
        gen = Expectimax(G, ev, Limits(depth=2), filter_keep=keep, filter_margin=margin)
        _same(gen.search(s), fast.search(s))


def test_three_ply_equals_generic_expectimax(net_eval):
    net, ev = net_eval
    fast = BackgammonSearch(net, Limits(depth=3), keep=2, margin=0.16, deep_keep=2, deep_margin=0.16)
    for s in _positions(4, seed=3)[:2] + _positions(4)[-2:]:
        gen = Expectimax(G, ev, Limits(depth=3), filter_keep=2, filter_margin=0.16)
        _same(gen.search(s), fast.search(s))


def test_evaluate_moves_and_shallow(net_eval):
    net, _ = net_eval
    fast = BackgammonSearch(net, Limits(depth=2), keep=3, margin=None)
    s = _positions(4)[1]
    r = fast.search(s)
    moves = [m for m, _ in r.scores]
    np.testing.assert_allclose(fast.evaluate_moves(s, moves), [v for _, v in r.scores], atol=1e-12)
    assert len(r.info["shallow"]) == len(G.legal_moves(s)) and r.nodes > 0


def test_hook_and_agent(model, net_eval):
    net, _ = net_eval
    assert make_search(net, 2, time_s=1.0) is None
    assert make_search(object(), 2) is None
    assert isinstance(G.make_search(net, 3), BackgammonSearch)
    W1, b1, W2, b2 = weights_of(net)
    assert weights_of(NumbaMLP.from_torch(net))[0].shape == W1.shape and W1.shape in ((10, 198), (10, 200), (10, 211))
    from engine.registry import load_agent
    agent = load_agent(G, f"td:model={model},ply=2")
    assert isinstance(agent.search, BackgammonSearch)  # the engine's td agent takes the game's fast search
    rng = np.random.default_rng(0)
    for s in random_game_states(rng, 1)[:15]:
        agent.reset(G, s.turn, rng)
        assert agent.act(s) in G.legal_moves(s)


@pytest.mark.parametrize("encoder", ["tesauro198_v1", "tesauro200_v2", "tesauro211_v3"])
def test_learner_agent_is_engine_greedy(encoder):
    from engine.agents import SearchAgent
    from games.backgammon.learner import BackgammonTDLearner

    L = BackgammonTDLearner(hidden=5, init_seed=1, encoder=encoder)
    a = L.make_agent()
    assert isinstance(a, SearchAgent) and isinstance(a.search, Greedy)
    fast = BackgammonSearch((L.W1, L.b1, L.W2, L.b2), Limits(depth=1))
    for s in _positions(6):
        assert a.analyse(s).move == fast.search(s).move
