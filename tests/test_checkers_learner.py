"""Checkers learner: numba TD update == torch autograd, material warm start, determinism/resume,
the one model format through both agent specs, matches from the ACF ballots."""
from __future__ import annotations

import numpy as np
import pytest

from engine.game import TdplayError
from engine.registry import load_agent
from games.checkers import Checkers
from games.checkers.encoding import Checkers32V1
from games.checkers.learner import (CheckersTDLearner, initial_weights, make_learner, material_coefficients,
                                    net_from_torch, numba_td_update, torch_net)
from games.checkers.search import NFEAT, Net, evaluate_material

G = Checkers()


def _random_positions(n, seed=0):
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        s = G.new_initial_state()
        for _ in range(int(rng.integers(0, 60))):
            moves = G.legal_moves(s)
            if not moves:
                break
            s = G.afterstate(s, moves[int(rng.integers(len(moves)))])
        out.append(s)
    return out


def test_td_update_equals_torch_autograd():
    import torch
    rng = np.random.default_rng(3)
    ws = initial_weights(7, "random", 5)
    ws[2] = (rng.normal(0, 0.5, ws[2].shape)).astype(np.float32)
    net = torch_net(ws)
    params = np.concatenate([w.reshape(-1) for w in ws]).astype(np.float32)
    sizes = np.array([NFEAT, 7, 1], np.int64)
    states = _random_positions(9, 1)
    X = Checkers32V1().encode(states)
    sgn = np.array([1, -1, 1, 0, -1, 1, -1, 1, -1], np.float32)
    ufix = np.zeros(9, np.float32)
    ufix[3] = 0.4
    lam, alpha, result = 0.7, 0.05, -1.0
    new = params.copy()
    numba_td_update(new, sizes, X, sgn, ufix, 9, result, lam, alpha)
    # torch: u_t = sgn V(x_t) (or the fixed value), d_t = u_{t+1} - u_t, w += a sum_t G_t grad u_t
    xt = torch.as_tensor(X)
    v = net(xt).reshape(-1)
    s_t = torch.as_tensor(sgn)
    u = torch.where(s_t == 0, torch.as_tensor(ufix), s_t * v).detach().numpy().astype(np.float64)
    u = np.append(u, result)
    d = u[1:] - u[:-1]
    Gs = np.zeros(9)
    acc = 0.0
    for t in range(8, -1, -1):
        acc = d[t] + lam * acc
        Gs[t] = acc
    obj = (torch.as_tensor(Gs, dtype=torch.float32) * s_t * v).sum()
    net.zero_grad()
    obj.backward()
    expect = []
    for layer in net.layers:
        expect += [(layer.weight + alpha * layer.weight.grad).detach().numpy().reshape(-1),
                   (layer.bias + alpha * layer.bias.grad).detach().numpy().reshape(-1)]
    np.testing.assert_allclose(new, np.concatenate(expect), atol=2e-6)
    assert np.abs(new - params).max() > 1e-4


def test_material_init_matches_heuristic():
    c = material_coefficients()
    states = _random_positions(40, 2)
    X = Checkers32V1().encode(states)
    for s, x in zip(states, X):
        assert round(float(c @ x)) == int(evaluate_material(s.b, s.w, s.k, s.turn))
    ws = initial_weights(4, "material", 0)
    assert np.allclose(ws[0][0] * 400, c, atol=1e-3) and ws[2][0, 0] == 2.5
    with pytest.raises(TdplayError):
        initial_weights(4, "magic", 0)


def _small(**kw):
    return CheckersTDLearner(G, hidden=6, depth=2, max_plies=120, **kw)


@pytest.mark.parametrize("td_leaf", [False, True])
def test_selfplay_deterministic_and_resumable(td_leaf):
    a = _small(td_leaf=td_leaf)
    st1 = a.play_episodes(2, 11)
    a.play_episodes(2, 12)
    b = _small(td_leaf=td_leaf)
    st2 = b.play_episodes(2, 11)
    c = _small(td_leaf=td_leaf)
    c.load_state_dict(b.state_dict())
    c.play_episodes(2, 12)
    np.testing.assert_array_equal(st1.returns, st2.returns)
    np.testing.assert_array_equal(a.params, c.params)
    assert a.games == c.games == 4
    assert not np.array_equal(a.params, _small(td_leaf=td_leaf).params)
    assert set(st1.returns) <= {-1.0, 0.0, 1.0} and st1.td_error > 0
    for key in ("draw_rate", "pv_mismatch", "nodes_per_game", "alpha"):
        assert key in st1.extra


def test_make_learner_settings_and_errors():
    learner, defaults = make_learner(G, hidden="5", depth="1", td_leaf="false", alpha="0.01")
    assert learner.hidden == 5 and learner.depth == 1 and learner.td_leaf is False
    assert defaults["eval_opponent"] == "alphabeta:depth=2" and defaults["games"] > 0
    with pytest.raises(TdplayError):
        make_learner(G, bogus="1")
    with pytest.raises(TdplayError):
        CheckersTDLearner(G, alpha=-1)


