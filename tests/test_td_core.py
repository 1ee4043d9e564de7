"""One TD core: the rules of training.td_core against their definitions, and every game's fast learner
against those rules, update by update (the same weights after N updates on small cases).

Each game test also checks that it can fail: the same comparison with a perturbed rule (another λ or
step size) gives different weights.
"""
import numpy as np
import pytest
import torch
from numba import njit

from training import schedules
from training.td import lambda_returns
from training.td_core import (backward_lambda_episode, backward_lambda_reference, lambda_return,
                              offline_td_lambda_reference, offline_td_lambda_update, online_td_lambda_reference,
                              online_td_lambda_step, sparse_tc_step, sparse_td_step, tc_step_reference, td0_step)


# ---- the primitives against their definitions ------------------------------------------------
@pytest.mark.parametrize("replacing", [False, True])
def test_online_td_lambda_step_is_the_sum_over_past_gradients(replacing):
    rng = np.random.default_rng(0)
    n, steps, alpha, decay = 7, 6, 0.1, 0.63
    if replacing:   # binary features, where replacing traces are defined
        grads = [(rng.random(n) < 0.4).astype(np.float64) for _ in range(steps)]
    else:
        grads = [rng.normal(size=n) for _ in range(steps)]
    deltas = [rng.normal() for _ in range(steps)]
    w0 = rng.normal(size=n)
    w, traces = w0.copy(), np.zeros((1, n))
    for g, d in zip(grads, deltas):
        online_td_lambda_step(w, traces, g.reshape(1, n), np.array([d]), alpha, decay, replacing)
    np.testing.assert_allclose(w, online_td_lambda_reference(w0, grads, deltas, alpha, decay, replacing), atol=1e-12)
    other = online_td_lambda_reference(w0, grads, deltas, alpha, decay, not replacing)
    assert not np.allclose(w, other)   # the two trace kinds differ on these steps


def test_td0_step_is_the_online_step_with_fresh_traces():
    rng = np.random.default_rng(1)
    grads, deltas = rng.normal(size=(3, 5)), rng.normal(size=3)
    w0 = rng.normal(size=5)
    a, b = w0.copy(), w0.copy()
    td0_step(a, grads, deltas, 0.2)
    online_td_lambda_step(b, np.zeros((3, 5)), grads, deltas, 0.2, 0.9, False)
    np.testing.assert_allclose(a, b, atol=1e-14)
    np.testing.assert_allclose(a, w0 + 0.2 * deltas @ grads, atol=1e-14)


def test_offline_td_lambda_update_is_the_double_sum():
    rng = np.random.default_rng(2)
    n, N = 6, 5
    grads = rng.normal(size=(n, N))
    grads[2] = 0.0                      # a step with no gradient (TD-Leaf's forced results)
    u = rng.uniform(-1, 1, n + 1)
    w0 = rng.normal(size=N)
    w = w0.copy()
    offline_td_lambda_update(w, grads, u, 0.7, 0.05)
    np.testing.assert_allclose(w, offline_td_lambda_reference(w0, grads, u, 0.7, 0.05), atol=1e-12)
    # λ = 1: every step moves towards the outcome (the Monte-Carlo update)
    w1 = w0.copy()
    offline_td_lambda_update(w1, grads, u, 1.0, 0.05)
    np.testing.assert_allclose(w1, w0 + 0.05 * ((u[-1] - u[:-1]) @ grads), atol=1e-12)


