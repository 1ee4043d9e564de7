"""Sparse storage of large float32 tables: exact to the bit, refused when its parts do not fit, and
used by checkpoints and n-tuple model files (which still read the files written whole before)."""
from __future__ import annotations

import json
import zipfile

import numpy as np
import pytest

from engine.checkpoint import load_checkpoint, save_checkpoint
from engine.sparse import SPARSE_MIN_SIZE, most_common_value, pack_sparse, unpack_sparse
from engine.value import ModelFileError


def _table(n: int, fill: float, touched: float, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    a = np.full(n, fill, np.float32)
    idx = rng.choice(n, int(n * touched), replace=False)
    a[idx] = rng.normal(size=idx.size).astype(np.float32)
    return a


@pytest.mark.parametrize("n", [1, 7, 8, 9, 1000, 4099])
@pytest.mark.parametrize("fill", [0.0, 320.0])
def test_round_trip_is_exact_to_the_bit(n, fill):
    a = _table(n, fill, 0.3, seed=n)
    specials = np.array([-0.0, np.inf, -np.inf], np.float32)
    a[: min(n, 3)] = specials[: min(n, 3)]
    if n > 4:
        a.view(np.uint32)[4] = 0x7FC01234                    # a NaN with a payload
    f, mask, values = pack_sparse(a)
    assert f == fill or n < 10
    back = unpack_sparse(mask, values, f, n)
    assert np.array_equal(back.view(np.uint32), a.view(np.uint32))
    assert mask.shape == ((n + 7) // 8,)
    assert values.size == np.count_nonzero(a.view(np.uint32) != np.float32(f).view(np.uint32))


def test_the_fill_is_the_most_common_value_and_finite():
    assert most_common_value(_table(100_000, 7.5, 0.2)) == 7.5
    assert most_common_value(np.full(10, np.nan, np.float32)) == 0.0
    assert most_common_value(np.zeros(0, np.float32)) == 0.0


def test_parts_that_do_not_fit_are_refused():
    a = _table(1000, 0.0, 0.1)
    f, mask, values = pack_sparse(a)
    with pytest.raises(ValueError):
        unpack_sparse(mask, values[:-1], f, 1000)            # a value missing
    with pytest.raises(ValueError):
        unpack_sparse(mask, np.append(values, np.float32(1)), f, 1000)
    with pytest.raises(ValueError):
        unpack_sparse(mask[:-1], values, f, 1000)            # a truncated mask
    bad = mask.copy()
    bad[-1] |= 0x80                                          # 1000 is a multiple of 8: bit 1000 is beyond it
    with pytest.raises(ValueError):
        unpack_sparse(np.append(bad, np.uint8(1)), values, f, 1001)
    with pytest.raises(ValueError):
        unpack_sparse(mask, values.astype(np.float64), f, 1000)


def test_checkpoint_stores_a_large_table_sparse_and_reads_it_back(tmp_path):
    n = SPARSE_MIN_SIZE * 2
    w = _table(n, 0.0, 0.05)
    small = np.arange(10, dtype=np.float32)
    dense = np.random.default_rng(3).normal(size=SPARSE_MIN_SIZE).astype(np.float32)   # nothing to gain
    state = {"weights": w.reshape(2, -1), "small": small, "dense": dense, "moves": 3}
    path = tmp_path / "checkpoint.pt"
    save_checkpoint(str(path), game="2048", encoder="e1", games_played=5, chunks_done=1, config={},
                    learner_state=state)
    names = set(zipfile.ZipFile(path).namelist())
    assert {"a0.mask.npy", "a0.values.npy", "a1.npy", "a2.npy"} <= names and "a0.npy" not in names
    assert path.stat().st_size < w.nbytes / 5 + dense.nbytes + 10_000
    back = load_checkpoint(str(path))["learner"]
    assert back["weights"].shape == (2, n // 2)
    assert np.array_equal(back["weights"].reshape(-1).view(np.uint32), w.view(np.uint32))
    assert np.array_equal(back["small"], small) and np.array_equal(back["dense"], dense)
    assert back["moves"] == 3


def test_a_version_1_checkpoint_with_whole_arrays_still_loads(tmp_path):
    path = tmp_path / "old.pt"
    header = {"format": "tdplay-checkpoint", "version": 1, "game": "2048", "encoder": "e1",
              "games_played": 4, "chunks_done": 1, "config": "{}", "git_revision": "x",
              "learner": {"weights": {"__ndarray__": "a0"}}, "extra": "{}"}
    w = _table(SPARSE_MIN_SIZE, 0.0, 0.01)
    with zipfile.ZipFile(path, "w") as z:
        z.writestr("checkpoint.json", json.dumps(header))
        with z.open("a0.npy", "w", force_zip64=True) as out:
            np.lib.format.write_array(out, w, allow_pickle=False)
    ck = load_checkpoint(str(path), game="2048")
    assert np.array_equal(ck["learner"]["weights"], w) and ck["games_played"] == 4


def test_a_corrupt_sparse_checkpoint_is_refused_in_one_line(tmp_path):
    w = _table(SPARSE_MIN_SIZE, 0.0, 0.05)
    path = tmp_path / "checkpoint.pt"
    save_checkpoint(str(path), game="2048", encoder="e1", games_played=5, chunks_done=1, config={},
                    learner_state={"weights": w})
    src = zipfile.ZipFile(path)
    bad = tmp_path / "bad.pt"
    with zipfile.ZipFile(bad, "w") as z:
        for name in src.namelist():
            data = src.read(name)
            if name == "a0.values.npy":
                data = data[: len(data) - 400]               # values lost: the mask no longer fits them
            z.writestr(name, data)
    with pytest.raises(ModelFileError, match="unreadable or corrupt checkpoint"):
        load_checkpoint(str(bad))


def test_2048_model_files_are_sparse_exact_and_old_whole_files_still_load(tmp_path):
    from games.g2048.model import load_model, save_model
    from games.g2048.ntuple import NTupleNet, parse_patterns
    pats = parse_patterns("0123 4567")
    net = NTupleNet(pats)
    net.weights[:] = _table(net.weights.size, 50.0, 0.1)
    path = tmp_path / "model.npz"
    save_model(str(path), net)
    assert {"weight_mask.npy", "weight_values.npy"} <= set(zipfile.ZipFile(path).namelist())
    assert path.stat().st_size < net.weights.nbytes / 2
    back, meta = load_model(str(path))
    assert meta["fill"] == 50.0
    assert np.array_equal(back.weights.view(np.uint32), net.weights.view(np.uint32))
    old = tmp_path / "old.npz"                                # the layout written before: weights whole
    z = np.load(path)
    np.savez(old, weights=net.weights, meta=z["meta"])
    assert np.array_equal(load_model(str(old))[0].weights, net.weights)


def test_generic_ntuple_model_files_are_sparse_and_old_whole_files_still_load(tmp_path):
    from engine.ntuple import NTupleNetwork, load_network, save_network
    net = NTupleNetwork(9, 3, [[0, 1, 2], [3, 4, 5, 6]])
    net.weights[:] = _table(net.weights.size, 0.0, 0.4)
    path = tmp_path / "m.npz"
    save_network(str(path), net, game="g", encoder="e")
    assert "weights.npy" not in zipfile.ZipFile(path).namelist()
    back, _ = load_network(str(path), game="g")
    assert np.array_equal(back.weights, net.weights)
    old = tmp_path / "old.npz"
    np.savez(old, weights=net.weights, meta=np.load(path)["meta"])
    assert np.array_equal(load_network(str(old))[0].weights, net.weights)


def test_small_pages_turns_numpy_huge_pages_off_inside_the_block_only(monkeypatch):
    from engine import sparse
    if sparse._set_madvise_hugepage is None:
        pytest.skip("this numpy has no huge-page switch")
    monkeypatch.delenv("NUMPY_MADVISE_HUGEPAGE", raising=False)
    before = sparse._set_madvise_hugepage(True)
    try:
        with sparse.small_pages():
            assert sparse._set_madvise_hugepage(False) is False        # it was off inside
        assert sparse._set_madvise_hugepage(True) is True               # and back on after
        monkeypatch.setenv("NUMPY_MADVISE_HUGEPAGE", "1")               # the user's own choice wins
        with sparse.small_pages():
            assert sparse._set_madvise_hugepage(True) is True
    finally:
        sparse._set_madvise_hugepage(before)


@pytest.mark.parametrize("dtype", [np.float32, np.float64, np.float16])
def test_all_finite_finds_any_nan_or_infinity(dtype):
    from engine.sparse import all_finite
    a = np.linspace(-5, 5, 1001).astype(dtype)
    assert all_finite(a) and all_finite(a.reshape(7, 143)) and all_finite(a[::3])
    for bad in (np.nan, np.inf, -np.inf):
        b = a.copy()
        b[517] = bad
        assert not all_finite(b) and not all_finite(b[1::2])


def test_a_2048_learner_resumes_exactly_from_a_sparse_checkpoint(tmp_path):
    """A 6-tuple net (16.7 M weights) with TC: weights and both accumulators go through the sparse
    form; the resumed learner holds the same arrays to the bit and plays on to the same weights."""
    from games.g2048.learner import NTupleLearner
    a = NTupleLearner("012345", alpha=1.0, tc=True, lam=0.5, backward=True)
    a.play_episodes(30, seed=3)
    path = tmp_path / "checkpoint.pt"
    save_checkpoint(str(path), game="2048", encoder=a.encoder_name, games_played=30, chunks_done=1,
                    config={}, learner_state=a.state_dict())
    names = zipfile.ZipFile(path).namelist()
    assert sum(n.endswith(".mask.npy") for n in names) == 3          # weights, E and A
    assert path.stat().st_size < a.net.weights.nbytes
    b = NTupleLearner("012345", alpha=1.0, tc=True, lam=0.5, backward=True)
    b.load_state_dict(load_checkpoint(str(path), game="2048")["learner"])
    for x, y in ((a.net.weights, b.net.weights), (a.E, b.E), (a.A, b.A)):
        assert np.array_equal(x.view(np.uint32), y.view(np.uint32))
    a.play_episodes(10, seed=4)
    b.play_episodes(10, seed=4)
    assert np.array_equal(a.net.weights, b.net.weights)


def test_a_sparse_model_file_with_a_nan_weight_is_refused_in_one_line(tmp_path):
    """The finiteness check of a sparse file looks at the stored weights (the fill is checked apart)."""
    from engine.game import TdplayError
    from engine.ntuple import NTupleNetwork, load_network, save_network
    from games.g2048.model import load_model, save_model
    from games.g2048.ntuple import NTupleNet, parse_patterns
    net = NTupleNet(parse_patterns("0123"))
    net.weights[:] = _table(net.weights.size, 0.0, 0.1)
    net.weights[77] = np.nan
    save_model(str(tmp_path / "m.npz"), net)
    with pytest.raises(TdplayError, match="NaN or infinity"):
        load_model(str(tmp_path / "m.npz"))
    gen = NTupleNetwork(9, 3, [[0, 1, 2]])
    gen.weights[:] = 1.0
    gen.weights[5] = np.inf
    save_network(str(tmp_path / "g.npz"), gen, game="g", encoder="e")
    with pytest.raises(TdplayError, match="finite"):
        load_network(str(tmp_path / "g.npz"))