def test_one_model_format(tmp_path):
    learner = _small()
    learner.play_episodes(1, 0)
    path = str(tmp_path / "model.pt")
    learner.save_model(path)
    from engine.value import load_model
    net, info = load_model(path, game="checkers", encoder="checkers32_v1")
    assert info["net"]["hidden"] == "tanh" and info["meta"]["games"] == 1
    numba_net = net_from_torch(net)
    states = _random_positions(10, 4)
    X = Checkers32V1().encode(states)
    np.testing.assert_allclose(numba_net.evaluate(X), net.evaluate(X)[:, 0], atol=1e-5)
    np.testing.assert_allclose(numba_net.evaluate(X), learner.net().evaluate(X), atol=1e-6)
    s = G.new_initial_state()
    for spec in (f"alphabeta:depth=3,eval=td:model={path}", f"td:model={path},ply=3"):
        agent = load_agent(G, spec)
        agent.reset(G, 0, np.random.default_rng(0))
        assert agent.act(s) in G.legal_moves(s)
    # the hook returns an engine-compatible search over the numba alpha-beta
    search = G.make_search(net, 3)
    r = search.search(s)
    assert r.move in G.legal_moves(s) and -1 <= r.value <= 1 and r.depth == 3 and r.pv[0] == r.move
    search.reset()
    # a net the search cannot run is refused with one clear error
    from engine.value import build_mlp
    with pytest.raises(TdplayError):
        net_from_torch(build_mlp([NFEAT, 4, 1], "sigmoid", "sigmoid"))
    with pytest.raises(TdplayError):
        load_agent(G, f"alphabeta:depth=2,eval=td:model={tmp_path / 'missing.pt'}")


@pytest.mark.parametrize("evaluation, model_file", [("mlp", "model.pt"), ("ntuple", "model.npz")])
def test_trainer_run_and_resume(tmp_path, evaluation, model_file):
    """Both evaluations' learners through the one trainer: a run cut at a checkpoint and resumed ends
    with the uninterrupted run's weights."""
    from training.trainer import SelfPlayTrainer, TrainConfig

    def _small(**kw):
        kw = dict(eval="ntuple", **kw) if evaluation == "ntuple" else dict(hidden=6, **kw)
        return CheckersTDLearner(G, depth=2, max_plies=120, **kw)
    outs = []
    for name, games in (("a", 4), ("b", 2)):
        learner = _small()
        cfg = TrainConfig(games=games, chunk=2, checkpoint_every=2, out=str(tmp_path / name), seed=3,
                          tensorboard=False, progress=False)
        SelfPlayTrainer(G, learner, cfg).run()
        outs.append(learner)
    resumed = _small()
    cfg = TrainConfig(games=4, chunk=2, checkpoint_every=2, out=str(tmp_path / "b"), seed=3,
                      tensorboard=False, progress=False)
    SelfPlayTrainer(G, resumed, cfg).run(resume=True)
    np.testing.assert_array_equal(outs[0].params, resumed.params)
    assert (tmp_path / "a" / model_file).exists() and (tmp_path / "a" / "checkpoint.pt").exists()


def test_match_openings_and_the_trainers_evaluation_on_the_deck(tmp_path):
    # a game starts from the start position; openings come from the match's list
    assert G.new_initial_state(np.random.default_rng(5)) == G.new_initial_state()
    with pytest.raises(TypeError):
        Checkers(openings="acf")
    ops = G.default_openings()
    # 156 ACF ballots (White to move after 3 moves), then their 156 four-move extensions (Black to move)
    assert len(ops) == 312 and len(set(ops)) == 312
    assert all(G.from_text(o).turn == 1 for o in ops[:156]) and all(G.from_text(o).turn == 0 for o in ops[156:])
    from eval.tournament import Tournament, TournamentConfig
    cfg = TournamentConfig(agents=["alphabeta:depth=1", "alphabeta:depth=3"], games=4, openings=ops[:2],
                           bootstrap=0)
    summary = Tournament(G, cfg).run()
    pair = summary.pairs[0]
    assert pair.games == 4 and pair.wins + pair.draws + pair.losses == 4
    # the trainer's periodic evaluation plays the deck: deterministic agents on the same ballots give
    # the same result whatever the evaluation's seed, and the Tournament holds the deck's openings
    from eval.evaluation import evaluate_agent
    from training.trainer import SelfPlayTrainer, TrainConfig
    cfg = TrainConfig(games=2, chunk=2, checkpoint_every=2, out=str(tmp_path / "e"), seed=3, eval_games=6,
                      eval_opponent="alphabeta:depth=1", tensorboard=False, progress=False)
    t = SelfPlayTrainer(G, _small(), cfg, evaluation=evaluate_agent)
    first = t.evaluate()
    t.chunks_done = 7                     # another evaluation seed
    assert t.evaluate() == {**first, "games": t.games_played}
    assert Tournament(G, TournamentConfig(["a", "b"], games=6)).openings == ops
