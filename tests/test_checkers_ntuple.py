"""Checkers pattern (n-tuple) evaluation: numba cells and value == the square-by-square reference on
random games (both sides to move), the search's leaf value, the material start, one game's TD-Leaf
update == a slow reference update, the model file through ``eval=ntuple:model=``, determinism and
the trainer's checkpoint/resume (in tests/test_checkers_learner.py, for both evaluations)."""
from __future__ import annotations

import math

import numpy as np
import pytest

from engine.game import TdplayError, play_random_game
from engine.ntuple import NTupleNetwork, load_network
from engine.registry import load_agent
from engine.search import Limits
from games.checkers import Checkers
from games.checkers.kernels import has_capture
from games.checkers.learner import CheckersTDLearner, make_learner, pattern_material_weights
from games.checkers.patterns import (DEFAULT_TUPLES, ENCODER, N_CELLS, N_VALUES, PatternEval, cells_into,
                                     load_patterns, pattern_values, reference_cells, reference_value)
from games.checkers.search import CheckersAlphaBeta, evaluate_material
from training.td_core import offline_td_lambda_reference

G = Checkers()


def _positions(games, seed=0):
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(games):
        out += [s for s in play_random_game(G, rng) if G.outcome(s) is None]
    return out


def test_tuples_cover_the_board_and_fit_the_size_budget():
    assert all(len(t) == 8 for t in DEFAULT_TUPLES) and {c for t in DEFAULT_TUPLES for c in t} == set(range(32))
    net = NTupleNetwork(N_CELLS, N_VALUES, DEFAULT_TUPLES)
    assert net.size * 4 < 40e6 and len(net.symmetries) == 1


def test_numba_value_equals_the_reference_on_random_games():
    states = _positions(40, 1)
    assert len(states) > 2000 and {s.turn for s in states} == {0, 1} and any(s.k for s in states)
    pe = PatternEval.random(0.3, seed=2)
    board = np.zeros(N_CELLS, np.int8)
    for s in states[::7]:
        cells_into(s.b, s.w, s.k, s.turn, board)
        assert list(board) == reference_cells(s)
    got = pattern_values(np.array([s.b for s in states]), np.array([s.w for s in states]),
                         np.array([s.k for s in states]), np.array([s.turn for s in states]), pe.params, pe.sizes)
    want = np.array([reference_value(pe.network, s) for s in states])
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-12)
    assert np.std(got) > 0.1


def test_search_value_from_bitboards_is_the_cell_value_to_the_last_bit():
    """The search reads a pattern network straight from the bitboards (``byte_tables``: the indices a
    feature's squares add per byte of the own, opponent and king sets); on random positions of both
    sides, kings included, it gives the value of the 32-cell board the learner updates on
    (``cells_into`` + ``engine.ntuple.nt_value``) exactly, for the default tuples and for tuples that
    straddle bytes in another order."""
    from engine.ntuple import nt_value
    from games.checkers.patterns import unpack_layout

    states = _positions(20, 3)
    arrays = [np.array([getattr(s, a) for s in states]) for a in ("b", "w", "k", "turn")]
    assert any(s.k for s in states) and {s.turn for s in states} == {0, 1}
    odd = [[31, 0, 9, 17, 8, 23], [3, 4, 5, 6, 7, 30], [12, 27, 2, 16, 19, 25]]
    board = np.zeros(N_CELLS, np.int8)
    for pe in (PatternEval.random(0.3, seed=2), PatternEval.random(0.3, seed=5, tuples=odd)):
        layout = unpack_layout(2, pe.sizes)
        cells = []
        for s in states:
            cells_into(s.b, s.w, s.k, s.turn, board)
            cells.append(math.tanh(nt_value(pe.params, layout, board)))   # libm's tanh, as numba's (numpy's can differ by an ulp)
        np.testing.assert_array_equal(pattern_values(*arrays, pe.params, pe.sizes), np.array(cells))


def test_search_scores_quiet_leaves_by_the_network():
    pe = PatternEval.random(0.3, seed=4)
    checked = 0             # positions where depth 1 reaches only quiet leaves (no capture, no repetition)
    for s in _positions(6, 5)[::3]:
        kids = [G.afterstate(s, m) for m in G.legal_moves(s)]
        if s.quiet >= 3 or has_capture(s.b, s.w, s.k, s.turn) or any(G.outcome(c) is not None or has_capture(c.b, c.w, c.k, c.turn)
                                                     for c in kids):
            continue
        r = CheckersAlphaBeta(pe, Limits(depth=1), tt_bits=10, game=G).search(s)
        assert r.value == max(-round(1000 * reference_value(pe.network, c)) for c in kids)
        checked += 1
    assert checked >= 10


