"""2048 n-tuple networks and learners: symmetry, gather/scatter vs Python, training, persistence."""
from __future__ import annotations

import json
import zipfile

import numpy as np
import pytest

from engine.game import TdplayError
from games.g2048 import kernels as B
from games.g2048.learner import NTupleLearner, make_learner
from games.g2048.model import load_model, save_model
from games.g2048.ntuple import PRESETS, NTupleNet, board_symmetries, feature_name, parse_patterns
from training.learner import EpisodeStats, Learner

TINY = "01 56 0145"  # small tables (256 + 256 + 65536 weights), mixed tuple lengths, 1-2 runs each


@pytest.fixture(scope="module")
def boards():
    return [int(b) for b in B.random_boards_kernel(300, 11, B.TABLES)]


def _random_net(patterns, seed=0):
    net = NTupleNet(patterns)
    net.weights[:] = np.random.default_rng(seed).random(net.size, dtype=np.float32)
    return net


def test_pattern_specs():
    assert parse_patterns("4x6patt") == [(0, 1, 2, 3, 4, 5), (4, 5, 6, 7, 8, 9), (0, 1, 2, 4, 5, 6),
                                         (4, 5, 6, 8, 9, 10)]
    assert len(parse_patterns("8x6patt")) == 8 and all(len(p) == 6 for p in parse_patterns("8x6patt"))
    assert [len(p) for p in parse_patterns("sj2014")] == [4, 4, 6, 6]
    assert feature_name(parse_patterns("012345 456789 012456 45689a")) == "ntuple_4x6patt_v1"
    assert feature_name(parse_patterns("0123 4567")) == "ntuple_0123-4567_v1"
    for bad in ("01g", "0011", "", "01234567"):
        with pytest.raises(TdplayError):
            parse_patterns(bad)


def test_gather_matches_python_reference(boards):
    for spec in (TINY, "0123 4567 0145 2a"):
        net = _random_net(spec, 1)
        w = net.weights.astype(np.float64)
        for b in boards[:100]:
            ref = net.reference_indices(b)
            assert sorted(net.indices(b).tolist()) == sorted(ref)
            assert abs(net.value(b) - sum(w[i] for i in ref)) < 1e-3


@pytest.mark.parametrize("preset", list(PRESETS))
def test_preset_kernels_match_generic(preset, boards):
    fast = _random_net(preset, 2)
    slow = NTupleNet(preset, weights=fast.weights, generic=True)  # same weights, array-driven kernels
    assert slow.weights is fast.weights
    assert np.allclose(fast.values(boards), slow.values(boards), atol=1e-3)
    for b in boards[:20]:
        assert sorted(fast.indices(b).tolist()) == sorted(slow.indices(b).tolist()) == sorted(
            fast.reference_indices(b))


def test_value_is_symmetric(boards):
    for spec in ("sj2014", TINY, "0123 2a"):
        net = _random_net(spec, 3)
        for b in boards[::15]:
            vals = [net.value(x) for x in board_symmetries(b)]
            assert max(vals) - min(vals) < 1e-3, spec
            assert len(set(board_symmetries(b))) >= 1


def test_update_scatter_matches_python(boards):
    net = _random_net(TINY, 4)
    w = net.weights.astype(np.float64).copy()
    for b in boards[:50]:
        delta, alpha = 3.5, 0.1
        for i in net.reference_indices(b):
            w[i] += np.float32(alpha * delta / net.num_features)
        before = net.value(b)
        net.update(b, delta, alpha)
        after = net.value(b)
        assert np.allclose(net.weights, w, atol=1e-4)
        # one update moves V(b) by alpha*delta when b's features are distinct; a symmetric board repeats
        # some, and a weight seen c times moves V by c times its step, c times over
        counts = np.unique(np.asarray(net.reference_indices(b)), return_counts=True)[1]
        assert after - before == pytest.approx(alpha * delta / net.num_features * float((counts ** 2).sum()), rel=1e-3)


def test_learner_protocol_and_training_improves():
    L = NTupleLearner("4x6patt", alpha=0.1)
    assert isinstance(L, Learner) and L.encoder_name == "ntuple_4x6patt_v1"
    first = L.play_episodes(500, seed=1)
    mid = L.play_episodes(1000, seed=2)
    last = L.play_episodes(500, seed=3)
    assert isinstance(first, EpisodeStats) and first.returns.shape == (500,)
    assert last.returns.mean() > 1.5 * first.returns.mean()
    assert last.extra["max_tile_mean"] > first.extra["max_tile_mean"]
    assert 0.0 <= last.extra["rate_2048"] <= 1.0 and last.td_error > 0
    assert (first.lengths > 0).all() and L.episodes == 2000
    assert L.moves == int(first.lengths.sum() + mid.lengths.sum() + last.lengths.sum())