@pytest.mark.parametrize("horizon,terminal", [(1, False), (3, False), (4, True), (1, True)])
@pytest.mark.parametrize("lam", [0.0, 0.5, 1.0])
def test_lambda_return_is_the_weighted_sum_of_n_step_returns(horizon, terminal, lam):
    rng = np.random.default_rng(3)
    r, v = rng.normal(size=horizon), rng.normal(size=horizon)
    # the definition: states 0..m with V(0) unused, episode of `horizon` steps (terminal: V = 0 after it)
    values = np.concatenate([[0.0], v[:-1], [0.0 if terminal else v[-1]]])
    rewards = r.copy()
    if terminal:   # the step into the terminal state carries r[-1]; after the last state nothing
        values = np.concatenate([[0.0], v, [0.0]])
        rewards = np.concatenate([r, [0.0]])
    expected = lambda_returns(rewards, values, lam)[0]
    tail = 0.0 if terminal else v[-1]
    got = lambda_return(np.concatenate([r, [0.0]]) if terminal else r,
                        np.concatenate([v, [0.0]]) if terminal else v, lam, tail)
    assert got == pytest.approx(expected, abs=1e-12)


def test_sparse_steps_count_a_weight_listed_twice_twice():
    w = np.zeros(4, np.float32)
    idx = np.array([1, 1, 3], np.int64)
    sparse_td_step(w, idx, 0, 3, 3.0, 1.0 / 3)
    np.testing.assert_allclose(w, [0, 2.0, 0, 1.0], rtol=1e-6)  # each listing takes the step: w1 gets it twice


def test_sparse_tc_step_is_beal_and_smith_temporal_coherence():
    rng = np.random.default_rng(4)
    n = 6
    w, E, A = (np.zeros(n, np.float32) for _ in range(3))
    rw, rE, rA = (np.zeros(n) for _ in range(3))
    for step in range(25):
        active = rng.choice(n, 3, replace=True)   # duplicates included
        target = float(rng.normal() * 3)
        sparse_tc_step(w, E, A, active.astype(np.int64), 0, 3, target, 0.3)
        tc_step_reference(rw, rE, rA, list(active), target, 0.3)
    np.testing.assert_allclose(w, rw, rtol=1e-4, atol=1e-5)
    np.testing.assert_allclose(A, rA, rtol=1e-4)
    # the rates are no longer 1: TC differs from the plain step on the same sequence
    assert np.any(np.abs(np.abs(rE) - rA) > 1e-3)


def test_backward_lambda_episode_is_its_definition():
    rng = np.random.default_rng(5)
    T, F, n = 9, 3, 10
    idx = rng.integers(0, n, (T, F)).astype(np.int64)
    rewards = rng.integers(0, 8, T).astype(np.float64)
    w = rng.normal(size=n).astype(np.float32)
    ref = w.astype(np.float64)
    one = np.zeros(1, np.float32)
    backward_lambda_episode(w, one, one, idx, rewards, 0.5, 0.1, False)
    backward_lambda_reference(ref, [list(r) for r in idx], list(rewards), 0.5, 0.1)
    np.testing.assert_allclose(w, ref, rtol=1e-5, atol=1e-5)


def test_schedules():
    assert schedules.constant(0.3, 10**6) == 0.3
    assert schedules.halflife(0.1, 200, 100) == pytest.approx(0.025)
    assert schedules.halflife(0.1, 10**7, 100, floor=0.01) == 0.01
    assert schedules.halflife(0.1, 500, 0) == 0.1
    assert schedules.exponential(0.1, 200, 0.5, 100) == pytest.approx(schedules.halflife(0.1, 200, 100))
    assert schedules.per_feature(0.1, 32) == pytest.approx(0.1 / 32)


# ---- the games' schedules ------------------------------------------------------------------
def test_backgammon_schedule_is_halflife_with_a_floor():
    from games.backgammon.learner import BackgammonTDLearner
    for halflife in (50, 0):                      # 0: constant, as the checkers learner reads it
        lr = BackgammonTDLearner(hidden=2, alpha=0.2, alpha_halflife=halflife, alpha_min=0.03)
        for g in (0, 1, 37, 50, 120, 10**5):
            assert lr.alpha(g) == schedules.halflife(0.2, g, halflife, floor=0.03)


