"""Backgammon encoder, numba MLP forward, TD(lambda) step vs torch autograd, learner, model file, referees."""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).parent))
from backgammon_helpers import G, random_game_states  # noqa: E402

from engine.encoding import Encoder  # noqa: E402
from engine.game import Outcome, TdplayError  # noqa: E402
from games.backgammon import kernels as K  # noqa: E402
from games.backgammon.encoding import HEADS, Tesauro198, equity  # noqa: E402

torch = pytest.importorskip("torch")


def test_encoder_golden_opening():
    enc = Tesauro198()
    assert isinstance(enc, Encoder) and enc.size == 198 and enc.heads == HEADS
    s = G.apply_chance(G.new_initial_state(), (3, 1))
    x = enc.encode([s])[0]
    assert x.shape == (198,) and x.dtype == np.float32
    assert x.sum() == pytest.approx(27.0)
    exp = np.zeros(198, np.float32)
    for p, base in ((0, 0), (1, 98)):
        for own, n in ((6, 5), (8, 3), (13, 5), (24, 2)):
            a = own - 1 if p == 0 else 24 - own        # player 0's numbering, 0-based
            u = [n >= 1, n >= 2, n >= 3, (n - 3) / 2 if n > 3 else 0]
            exp[base + 4 * a: base + 4 * a + 4] = u
    exp[196] = 1.0
    assert np.array_equal(x, exp)
    # an afterstate encodes the player to move next
    a = G.afterstate(s, G.parse_move(s, "8/5 6/5"))
    xa = enc.encode([a])[0]
    assert xa[196] == 0 and xa[197] == 1 and xa.sum() == pytest.approx(27.5)  # 6-pt: 4 -> 3.5 units


def test_encoder_bar_off_units():
    from backgammon_helpers import pos

    s = pos({25: 3, 6: 2}, {19: 4}, dice=(2, 1))
    x = Tesauro198().encode([s])[0]
    assert x[96] == pytest.approx(1.5) and x[97] == pytest.approx(10 / 15)
    assert x[195] == pytest.approx(11 / 15)
    a = 19 - 1  # O's checkers on X's point 19 -> player-0 index 18
    assert list(x[98 + 4 * a: 98 + 4 * a + 4]) == [1, 1, 1, 0.5]


def test_equity_and_targets():
    enc = Tesauro198()
    for w, reason, pts in [(0, "single", 1), (0, "gammon", 2), (1, "backgammon", 3), (1, "single", 1)]:
        r = float(pts if w == 0 else -pts)
        t = enc.targets(Outcome((r, -r), w, reason), None)
        assert equity(t) == pytest.approx(r)
    assert equity(np.array([0.5, 0.1, 0.0, 0.1, 0.0])) == pytest.approx(0.0)


def _torch_net(W1, b1, W2, b2):
    ps = [torch.tensor(np.array(a, np.float64), requires_grad=True) for a in (W1, b1, W2, b2)]

    def f(x):
        h = torch.sigmoid(ps[0] @ x + ps[1])
        return torch.sigmoid(ps[2] @ h + ps[3])
    return ps, f


def test_forward_matches_torch():
    rng = np.random.default_rng(0)
    H = 7
    W1, b1 = rng.normal(0, .3, (H, 198)).astype(np.float32), rng.normal(0, .3, H).astype(np.float32)
    W2, b2 = rng.normal(0, .3, (5, H)).astype(np.float32), rng.normal(0, .3, 5).astype(np.float32)
    states = random_game_states(rng, 1)[:50]
    X = Tesauro198().encode(states)
    from games.backgammon.model import forward

    y = forward(W1, b1, W2, b2, X)
    ps, f = _torch_net(W1, b1, W2, b2)
    with torch.no_grad():
        yt = torch.stack([f(torch.tensor(x, dtype=torch.float64)) for x in X]).numpy()
    np.testing.assert_allclose(y, yt, rtol=1e-5, atol=1e-6)


