"""The backup2 target (2-ply backup: the average over the 21 rolls of the roller's best reply's heads)
against a slow reference built from the rules and the generic evaluator, and the learner that fits it."""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).parent))
from backgammon_helpers import G, random_game_states  # noqa: E402

from games.backgammon import kernels as K  # noqa: E402
from games.backgammon.encoding import ENCODERS, consistent_heads, equity, outcome_targets  # noqa: E402
from games.backgammon.game import ROLLS  # noqa: E402
from games.backgammon.learner import BackgammonTDLearner  # noqa: E402
from games.backgammon.search import two_ply_targets  # noqa: E402


def _slow_backup(L, s_after):
    """Player-0 heads of afterstate ``s_after`` (the roller to move): sum over rolls of p(roll) times
    the heads of the roller's best reply by equity, from the rules' move list and the numpy net."""
    enc = ENCODERS[L.encoder_name]()
    total = np.zeros(5)
    roller = s_after.turn
    for (d1, d2), p in ROLLS:
        s = G.state_from_rows(s_after.rows(), roller, (d1, d2))
        best, best_v = None, None
        for m in G.legal_moves(s):
            a = G.afterstate(s, m)
            out = G.outcome(a)
            if out is not None:
                h = outcome_targets(out).astype(np.float64)
            else:
                x = enc.encode([a]).astype(np.float64)
                hid = 1 / (1 + np.exp(-(x @ L.W1.T.astype(np.float64) + L.b1)))
                h = 1 / (1 + np.exp(-(hid @ L.W2.T.astype(np.float64) + L.b2)))
                if K.consistent_inputs(enc.size):
                    h = consistent_heads(h, [a])
                h = h[0]
            v = float(equity(h))
            if best is None or (v > best_v if roller == 0 else v < best_v):
                best, best_v = h, v
        total += p * best
    return total


def _afterstates(n, seed=4):
    rng = np.random.default_rng(seed)
    out = []
    for s in random_game_states(rng, 4):
        moves = G.legal_moves(s)
        a = G.afterstate(s, moves[int(rng.integers(len(moves)))])
        if G.outcome(a) is None:
            out.append(a)
    return out[::max(1, len(out) // n)][:n]


@pytest.mark.parametrize("encoder", ["tesauro198_v1", "tesauro200_v2", "tesauro211_v3"])
def test_two_ply_backup_equals_slow_reference(encoder):
    L = BackgammonTDLearner(hidden=8, init_seed=3, encoder=encoder, lam=0.0)
    L.play_episodes(30, seed=1)
    states = _afterstates(8)
    boards = np.stack([np.frombuffer(a.board, np.int8).reshape(2, 25) for a in states])
    movers = np.array([1 - a.turn for a in states])
    fast = two_ply_targets((L.W1, L.b1, L.W2, L.b2), boards, movers)
    for a, f in zip(states, fast):
        np.testing.assert_allclose(f, _slow_backup(L, a), atol=1e-5)
    assert ((fast >= 0) & (fast <= 1)).all()


def test_backup_learner_fits_its_targets_and_workers_agree(tmp_path):
    kw = dict(hidden=8, init_seed=1, encoder="tesauro200_v2", target="backup2", lr=3e-3, mirror=True)
    one = BackgammonTDLearner(**kw, workers=1)
    two = BackgammonTDLearner(**kw, workers=2)
    s1 = one.play_episodes(4, seed=7)
    s2 = two.play_episodes(4, seed=7)
    two._fit.close()
    np.testing.assert_array_equal(one.W1, two.W1)                  # the same targets, the same fit
    assert s1.extra["positions"] > 50 and s1.extra["targets_per_s"] > 0
    assert s1.extra["fit_error_after"] < s1.td_error                # the fit moved the net towards them
    # a checkpoint carries Adam's moments: a resumed learner continues exactly
    state = one.state_dict()
    resumed = BackgammonTDLearner(**kw)
    resumed.load_state_dict(state)
    one.play_episodes(3, seed=8)
    resumed.play_episodes(3, seed=8)
    np.testing.assert_allclose(resumed.W1, one.W1, atol=1e-6)
    path = tmp_path / "m.pt"
    one.save_model(str(path))
    from engine.registry import load_agent
    agent = load_agent(G, f"td:model={path},ply=1")
    s = random_game_states(np.random.default_rng(0), 1)[3]
    agent.reset(G, s.turn, np.random.default_rng(0))
    assert agent.act(s) in G.legal_moves(s)


def test_unknown_target_is_one_line():
    from engine.game import TdplayError
    with pytest.raises(TdplayError, match="no target 'rollout9'"):
        BackgammonTDLearner(target="rollout9")


@pytest.mark.slow
def test_ray_targets_equal_local():
    kw = dict(hidden=6, init_seed=2, encoder="tesauro200_v2", target="backup2")
    local = BackgammonTDLearner(**kw)
    on_ray = BackgammonTDLearner(**kw, workers=2, backend="ray")
    local.play_episodes(2, seed=3)
    on_ray.play_episodes(2, seed=3)
    on_ray._fit.close()
    np.testing.assert_array_equal(local.W1, on_ray.W1)


def test_rollout_one_play_deep_is_the_two_ply_backup():
    """36 trials one play deep take every first roll once: the 2-ply backup exactly."""
    from games.backgammon.search import rollout_targets
    L = BackgammonTDLearner(hidden=8, init_seed=5, encoder="tesauro200_v2", lam=0.0)
    L.play_episodes(20, seed=2)
    states = _afterstates(6, seed=9)
    boards = np.stack([np.frombuffer(a.board, np.int8).reshape(2, 25) for a in states])
    movers = np.array([1 - a.turn for a in states])
    W = (L.W1, L.b1, L.W2, L.b2)
    np.testing.assert_allclose(rollout_targets(W, boards, movers, np.arange(6), 36, 1),
                               two_ply_targets(W, boards, movers), atol=1e-9)
    # zero plays deep: the net's own (consistent) heads of the position
    enc = ENCODERS["tesauro200_v2"]()
    own = consistent_heads(K.forward(L.W1.astype(np.float64), L.b1.astype(np.float64), L.W2.astype(np.float64),
                                     L.b2.astype(np.float64), enc.encode(states).astype(np.float64)), states)
    np.testing.assert_allclose(rollout_targets(W, boards, movers, np.arange(6), 3, 0), own, atol=1e-9)


def test_rollout_of_a_bearoff_matches_the_exact_database_value():
    """One checker each on the 6-point, player 1 to roll: the bearoff database's exact P(player 1
    wins) lies within the 95% interval of a 3,600-trial rollout played to the end."""
    from games.backgammon.bearoff import p_win_race
    from games.backgammon.search import rollout_targets
    L = BackgammonTDLearner(hidden=4, init_seed=1)
    rows = np.zeros((1, 2, 25), np.int8)
    rows[0, 0, 5] = rows[0, 1, 5] = 1
    exact = p_win_race([0, 0, 0, 0, 0, 1], [0, 0, 0, 0, 0, 1])
    win0 = rollout_targets((L.W1, L.b1, L.W2, L.b2), rows, np.array([0]), np.array([11]), 3600, 10)[0, 0]
    half = 1.96 * np.sqrt(exact * (1 - exact) / 3600)
    assert abs((1 - win0) - exact) < half and exact == pytest.approx(0.8125)