def test_checkers_schedule_is_halflife_without_a_floor():
    from games.checkers.learner import CheckersTDLearner
    for halflife in (30.0, 0.0):
        lr = CheckersTDLearner(hidden=2, alpha=0.004, alpha_halflife=halflife, tt_bits=4)
        for g in (0, 7, 30, 95, 10**6):
            lr.games = g
            assert lr.alpha() == schedules.halflife(0.004, g, halflife)


def test_torch_learners_schedule_is_exponential():
    from training.td import EligibilityTraceTD, Schedule
    td = EligibilityTraceTD(torch.nn.Linear(2, 1), Schedule(0.1, 0.9, 10, 0.01))
    for e in (0, 5, 10, 333, 10**5):
        td.episodes = e
        assert td.alpha == schedules.exponential(0.1, e, 0.9, 10, 0.01)


# ---- backgammon: online TD(λ) on the 198-H-5 sigmoid MLP -------------------------------------
def _torch_value_and_grads(weights, x):
    """Heads y(x) and the flattened gradient of each head, by autograd, in float64."""
    W1, b1, W2, b2 = (torch.tensor(a, dtype=torch.float64, requires_grad=True) for a in weights)
    h = torch.sigmoid(W1 @ torch.tensor(x, dtype=torch.float64) + b1)
    y = torch.sigmoid(W2 @ h + b2)
    grads = []
    for k in range(y.shape[0]):
        g = torch.autograd.grad(y[k], (W1, b1, W2, b2), retain_graph=True)
        grads.append(torch.cat([t.reshape(-1) for t in g]).numpy())
    return y.detach().numpy(), np.array(grads)


def _split(flat, shapes):
    out, o = [], 0
    for s in shapes:
        n = int(np.prod(s))
        out.append(flat[o:o + n].reshape(s))
        o += n
    return out


def _backgammon_case(seed=0, D=9, H=4, K=5, steps=6):
    rng = np.random.default_rng(seed)
    weights = [rng.uniform(-0.5, 0.5, s).astype(np.float32) for s in ((H, D), (H,), (K, H), (K,))]
    xs = [(rng.random(D) < 0.5) * rng.uniform(0.5, 2.0, D) for _ in range(steps)]
    targets = [rng.random(K) for _ in range(steps)]
    return weights, [x.astype(np.float32) for x in xs], [t.astype(np.float32) for t in targets]


def _reference_online(weights, xs, targets, alpha, lam):
    shapes = [w.shape for w in weights]
    flat = np.concatenate([w.reshape(-1) for w in weights]).astype(np.float64)
    traces = np.zeros((weights[3].shape[0], flat.shape[0]))
    for x, tgt in zip(xs, targets):
        y, grads = _torch_value_and_grads(_split(flat, shapes), x)
        if lam == 0.0:
            td0_step(flat, grads, tgt - y, alpha)
        else:
            online_td_lambda_step(flat, traces, grads, tgt - y, alpha, lam, False)
    return flat


@pytest.mark.parametrize("lam", [0.7, 0.0])
def test_backgammon_td_update_is_online_td_lambda(lam):
    from games.backgammon.kernels import td0_update, td_update
    weights, xs, targets = _backgammon_case()
    W1, b1, W2, b2 = (w.copy() for w in weights)
    H, D, K = W1.shape[0], W1.shape[1], W2.shape[0]
    eW1, eb1 = np.zeros((K, H, D), np.float32), np.zeros((K, H), np.float32)
    eW2, eb2 = np.zeros((K, H), np.float32), np.zeros(K, np.float32)
    alpha = 0.5
    for x, tgt in zip(xs, targets):
        if lam == 0.0:   # the learner's lam = 0 path
            td0_update(W1, b1, W2, b2, x, tgt, alpha)
        else:
            td_update(W1, b1, W2, b2, eW1, eb1, eW2, eb2, x, tgt, alpha, lam)
    got = np.concatenate([a.reshape(-1) for a in (W1, b1, W2, b2)])
    start = np.concatenate([w.reshape(-1) for w in weights])
    assert np.abs(got - start).max() > 1e-2
    np.testing.assert_allclose(got, _reference_online(weights, xs, targets, alpha, lam), rtol=1e-4, atol=2e-6)
    assert not np.allclose(got, _reference_online(weights, xs, targets, alpha, 0.35 if lam else 0.5),
                           rtol=1e-4, atol=2e-6)