def test_td_step_matches_torch_autograd():
    rng = np.random.default_rng(1)
    H, lam, alpha = 6, 0.7, 0.05
    W1, b1 = rng.normal(0, .3, (H, 198)), rng.normal(0, .3, H)
    W2, b2 = rng.normal(0, .3, (5, H)), rng.normal(0, .3, 5)
    eW1, eb1 = rng.normal(0, .1, (5, H, 198)), rng.normal(0, .1, (5, H))
    eW2, eb2 = rng.normal(0, .1, (5, H)), rng.normal(0, .1, 5)
    x = Tesauro198().encode(random_game_states(rng, 1)[5:6])[0].astype(np.float64)
    y_next = rng.uniform(0, 1, 5)

    ps, f = _torch_net(W1, b1, W2, b2)
    y = f(torch.tensor(x))
    grads = [torch.autograd.grad(y[k], ps, retain_graph=True) for k in range(5)]
    # full per-head traces for torch; our eW2/eb2 keep only head k's row/entry (others are 0-gradient)
    full_eW2 = np.zeros((5, 5, H))
    full_eb2 = np.zeros((5, 5))
    for k in range(5):
        full_eW2[k, k] = eW2[k]
        full_eb2[k, k] = eb2[k]
    traces = [eW1.copy(), eb1.copy(), full_eW2, full_eb2]
    delta = y_next - y.detach().numpy()
    new_w = [p.detach().numpy().copy() for p in ps]
    for k in range(5):
        for t, g in zip(traces, grads[k]):
            t[k] = lam * t[k] + g.numpy()
    for i in range(4):
        for k in range(5):
            new_w[i] += alpha * delta[k] * traces[i][k]

    kW = [a.copy() for a in (W1, b1, W2, b2)]
    kE = [eW1.copy(), eb1.copy(), eW2.copy(), eb2.copy()]
    tot = K.td_update(*kW, *kE, x, y_next, alpha, lam)
    assert tot == pytest.approx(np.abs(delta).sum())
    for a, b in zip(kW, new_w):
        np.testing.assert_allclose(a, b, rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(kE[0], traces[0], rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(kE[1], traces[1], rtol=1e-10, atol=1e-12)
    for k in range(5):
        np.testing.assert_allclose(kE[2][k], traces[2][k, k], rtol=1e-10, atol=1e-12)
        np.testing.assert_allclose(kE[3][k], traces[3][k, k], rtol=1e-10, atol=1e-12)


def test_td0_step_is_the_lambda_zero_step():
    """The trace-free sparse TD(0) kernel makes exactly td_update's step at lam = 0 (tested above
    against torch autograd)."""
    rng = np.random.default_rng(4)
    H = 7
    W = [rng.normal(0, .3, (H, 198)), rng.normal(0, .3, H), rng.normal(0, .3, (5, H)), rng.normal(0, .3, 5)]
    x = Tesauro198().encode(random_game_states(rng, 1)[9:10])[0].astype(np.float64)
    y_next = rng.uniform(0, 1, 5)
    a = [w.copy() for w in W]
    b = [w.copy() for w in W]
    traces = [rng.normal(0, 1, (5, H, 198)), rng.normal(0, 1, (5, H)), rng.normal(0, 1, (5, H)), rng.normal(0, 1, 5)]
    ta = K.td_update(*a, *traces, x, y_next, 0.05, 0.0)   # lam = 0: old traces are forgotten
    tb = K.td0_update(*b, x, y_next, 0.05)
    assert ta == pytest.approx(tb, rel=1e-12)
    assert not np.array_equal(a[0], W[0])
    for p, q in zip(a, b):
        np.testing.assert_allclose(p, q, rtol=1e-10, atol=1e-13)


def test_mirror_swaps_colours_and_heads():
    rng = np.random.default_rng(2)
    states = random_game_states(rng, 1)[3:40]
    enc = Tesauro198()
    for s in states:
        board = np.frombuffer(s.board, np.int8).reshape(2, 25)
        turn = 0 if s.turn < 0 else s.turn
        x = np.empty(198, np.float32)
        xm = np.empty(198, np.float32)
        K.encode_row(board[0], board[1], turn, x)
        K.encode_row(board[1], board[0], 1 - turn, xm)
        # colour swap: the blocks change places with the points reversed, the side units swap
        pts0, pts1 = x[:96].reshape(24, 4), x[98:194].reshape(24, 4)
        np.testing.assert_array_equal(xm[:96].reshape(24, 4), pts1[::-1])
        np.testing.assert_array_equal(xm[98:194].reshape(24, 4), pts0[::-1])
        assert (xm[96], xm[97], xm[194], xm[195]) == (x[194], x[195], x[96], x[97])
        assert (xm[196], xm[197]) == (x[197], x[196])
        np.testing.assert_array_equal(enc.encode([s])[0], x)
    y = np.array([0.7, 0.2, 0.05, 0.1, 0.01])
    ym = np.empty(5)
    K.mirror_heads_into(y, ym)
    np.testing.assert_allclose(ym, [0.3, 0.1, 0.01, 0.2, 0.05])
    assert equity(ym) == pytest.approx(-equity(y))


def test_td0_mirror_learner_and_start_from(tmp_path):
    from games.backgammon.learner import BackgammonTDLearner

    a = BackgammonTDLearner(hidden=10, init_seed=3, lam=0.0, mirror=True)
    b = BackgammonTDLearner(hidden=10, init_seed=3, lam=0.0, mirror=True)
    plain = BackgammonTDLearner(hidden=10, init_seed=3, lam=0.0)
    for L in (a, b, plain):
        L.play_episodes(60, seed=9)
    assert np.array_equal(a.W1, b.W1) and not np.array_equal(a.W1, plain.W1)
    assert a.config()["mirror"] is True and a.config()["lam"] == 0.0
    # a run can start from a model file's weights (the game counter, hence alpha, starts at 0)
    path = tmp_path / "start.pt"
    a.save_model(str(path))
    c = BackgammonTDLearner(hidden=10, start_from=str(path), alpha=0.02)
    assert np.array_equal(c.W1, a.W1) and c.games == 0 and c.alpha() == 0.02
    from engine.game import TdplayError
    with pytest.raises(TdplayError, match="hidden=10"):
        BackgammonTDLearner(hidden=12, start_from=str(path))
    with pytest.raises(TdplayError, match="encoder=tesauro198_v1 --set hidden=10"):
        BackgammonTDLearner(hidden=10, start_from=str(path), encoder="tesauro200_v2")
    with pytest.raises(TdplayError):
        BackgammonTDLearner(start_from=str(tmp_path / "missing.pt"))


def test_a_checkpoint_from_before_new_settings_resumes(tmp_path):
    """A run checkpointed before ``mirror``/``start_from`` existed resumes while they keep their
    defaults, and is refused when one is changed."""
    from games.backgammon.learner import BackgammonTDLearner
    from engine.checkpoint import load_checkpoint, save_checkpoint
    from training.trainer import SelfPlayTrainer, TrainConfig

    def trainer(games, **kw):
        cfg = TrainConfig(games=games, chunk=10, checkpoint_every=10, out=str(tmp_path), seed=1,
                          tensorboard=False, progress=False, eval_every=0)
        return SelfPlayTrainer(G, BackgammonTDLearner(hidden=5, **kw), cfg)

    trainer(10).run()
    ck_path = tmp_path / "checkpoint.pt"
    ck = load_checkpoint(str(ck_path), game="backgammon", encoder="tesauro198_v1")
    for k in ("mirror", "start_from"):   # as an older version wrote it
        del ck["config"]["learner"][k]
        del ck["learner"]["config"][k]
    save_checkpoint(str(ck_path), game="backgammon", encoder="tesauro198_v1", learner_state=ck["learner"],
                    config=ck["config"], games_played=ck["games_played"], chunks_done=ck["chunks_done"],
                    extra=ck["extra"])
    with pytest.raises(TdplayError, match="mirror"):
        trainer(20, mirror=True).run(resume=True)
    t = trainer(20)
    t.run(resume=True)
    assert t.games_played == 20


def test_training_smoke_deterministic(tmp_path):
    from games.backgammon.learner import BackgammonTDLearner
    from training.learner import Learner

    a, b = BackgammonTDLearner(hidden=10, init_seed=3), BackgammonTDLearner(hidden=10, init_seed=3)
    assert isinstance(a, Learner)
    w0 = a.W1.copy()
    sa, sb = a.play_episodes(200, seed=42), b.play_episodes(200, seed=42)
    assert not np.array_equal(a.W1, w0)
    assert np.array_equal(a.W1, b.W1) and np.array_equal(a.W2, b.W2)
    assert np.array_equal(sa.returns, sb.returns) and np.array_equal(sa.lengths, sb.lengths)
    assert set(np.abs(sa.returns)) <= {1, 2, 3} and sa.lengths.min() > 5
    # resume from a state_dict reproduces the uninterrupted run
    c = BackgammonTDLearner(hidden=10)
    c.load_state_dict(a.state_dict())
    a.play_episodes(20, seed=7)
    c.play_episodes(20, seed=7)
    assert np.array_equal(a.W1, c.W1) and a.games == c.games == 220
    # model file
    path = tmp_path / "bg.pt"
    a.save_model(str(path))
    d = torch.load(str(path), weights_only=True)
    assert d["encoder"] == "tesauro198_v1" and d["game"] == "backgammon"
    from games.backgammon.model import load_model

    W1, b1, W2, b2, info = load_model(str(path))
    assert np.array_equal(W1, a.W1) and np.array_equal(b2, a.b2) and info["meta"]["heads"] == list(HEADS)
    # the greedy agent plays legal moves
    agent = a.make_agent()
    rng = np.random.default_rng(0)
    for s in random_game_states(rng, 1)[:40]:
        agent.reset(G, s.turn, rng)
        assert agent.act(s) in G.legal_moves(s)


@pytest.mark.parametrize("spec", ["pubeval", "gnubg:ply=0", "gnubg:ply=1"])
def test_referees_return_legal_moves(spec):
    pytest.importorskip("gnubg_nn")
    from engine.registry import parse_spec
    from games.backgammon.agents import make_gnubg_agent, make_pubeval_agent

    kind, params = parse_spec(spec)
    agent = (make_pubeval_agent if kind == "pubeval" else make_gnubg_agent)(G, **params)
    rng = np.random.default_rng(12)
    states = random_game_states(rng, 2)[: (60 if spec != "gnubg:ply=1" else 15)]
    for s in states:
        agent.reset(G, s.turn, rng)
        assert agent.act(s) in G.legal_moves(s)


def test_referee_bad_params():
    from engine.game import TdplayError
    from games.backgammon.agents import make_gnubg_agent

    with pytest.raises(TdplayError, match="ply"):
        make_gnubg_agent(G, ply="5")
    with pytest.raises(TdplayError, match="unknown"):
        make_gnubg_agent(G, depth="1")
