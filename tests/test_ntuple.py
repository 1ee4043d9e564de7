"""The general n-tuple network (engine.ntuple) and its learner (training.ntuple_learner): layout and
symmetries against plain Python, 2048's fast kernels against the general ones, and the learner against
the rules of training.td_core update by update on tic-tac-toe."""
from __future__ import annotations

import numpy as np
import pytest

from engine.game import TdplayError
from engine.ntuple import (NTupleAgent, NTupleNetwork, apply_symmetry, load_network, nt_indices_batch,
                           parse_tuples, save_network, square_symmetries, tuples_text)
from toygames import TTT_BOARD, NTupleTicTacToe, TicTacToe, ttt_encode, ttt_expand
from training.td_core import (backward_lambda_episode, backward_lambda_reference, sparse_tc_step,
                              sparse_td_step)

OTHELLO_LIKE = [[0, 1, 2, 3, 4, 5, 6, 7], [0, 1, 8, 9, 10, 17, 18], [9, 18, 27, 36, 45, 54], [1, 9, 17, 25]]


# ---- the network ----------------------------------------------------------------------------
def test_square_symmetries_are_the_dihedral_group():
    for size in (3, 4, 8):
        gs = square_symmetries(size)
        assert len(gs) == 8 and gs[0] == list(range(size * size)) and len({tuple(g) for g in gs}) == 8
        board = np.arange(size * size).reshape(size, size)
        images = {tuple(apply_symmetry(board.reshape(-1), g)) for g in gs}
        want = {tuple(np.rot90(b, k).reshape(-1)) for b in (board, board.T) for k in range(4)}
        assert images == want


def test_bad_networks_are_refused():
    with pytest.raises(TdplayError, match="identity"):
        NTupleNetwork(9, 3, [[0, 1]], square_symmetries(3)[1:])
    with pytest.raises(TdplayError, match="group"):
        NTupleNetwork(9, 3, [[0, 1]], square_symmetries(3)[:3])
    with pytest.raises(TdplayError, match="permutation"):
        NTupleNetwork(4, 3, [[0, 1]], [[0, 1, 2, 3], [0, 0, 2, 3]])
    for bad in ([[0, 0]], [[9]], [[]], []):
        with pytest.raises(TdplayError):
            NTupleNetwork(9, 3, bad)
    with pytest.raises(TdplayError, match="weights"):
        NTupleNetwork(9, 3, [[0, 1]], weights=np.zeros(8, np.float32))
    assert parse_tuples("0,1,2 3,4/5,6") == [[0, 1, 2], [3, 4], [5, 6]]
    assert parse_tuples("lines", {"lines": [[0, 1]]}) == [[0, 1]]
    assert parse_tuples(tuples_text(OTHELLO_LIKE)) == OTHELLO_LIKE
    with pytest.raises(TdplayError, match="integers"):
        parse_tuples("0,x")


def _random_net(n_cells, n_values, tuples, syms, seed=0):
    net = NTupleNetwork(n_cells, n_values, tuples, syms)
    net.weights[:] = np.random.default_rng(seed).normal(size=net.size).astype(np.float32)
    return net


def test_layout_indices_and_value_against_python():
    net = _random_net(64, 3, OTHELLO_LIKE, square_symmetries(8), 1)
    P, G = len(OTHELLO_LIKE), 8
    assert net.num_features == P * G and net.size == sum(3 ** len(t) for t in OTHELLO_LIKE)
    assert net.offsets == [0, 3 ** 8, 3 ** 8 + 3 ** 7, 3 ** 8 + 3 ** 7 + 3 ** 6]
    # feature f = k*P + p reads tuple p through symmetry k
    assert net.feature_cells()[3 * P + 2] == [square_symmetries(8)[3][c] for c in OTHELLO_LIKE[2]]
    rng = np.random.default_rng(2)
    boards = rng.integers(0, 3, (200, 64)).astype(np.int8)
    w = net.weights.astype(np.float64)
    batch = nt_indices_batch(net.layout(), boards)
    for b, row in zip(boards, batch):
        ref = net.reference_indices(b)
        assert row.tolist() == ref == net.indices(b).tolist()
        v = 0.0
        for i in ref:              # float64, in feature order: the sparse rules' order, to the bit
            v += w[i]
        assert net.value(b) == v
    np.testing.assert_array_equal(net.values(boards), [net.value(b) for b in boards])
    # the index of a tuple's feature: sum(value_i * V**i) in the order written
    b = np.zeros(64, np.int8)
    b[[0, 1, 2]] = [2, 1, 2]
    assert net.indices(b)[0] == 2 + 1 * 3 + 2 * 9