# ---- checkers: TD-Leaf(λ), offline at the end of each game -----------------------------------
def test_checkers_td_update_is_offline_td_lambda():
    from games.checkers.learner import numba_td_update
    rng = np.random.default_rng(7)
    D, H, n = 134, 5, 8
    shapes = ((H, D), (H,), (1, H), (1,))
    params = np.concatenate([rng.normal(0, 0.3, s).reshape(-1) for s in shapes]).astype(np.float32)
    sizes = np.array([D, H, 1], np.int64)
    lam, alpha = 0.7, 0.05

    def reference_game(flat, X, sgn, ufix, result, lam):
        u, grads = np.zeros(n + 1), np.zeros((n, flat.shape[0]))
        for t in range(n):
            if sgn[t] == 0.0:     # a forced result: a constant value with no gradient
                u[t] = ufix[t]
                continue
            W0, b0, W1, b1 = (torch.tensor(a, dtype=torch.float64, requires_grad=True) for a in _split(flat, shapes))
            v = torch.tanh(W1 @ torch.tanh(W0 @ torch.tensor(X[t], dtype=torch.float64) + b0) + b1)[0]
            ut = float(sgn[t]) * v
            u[t] = float(ut.detach())
            grads[t] = torch.cat([g.reshape(-1) for g in torch.autograd.grad(ut, (W0, b0, W1, b1))]).numpy()
        u[n] = result
        offline_td_lambda_update(flat, grads, u, lam, alpha)

    got = params.copy()
    ref, other = params.astype(np.float64), params.astype(np.float64)
    for game in range(3):
        X = (rng.random((n, D)) < 0.2).astype(np.float32)
        sgn = rng.choice([1.0, -1.0, 0.0], n, p=[0.45, 0.45, 0.1]).astype(np.float32)
        sgn[0] = 0.0
        ufix = rng.uniform(-1, 1, n).astype(np.float32)
        result = float(rng.choice([-1.0, 0.0, 1.0]))
        numba_td_update(got, sizes, X, sgn, ufix, n, result, lam, alpha)
        reference_game(ref, X, sgn, ufix, result, lam)
        reference_game(other, X, sgn, ufix, result, 0.9)
    assert np.abs(got - params).max() > 1e-3
    np.testing.assert_allclose(got, ref, atol=2e-6)
    assert not np.allclose(got, other, atol=2e-6)


# ---- 2048: TD(0), forward truncated λ-return, backward TD(λ), each with and without TC --------
def _net(patterns):
    from games.g2048.ntuple import NTupleNet
    return NTupleNet(patterns)


def _greedy(W, L, b):
    """The learners' move choice (max r + V(afterstate), ties to the lowest move id), from the game's kernels."""
    from games.g2048.kernels import TABLES, move
    from games.g2048.ntuple import nt_value
    best = None
    for d in range(4):
        a, r = move(np.uint64(b), d, TABLES)
        if a != b:
            v = r + nt_value(W, L, np.uint64(a))
            if best is None or v > best[2]:
                best = (np.uint64(a), float(r), v)
    return best


def _features(L, a, F):
    from games.g2048.ntuple import nt_indices
    idx = np.empty(F, np.int64)
    nt_indices(L, np.uint64(a), idx)
    return idx