def test_material_start_is_the_hand_written_evaluation():
    net = pattern_material_weights()
    pe = PatternEval(net)
    for s in _positions(3, 2)[::4]:
        assert math.atanh(pe.value(s)) * 250 == pytest.approx(float(evaluate_material(s.b, s.w, s.k, s.turn)),
                                                               abs=0.02)
    # the same search tree as the material evaluation
    s = G.from_text("B:W21,26,27,32,K2:B1,4,5,8,10,28,K29")
    a = CheckersAlphaBeta(None, Limits(depth=7), tt_bits=14, game=G).search(s)
    b = CheckersAlphaBeta(pe, Limits(depth=7), tt_bits=14, game=G).search(s)
    assert (a.nodes, a.move) == (b.nodes, b.move)


def _small(**kw):
    return CheckersTDLearner(G, eval="ntuple", depth=2, max_plies=120, **kw)


@pytest.mark.parametrize("td_leaf", [True, False])
def test_one_games_update_equals_the_reference(td_leaf):
    learner = _small(td_leaf=td_leaf, alpha=0.5, lam=0.7)
    learner.params[:] += np.random.default_rng(0).normal(0, 0.05, learner.params.size).astype(np.float32)
    before = learner.params.copy()
    alpha = learner.alpha()
    learner.play_episodes(1, 7)
    n, result = learner.last_game
    C, sgn, ufix = learner._C[:n].copy(), learner._sgn[:n].copy(), learner._ufix[:n].copy()
    assert n > 10 and np.any(sgn != 0)
    # the reference, square by square and update by update: u_t = sgn_t tanh(S_t) on the weights before
    net = NTupleNetwork(N_CELLS, N_VALUES, DEFAULT_TUPLES, weights=before)
    F = len(net.tuples)
    active = [net.reference_indices(c) for c in C]
    S = [sum(float(before[i]) for i in idx) for idx in active]
    u = [float(ufix[t]) if sgn[t] == 0 else float(sgn[t]) * math.tanh(S[t]) for t in range(n)] + [result]
    touched = sorted({i for t in range(n) if sgn[t] != 0 for i in active[t]})
    col = {i: j for j, i in enumerate(touched)}
    grads = np.zeros((n, len(touched)))
    for t in range(n):
        if sgn[t] != 0:
            for i in active[t]:
                grads[t, col[i]] += float(sgn[t]) * (1.0 - math.tanh(S[t]) ** 2)
    want = offline_td_lambda_reference(before[touched], grads, np.array(u), 0.7, alpha / F)
    np.testing.assert_allclose(learner.params[touched], want, rtol=0, atol=2e-6)
    rest = np.ones(before.size, bool)
    rest[touched] = False
    np.testing.assert_array_equal(learner.params[rest], before[rest])
    assert np.abs(learner.params[touched] - before[touched]).max() > 1e-4


def test_selfplay_deterministic_resumable_and_settings():
    a = _small()
    a.play_episodes(2, 11)
    a.play_episodes(2, 12)
    b = _small()
    b.play_episodes(2, 11)
    c = _small()
    c.load_state_dict(b.state_dict())
    c.play_episodes(2, 12)
    np.testing.assert_array_equal(a.params, c.params)
    assert a.games == c.games == 4 and not np.array_equal(a.params, _small().params)
    learner, defaults = make_learner(G, eval="ntuple", depth="1")
    assert learner.eval == "ntuple" and learner.alpha0 == 0.1 and learner.model_suffix == ".npz"
    assert learner.config()["eval"] == "ntuple" and learner.encoder_name == ENCODER
    assert make_learner(G)[0].config()["eval"] == "mlp" and make_learner(G)[0].alpha0 == 0.002
    for bad in ({"eval": "cnn"}, {"eval": "ntuple", "init": "random"}):
        with pytest.raises(TdplayError):
            make_learner(G, **bad)
    with pytest.raises(TdplayError):
        c.load_state_dict(make_learner(G)[0].state_dict())