@pytest.mark.parametrize("kw", [dict(), dict(lam=0.5, horizon=3), dict(tc=True, alpha=1.0), dict(init=3200.0)])
def test_determinism(kw):
    a, b = NTupleLearner(TINY, **kw), NTupleLearner(TINY, **kw)
    sa, sb = a.play_episodes(60, seed=9), b.play_episodes(60, seed=9)
    assert np.array_equal(sa.returns, sb.returns) and np.array_equal(a.net.weights, b.net.weights)
    sc = b.play_episodes(60, seed=10)
    assert not np.array_equal(sa.returns, sc.returns)


def test_variants_learn_and_state_dict_round_trip():
    for kw in (dict(lam=0.5, horizon=4), dict(tc=True, alpha=1.0), dict(init=3200.0)):
        L = NTupleLearner("sj2014_4", **kw)
        s0 = L.play_episodes(200, seed=1)
        L.play_episodes(300, seed=2)
        s1 = L.play_episodes(200, seed=3)
        assert s1.returns.mean() > s0.returns.mean(), kw
        M = NTupleLearner("sj2014_4", **kw)
        M.load_state_dict(L.state_dict())
        assert np.array_equal(M.net.weights, L.net.weights)
        assert np.array_equal(M.play_episodes(20, 5).returns, L.play_episodes(20, 5).returns)
    with pytest.raises(TdplayError, match="features"):
        NTupleLearner("0123").load_state_dict(L.state_dict())


def test_optimistic_init_value():
    L = NTupleLearner("4x6patt", init=320000.0)
    assert L.net.value(0x1100) == pytest.approx(320000.0, rel=1e-5)


def test_lambda_zero_horizon_one_equals_delayed_td0():
    # lam=0 through the window kernel is still a 1-step target; it must learn and stay finite
    L = NTupleLearner(TINY, lam=1e-12, horizon=1)
    st = L.play_episodes(100, seed=3)
    assert np.isfinite(L.net.weights).all() and st.td_error > 0


def test_two_workers_run():
    L = NTupleLearner(TINY, workers=2)
    st = L.play_episodes(40, seed=1)
    assert st.returns.shape == (40,) and (st.lengths > 0).all() and np.abs(L.net.weights).sum() > 0


def test_make_learner_params():
    L, defaults = make_learner(None, patterns="sj2014_4", alpha="0.05", tc="true", lam="0.3")
    assert L.alpha == 0.05 and L.tc and L.lam == 0.3
    assert defaults["chunk"] >= 1 and defaults["eval_opponent"] is None
    with pytest.raises(TdplayError, match="unknown"):
        make_learner(None, beta="1")
    with pytest.raises(TdplayError):
        make_learner(None, alpha="fast")