def _reference_2048(patterns, games, seed, alpha, lam, horizon, tc, backward):
    """Self-play driven from Python with the game's move, spawn and value kernels; every update is a
    training.td_core primitive. Returns (weights, scores)."""
    from games.g2048.kernels import new_board, rng_state, spawn
    net = _net(patterns)
    W, L = net.kernel_args()
    E, A = np.zeros_like(W), np.zeros_like(W)
    F = net.num_features
    beta = schedules.per_feature(alpha, F)

    def step(idx, target):
        if tc:
            sparse_tc_step(W, E, A, idx, 0, F, target, beta)
        else:
            sparse_td_step(W, idx, 0, F, target, beta)

    st = rng_state(seed)
    scores = []
    for _ in range(games):
        b, score = new_board(st), 0
        window = []           # forward λ: (features, reward into it, V when chosen)
        episode = []          # backward: (features, reward into it)
        prev = None
        while True:
            choice = _greedy(W, L, b)
            if choice is None:
                break
            a, r, v = choice
            idx = _features(L, a, F)
            if backward:
                episode.append((idx, r))
            elif lam == 0.0:
                if prev is not None:
                    step(prev, v)                       # TD(0): towards r' + V(s')
                prev = idx
            else:
                window.append((idx, r, v - r))          # V as the kernel keeps it, (r + V) - r
                if len(window) == horizon + 1:
                    rs = np.array([x[1] for x in window[1:]])
                    vs = np.array([x[2] for x in window[1:]])
                    step(window[0][0], lambda_return(rs, vs, lam, vs[-1]))
                    window.pop(0)
            score += r
            b = spawn(a, st)
        if backward and episode:
            backward_lambda_episode(W, E, A, np.array([e[0] for e in episode]),
                                    np.array([e[1] for e in episode]), lam, beta, tc)
        elif lam == 0.0 and prev is not None:
            step(prev, 0.0)
        while window:                                   # flush: the terminal contributes 0
            rs = np.array([x[1] for x in window[1:]])
            vs = np.array([x[2] for x in window[1:]])
            step(window[0][0], lambda_return(rs, vs, lam, 0.0))
            window.pop(0)
        scores.append(score)
    return W, scores


def _kernel_2048(patterns, games, seed, alpha, lam, horizon, tc, backward):
    from games.g2048.learner import NTupleLearner
    lr = NTupleLearner(patterns, alpha=alpha, lam=lam, horizon=horizon, tc=tc, backward=backward)
    stats = lr.play_episodes(games, seed)
    return lr.net.weights, list(stats.returns)


CASES_2048 = {
    "td0": dict(lam=0.0, tc=False, backward=False),
    "td0-preset": dict(lam=0.0, tc=False, backward=False, patterns="sj2014_4"),
    "td0-tc": dict(lam=0.0, tc=True, backward=False),
    "forward-lambda": dict(lam=0.5, tc=False, backward=False),
    "forward-lambda-tc": dict(lam=0.5, tc=True, backward=False),
    "backward-lambda": dict(lam=0.5, tc=False, backward=True),
    "backward-tc": dict(lam=0.5, tc=True, backward=True, alpha=1.0),
}


@pytest.mark.parametrize("case", list(CASES_2048))
def test_2048_learners_are_the_td_core_rules(case):
    kw = dict(patterns="0123 4567", games=3, seed=11, alpha=0.1, horizon=3)
    kw.update(CASES_2048[case])
    w_kernel, s_kernel = _kernel_2048(**kw)
    w_ref, s_ref = _reference_2048(**kw)
    assert s_kernel == s_ref                     # the same games ...
    assert np.abs(w_kernel).max() > 1.0
    np.testing.assert_array_equal(w_kernel, w_ref)   # ... and the same weights, to the last bit
    other = dict(kw, lam=0.25 if kw["lam"] else 0.0, alpha=kw["alpha"] * (1.0 if kw["lam"] else 0.7))
    w_other, _ = _reference_2048(**other)
    assert not np.allclose(w_kernel, w_other)