def test_value_is_symmetric_and_update_moves_v_by_alpha_delta():
    net = _random_net(64, 3, OTHELLO_LIKE, square_symmetries(8), 3)
    rng = np.random.default_rng(4)
    for b in rng.integers(0, 3, (30, 64)).astype(np.int8):
        vals = [net.value(apply_symmetry(b, g)) for g in square_symmetries(8)]
        assert max(vals) - min(vals) < 1e-9
    small = NTupleNetwork(9, 3, [[0, 1, 2], [4]], square_symmetries(3))
    b = np.array([1, 2, 0, 0, 1, 0, 2, 0, 0], np.int8)
    small.update(b, 2.0, 0.5)
    ref = small.reference_indices(b)
    step = 2.0 * 0.5 / small.num_features
    # a weight listed k times gains k steps and is counted k times ([4]'s 8 images are one weight)
    assert small.value(b) == pytest.approx(sum(ref.count(i) * step for i in ref), rel=1e-6)
    assert ref.count(small.offsets[1] + 1) == 8          # the centre holds 1
    distinct = NTupleNetwork(9, 3, [[0, 1, 2]])
    distinct.update(b, 2.0, 0.5)
    assert distinct.value(b) == pytest.approx(1.0, rel=1e-6)   # distinct features: V moves by alpha*delta


def test_model_file_round_trip_and_refusals(tmp_path):
    net = _random_net(64, 3, OTHELLO_LIKE, square_symmetries(8), 5)
    p = tmp_path / "m.npz"
    save_network(str(p), net, game="toy", encoder="ntuple_toy_v1", config={"alpha": 0.1})
    back, meta = load_network(str(p), game="toy", expect_encoder="ntuple_toy_v1")
    np.testing.assert_array_equal(back.weights, net.weights)
    assert back.describe() == net.describe() and meta["config"] == {"alpha": 0.1}
    with pytest.raises(TdplayError, match="not other"):
        load_network(str(p), game="other")
    with pytest.raises(TdplayError, match="expected"):
        load_network(str(p), expect_encoder="x")
    trunc = tmp_path / "t.npz"
    trunc.write_bytes(p.read_bytes()[:100])
    with pytest.raises(TdplayError):
        load_network(str(trunc))
    with pytest.raises(TdplayError):
        load_network(str(tmp_path / "missing.npz"))
    foreign = tmp_path / "f.npz"
    np.savez(foreign, weights=np.zeros(3, np.float32))
    with pytest.raises(TdplayError):
        load_network(str(foreign))


# ---- 2048's fast kernels are the general network ---------------------------------------------
@pytest.fixture(scope="module")
def boards_2048():
    from games.g2048 import kernels as B
    return [int(b) for b in B.random_boards_kernel(300, 5, B.TABLES)]


def test_2048_layout_is_the_general_layout():
    from games.g2048.ntuple import PRESETS, NTupleNet, expand, symmetries
    assert symmetries() == square_symmetries(4)
    for name in PRESETS:
        net = NTupleNet(name)
        gen = net.general()
        assert gen.weights is net.weights and gen.size == net.size and gen.num_features == net.num_features
        assert gen.offsets == expand(net.patterns)[4].tolist()