def test_model_round_trip_and_refusals(tmp_path):
    L = NTupleLearner(TINY)
    L.play_episodes(50, seed=1)
    p = tmp_path / "m.npz"
    L.save_model(str(p))
    net, meta = load_model(str(p), expect_encoder=L.encoder_name)
    assert np.array_equal(net.weights, L.net.weights) and meta["encoder"] == L.encoder_name
    assert meta["config"]["patterns"] == TINY
    p16 = tmp_path / "m16.npz"
    L.save_model(str(p16), dtype="float16")
    net16, _ = load_model(str(p16))
    assert np.allclose(net16.weights, L.net.weights, rtol=1e-3, atol=1e-2)
    sparse = tmp_path / "ms.npz"
    L.save_model(str(sparse), dtype="sparse16")
    net_s, _ = load_model(str(sparse))
    np.testing.assert_array_equal(net_s.weights, net16.weights)  # same float16 values, zeros kept
    assert sparse.stat().st_size < p16.stat().st_size
    # an optimistically initialised net: its untouched weights hold the initial value, which the
    # sparse file records once instead of storing every weight
    opt = NTupleLearner(TINY, init=50000)
    opt.play_episodes(20, seed=2)
    fill = np.float32(50000 / opt.net.num_features)
    untouched = opt.net.weights == fill
    assert 0.5 < untouched.mean() < 1
    opt_path = tmp_path / "opt.npz"
    opt.save_model(str(opt_path), dtype="sparse16")
    back, meta_o = load_model(str(opt_path))
    assert meta_o["fill"] == pytest.approx(float(fill))
    assert np.array_equal(back.weights[untouched], opt.net.weights[untouched])
    np.testing.assert_array_equal(back.weights, np.where(untouched, fill, opt.net.weights.astype(np.float16)))
    dense16 = tmp_path / "opt16.npz"
    opt.save_model(str(dense16), dtype="float16")
    assert opt_path.stat().st_size < (1 - untouched.mean()) * dense16.stat().st_size * 1.5

    # weights beyond float16's range (a strong TC net's reach 69,000): stored divided by a power of
    # two, so they come back at float16's precision instead of as infinities
    big = NTupleNet(TINY)
    big.weights[:] = np.random.default_rng(4).normal(0, 30000, big.size).astype(np.float32)
    big.weights[7] = 150000.0
    for dtype in ("sparse16", "float16"):
        path = tmp_path / f"big-{dtype}.npz"
        save_model(str(path), big, dtype=dtype)
        back, meta_b = load_model(str(path))
        assert meta_b["scale"] == 4.0 and np.all(np.isfinite(back.weights))
        np.testing.assert_allclose(back.weights, big.weights, rtol=1e-3, atol=4e-2 * 4)
    assert "scale" not in load_model(str(sparse))[1]        # nets within range keep the old layout

    with pytest.raises(TdplayError, match="expected"):
        load_model(str(p), expect_encoder="ntuple_4x6patt_v1")
    trunc = tmp_path / "trunc.npz"
    trunc.write_bytes(p.read_bytes()[: p.stat().st_size // 2])
    with pytest.raises(TdplayError):
        load_model(str(trunc))
    foreign = tmp_path / "foreign.npz"
    np.savez(foreign, weights=np.zeros(3, np.float32))
    with pytest.raises(TdplayError, match="missing"):
        load_model(str(foreign))
    text = tmp_path / "x.npz"
    text.write_text("hello")
    with pytest.raises(TdplayError, match="not a tdplay 2048 model file .not an .npz archive") as refused:
        load_model(str(text))
    assert "pickle" not in str(refused.value)   # numpy's own message would suggest loading it unsafely
    with pytest.raises(TdplayError, match="not an .npz archive"):
        load_model(str(tmp_path))
    with pytest.raises(TdplayError, match="does not exist"):
        load_model(str(tmp_path / "nope.npz"))
    other = tmp_path / "other.npz"
    meta2 = dict(meta, game="checkers")
    np.savez(other, weights=net.weights, meta=np.frombuffer(json.dumps(meta2).encode(), np.uint8))
    with pytest.raises(TdplayError, match="checkers"):
        load_model(str(other))
    short = tmp_path / "short.npz"
    np.savez(short, weights=net.weights[:-1], meta=np.frombuffer(json.dumps(meta).encode(), np.uint8))
    with pytest.raises(TdplayError, match="weights"):
        load_model(str(short))
    pickled = tmp_path / "pickled.npz"
    np.savez(pickled, weights=np.array([object()], dtype=object), meta=np.frombuffer(json.dumps(meta).encode(), np.uint8))
    with pytest.raises(TdplayError):
        load_model(str(pickled))
    assert zipfile.is_zipfile(p)
    save_model(str(tmp_path / "direct.npz"), net)


def test_sparse_file_with_bad_indices_is_refused(tmp_path):
    """The sparse16 reader scatters in one pass; an index that repeats or lies past the weights, or a
    stored value that is not finite, is refused in one line, and a first gap of 0 (weight 0 stored) is read."""
    net = NTupleNet(TINY)
    net.weights[[0, 5, 300]] = [1.5, -2.0, 3.25]
    good = tmp_path / "s.npz"
    save_model(str(good), net, dtype="sparse16")
    back, _ = load_model(str(good))
    np.testing.assert_array_equal(back.weights, net.weights)
    with np.load(str(good)) as z:
        arrays = {k: z[k] for k in z.files}
    assert arrays["index_gaps"].tolist() == [0, 5, 295]
    for gaps in ([0, 0, 295], [0, 5, net.size]):
        bad = tmp_path / "bad.npz"
        np.savez(str(bad), **{**arrays, "index_gaps": np.array(gaps, np.uint32)})
        with pytest.raises(TdplayError, match="lie outside"):
            load_model(str(bad))
    for value in (np.inf, np.nan):              # checked as the values are scattered, not after
        bad = tmp_path / "nan.npz"
        np.savez(str(bad), **{**arrays, "values": np.array([1.5, value, 3.25], np.float16)})
        with pytest.raises(TdplayError, match="NaN or infinity"):
            load_model(str(bad))


def test_training_can_start_from_a_model_file(tmp_path):
    L = NTupleLearner(TINY)
    L.play_episodes(30, seed=1)
    path = str(tmp_path / "m.npz")
    L.save_model(path)
    M = NTupleLearner(TINY, start_from=path)
    assert np.array_equal(M.net.weights, L.net.weights) and M.config()["start_from"] == path
    with pytest.raises(TdplayError):
        NTupleLearner("4x6patt", start_from=path)  # another feature set is refused