def test_model_file_through_the_agent_spec(tmp_path):
    learner = _small()
    learner.play_episodes(1, 0)
    path = str(tmp_path / "model.npz")
    learner.save_model(path)
    net, meta = load_network(path, game="checkers", expect_encoder=ENCODER)
    assert meta["games"] == 1 and meta["config"]["eval"] == "ntuple"
    np.testing.assert_array_equal(net.weights, learner.params)
    s = G.new_initial_state()
    assert load_patterns(path).value(s) == learner.net().value(s)
    agent = load_agent(G, f"alphabeta:depth=3,eval=ntuple:model={path}")
    agent.reset(G, 0, np.random.default_rng(0))
    assert agent.act(s) in G.legal_moves(s) and "eval=ntuple" in agent.name
    with pytest.raises(TdplayError, match="eval=ntuple"):
        load_agent(G, f"alphabeta:depth=2,eval=td:model={path}")
    with pytest.raises(TdplayError):
        load_agent(G, f"alphabeta:depth=2,eval=ntuple:model={tmp_path / 'missing.npz'}")
    with pytest.raises(TdplayError):
        load_agent(G, "alphabeta:depth=2,eval=ntuple")


def test_start_from_a_model_file_and_the_alpha_floor(tmp_path):
    """``start_from`` continues from a saved net (its weights, a new schedule); ``alpha_min`` floors the
    halving; a file of the other evaluation, or of another shape, is refused with the fix named."""
    first = _small()
    first.play_episodes(2, 3)
    pattern_path, mlp_path = str(tmp_path / "p.npz"), str(tmp_path / "m.pt")
    first.save_model(pattern_path)
    second, _ = make_learner(G, eval="ntuple", depth="1", start_from=pattern_path, alpha="0.5",
                             alpha_halflife="1", alpha_min="0.1")
    np.testing.assert_array_equal(second.params, first.params)
    assert second.games == 0 and second.alpha() == 0.5 and second.config()["start_from"] == pattern_path
    second.games = 10
    assert second.alpha() == 0.1                       # 0.5 / 2**10 is below the floor
    from training.schedules import halflife
    for games in (0, 1, 3, 10):                        # the schedule is the training layer's rule
        second.games = games
        assert second.alpha() == halflife(0.5, games, 1, 0.1)
    mlp, _ = make_learner(G, depth="1", hidden="4")
    mlp.play_episodes(1, 0)
    mlp.save_model(mlp_path)
    again, _ = make_learner(G, depth="1", hidden="4", start_from=mlp_path)
    np.testing.assert_array_equal(again.params, mlp.params)
    with pytest.raises(TdplayError, match="hidden=4"):
        make_learner(G, depth="1", hidden="8", start_from=mlp_path)
    with pytest.raises(TdplayError, match="eval=ntuple"):
        make_learner(G, depth="1", start_from=pattern_path)
    with pytest.raises(TdplayError, match=".npz"):
        make_learner(G, eval="ntuple", depth="1", start_from=mlp_path)
    with pytest.raises(TdplayError):
        make_learner(G, eval="ntuple", depth="1", start_from=str(tmp_path / "missing.npz"))


def test_tuples_setting_presets_and_cells(tmp_path):
    """``tuples=`` picks the pattern net's tuples for a fresh start (a preset or cells); the material start
    still equals the hand-written evaluation with them; a start_from file keeps its own; eval=mlp refuses it."""
    from games.checkers.patterns import TUPLE_PRESETS
    wide = TUPLE_PRESETS["wide"]
    assert len(wide) == 22 and len({tuple(t) for t in wide}) == 22 and {c for t in wide for c in t} == set(range(32))
    learner, _ = make_learner(G, eval="ntuple", depth="1", tuples="wide")
    assert learner.config()["tuples"] == " ".join(",".join(map(str, t)) for t in wide)
    pe = PatternEval(learner.pattern_network())
    for s in _positions(2, 5)[::5]:
        assert math.atanh(pe.value(s)) * 250 == pytest.approx(float(evaluate_material(s.b, s.w, s.k, s.turn)),
                                                               abs=0.02)
    cells = "0,1,2,3,4,5,6,7 8,9,10,11,12,13,14,15 16,17,18,19,20,21,22,23 24,25,26,27,28,29,30,31"
    small, _ = make_learner(G, eval="ntuple", depth="1", tuples=cells, init="zero")
    assert small.pattern_network().tuples == [list(range(8 * i, 8 * i + 8)) for i in range(4)]
    assert not small.params.any()
    path = str(tmp_path / "w.npz")
    learner.save_model(path)
    again, _ = make_learner(G, eval="ntuple", depth="1", start_from=path)
    assert again.pattern_network().tuples == wide
    with pytest.raises(TdplayError, match="its own tuples"):
        make_learner(G, eval="ntuple", depth="1", start_from=path, tuples="default")
    with pytest.raises(TdplayError, match="eval=ntuple"):
        make_learner(G, depth="1", tuples="wide")
    with pytest.raises(TdplayError, match="presets"):
        make_learner(G, eval="ntuple", depth="1", tuples="widest")