@pytest.mark.parametrize("preset", ["4x6patt", "8x6patt"])
def test_2048_gather_and_update_equal_the_general_kernels(preset, boards_2048):
    from games.g2048 import _preset_kernels as pk
    from games.g2048.learner import _learn_tc_at, _sum_at
    from games.g2048.ntuple import PRESET_IDS, NTupleNet, nt_indices, nt_value, unpack_cells
    fast = NTupleNet(preset)
    # random weights, a block of 2^20 repeated (random over the whole 0.5-1 G table costs seconds)
    block = np.random.default_rng(6).random(1 << 20, dtype=np.float32) - np.float32(0.5)
    fast.weights.reshape(-1, 1 << 20)[:] = block
    gen = NTupleNetwork(16, 16, fast.patterns, square_symmetries(4), weights=fast.weights.copy())
    W, L = fast.kernel_args()
    G, GL = gen.kernel_args()
    F = fast.num_features
    learn_at = getattr(pk, f"learn_at{PRESET_IDS[preset]}")
    rng = np.random.default_rng(7)
    E1, A1, E2, A2 = (np.zeros(fast.size, np.float32) for _ in range(4))
    buf = np.empty(F, np.int64)
    for u, b in enumerate(boards_2048):
        cells = unpack_cells(b)
        nt_indices(L, np.uint64(b), buf)
        gi = gen.indices(cells)
        np.testing.assert_array_equal(buf, gi)                       # the same features, in order
        assert _sum_at(W, buf, 0, F) == gen.value(cells)             # the learners' sum: to the bit
        assert nt_value(W, L, np.uint64(b)) == pytest.approx(gen.value(cells), rel=1e-12, abs=1e-9)
        target, scale = float(rng.normal() * 50), 0.1 / F
        if u % 2:   # the preset's plain step against td_core's, then the TC step against td_core's
            learn_at(W, buf, 0, F, target, scale)
            sparse_td_step(G, gi, 0, F, target, scale)
        else:
            _learn_tc_at(W, E1, A1, buf, 0, F, target, scale)
            sparse_tc_step(G, E2, A2, gi, 0, F, target, scale)
        np.testing.assert_array_equal(W[buf], G[buf])                # update by update, bit for bit
    for x, y in ((W, G), (E1, E2), (A1, A2)):                        # and nothing else moved (bit for bit)
        assert np.array_equal(x.view(np.uint32), y.view(np.uint32))
    assert len(boards_2048) >= 300


# ---- the two-player rules of the TD core -------------------------------------------------------
def test_backward_lambda_with_a_final_reward_and_gamma_minus_one():
    rng = np.random.default_rng(8)
    T, F, n = 7, 3, 10
    idx = rng.integers(0, n, (T, F)).astype(np.int64)
    rewards = np.zeros(T)
    w = rng.normal(size=n).astype(np.float32)
    ref = w.astype(np.float64)
    one = np.zeros(1, np.float32)
    backward_lambda_episode(w, one, one, idx, rewards, 0.6, 0.1, False, 1.0, -1.0)
    backward_lambda_reference(ref, [list(r) for r in idx], list(rewards), 0.6, 0.1, final=1.0, gamma=-1.0)
    np.testing.assert_allclose(w, ref, rtol=1e-5, atol=1e-5)
    # by hand, T=2, λ=0: a_1 towards the final reward, a_0 towards minus V(a_1) after its update
    w2 = np.zeros(2)
    backward_lambda_reference(w2, [[0], [1]], [0.0, 0.0], 0.0, 0.5, final=1.0, gamma=-1.0)
    assert w2[1] == 0.5 and w2[0] == -0.25


# ---- the learner on tic-tac-toe ----------------------------------------------------------------
def test_the_expand_kernel_is_the_game_protocol():
    game = TicTacToe()
    rng = np.random.default_rng(9)
    kids = np.zeros((9, 9), np.int8)
    rew, done = np.zeros(9), np.zeros(9, np.bool_)
    for _ in range(40):
        s = game.new_initial_state()
        while game.current_player(s) >= 0:
            n = ttt_expand(ttt_encode(s), kids, rew, done)
            moves = game.legal_moves(s)
            assert n == len(moves)
            for j, m in enumerate(moves):
                a = game.afterstate(s, m)
                over = game.current_player(a) < 0
                assert done[j] == over
                if over:
                    assert rew[j] == game.outcome(a).returns[game.current_player(s)]
                else:
                    np.testing.assert_array_equal(kids[j], ttt_encode(a))
            s = game.afterstate(s, moves[int(rng.integers(len(moves)))])


CASES = {
    "td0": dict(),
    "td0-tc": dict(tc=True, alpha=1.0),
    "forward-lambda": dict(lam=0.5, horizon=3),
    "forward-lambda-tc": dict(lam=0.7, horizon=2, tc=True, alpha=1.0),
    "backward-lambda": dict(lam=0.5, backward=True),
    "backward-tc": dict(lam=0.5, backward=True, tc=True, alpha=1.0),
}


@pytest.mark.parametrize("case", list(CASES))
def test_the_learner_kernel_is_the_td_core_rules_through_the_game_protocol(case):
    from training.ntuple_learner import NTupleTDLearner, reference_selfplay
    game = NTupleTicTacToe()
    kw = dict(alpha=0.2, epsilon=0.3)
    kw.update(CASES[case])
    fast, slow, other = (NTupleTDLearner(game, **kw) for _ in range(3))
    for chunk, seed in enumerate((3, 4)):
        st = fast.play_episodes(40, seed)
        ret = reference_selfplay(game, TTT_BOARD, slow.net, slow.E, slow.A, 40, seed, slow.alpha, slow.lam,
                                 slow.horizon, slow.backward, slow.tc, slow.epsilon)
        assert st.returns.tolist() == ret                           # the same games ...
        np.testing.assert_array_equal(fast.net.weights, slow.net.weights)   # ... and weights, to the bit
    assert np.abs(fast.net.weights).max() > 0.05 and fast.episodes == 80
    # the comparison can fail: another λ (or step size) gives other weights
    alt = dict(lam=0.25 if other.lam else 0.0, alpha=other.alpha * (1.0 if other.lam else 0.7))
    reference_selfplay(game, TTT_BOARD, other.net, other.E, other.A, 40, 3, alt["alpha"], alt["lam"],
                       other.horizon, other.backward, other.tc, other.epsilon)
    assert not np.array_equal(other.net.weights, slow.net.weights)


def test_the_learner_learns_tic_tac_toe_and_plays_as_an_agent(tmp_path):
    from training.ntuple_learner import make_learner
    game = NTupleTicTacToe()
    lr, defaults = make_learner(game, alpha="0.1", lam="0.5", backward="true", epsilon="0.2")
    assert lr.lam == 0.5 and lr.backward and defaults["eval_opponent"] == "random"
    lr.play_episodes(20000, 1)
    greedy = lr.__class__(game, alpha=0.1, epsilon=0.0, board=TTT_BOARD)
    greedy.net.weights[:] = lr.net.weights
    assert greedy.play_episodes(1, 2).returns[0] == 0.0     # perfect self-play draws
    agent = lr.make_agent()
    rng = np.random.default_rng(3)
    lost = 0
    for g in range(60):       # against a random opponent, from both seats: never lose
        seat = g % 2
        agent.reset(game, seat, rng)
        s = game.new_initial_state()
        while game.current_player(s) >= 0:
            moves = game.legal_moves(s)
            m = agent.act(s) if game.current_player(s) == seat else moves[int(rng.integers(len(moves)))]
            s = game.afterstate(s, m)
        lost += game.outcome(s).returns[seat] < 0
    assert lost <= 2
    path = tmp_path / "ttt.npz"
    lr.save_model(str(path))
    net, meta = load_network(str(path), game=game.name, expect_encoder=lr.encoder_name)
    np.testing.assert_array_equal(net.weights, lr.net.weights)
    replay = NTupleAgent(net, ttt_encode)
    replay.reset(game, 0, rng)
    assert replay.act(game.new_initial_state()) == agent.act(game.new_initial_state())


def test_learner_settings_state_and_refusals():
    from training.ntuple_learner import NTupleTDLearner, make_learner
    game = NTupleTicTacToe()
    a, _ = make_learner(game, tuples="lines", tc="true", alpha="1.0")
    assert a.net.tuples == [[0, 1, 2], [3, 4, 5], [0, 4, 8]] and a.config()["tuples"] == "0,1,2 3,4,5 0,4,8"
    a.play_episodes(30, 1)
    b, _ = make_learner(game, tuples="lines", tc="true", alpha="1.0")
    b.load_state_dict(a.state_dict())
    np.testing.assert_array_equal(a.play_episodes(20, 2).returns, b.play_episodes(20, 2).returns)
    np.testing.assert_array_equal(a.net.weights, b.net.weights)
    with pytest.raises(TdplayError, match="features"):
        NTupleTDLearner(game).load_state_dict(a.state_dict())
    with pytest.raises(TdplayError, match="unknown"):
        make_learner(game, beta="1")
    with pytest.raises(TdplayError, match="no n-tuple board"):
        make_learner(TicTacToe())
    with pytest.raises(TdplayError):
        NTupleTDLearner(game, lam=2.0)


def test_a_board_brings_its_own_learner_and_run_defaults():
    """``NTupleBoard.settings`` / ``train``: the game's recipe is what ``tdplay train GAME`` trains;
    ``--set`` and the command line still override it."""
    import dataclasses

    from training.ntuple_learner import make_learner
    board = dataclasses.replace(TTT_BOARD, settings={"alpha": 0.05, "lam": 0.5}, train={"games": 123})

    class Tuned(NTupleTicTacToe):
        def ntuple_board(self):
            return board

    learner, run = make_learner(Tuned())
    assert (learner.alpha, learner.lam, run["games"]) == (0.05, 0.5, 123)
    learner, run = make_learner(Tuned(), alpha="0.2")
    assert (learner.alpha, learner.lam) == (0.2, 0.5)
    plain, run = make_learner(NTupleTicTacToe())
    assert plain.alpha != 0.05 and run["games"] != 123
    from training.learner import learner_settings
    shown = {k: d for k, d, _ in learner_settings(make_learner, Tuned())[0]}
    assert shown["alpha"] == 0.05 and shown["lam"] == 0.5 and shown["tc"] is False


def test_selfplay_entry_is_made_once_for_a_module_kernel_only():
    """(The learner's kernel, now run through the entry, is checked against the Python reference above.)"""
    from numba import njit

    from training.ntuple_learner import selfplay_entry

    assert selfplay_entry(ttt_expand) is selfplay_entry(ttt_expand) is not None
    local = njit(lambda cells, kids, rewards, done: 0)
    assert selfplay_entry(local) is None            # not a module-level kernel: the plain call is used


@pytest.mark.slow
def test_selfplay_runs_through_a_cached_entry_that_a_new_process_loads(tmp_path):
    """A kernel handed a numba function from Python is typed by that object, new in each process, so numba
    never finds it in its cache; the learner's generated entry names the expand through its module."""
    import os
    import subprocess
    import sys

    here = os.path.dirname(os.path.abspath(__file__))
    code = ("from toygames import NTupleTicTacToe, TTT_BOARD\n"
            "from training.ntuple_learner import NTupleTDLearner, selfplay_entry\n"
            "lr = NTupleTDLearner(NTupleTicTacToe(), board=TTT_BOARD)\n"
            "lr.play_episodes(3, 1)\n"
            "s = selfplay_entry(TTT_BOARD.expand).stats\n"
            "print(sum(s.cache_hits.values()), sum(s.cache_misses.values()))\n")
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path), PYTHONPATH=os.pathsep.join([here, os.path.dirname(here)]))
    runs = [subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=300)
            for _ in range(2)]
    assert all(r.returncode == 0 for r in runs), runs[0].stderr[-2000:] + runs[1].stderr[-2000:]
    first, second = (r.stdout.split() for r in runs)
    assert first == ["0", "1"] and second == ["1", "0"]  # compiled (and saved) once, then loaded from the cache
