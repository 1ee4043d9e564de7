"""The packed 2048 model format (``dtype="packed"``, how the multi-stage shipped net is stored): every
weight within half a step of the original, rebuilt exactly as a slow reference rounds it (each stage
against the stage rebuilt before it), later stages stored only where they differ, values large and
small, negative and zero, a one-stage net, the command line, and damaged files refused in one line."""
from __future__ import annotations

import os
import subprocess
import sys

import numpy as np
import pytest

from engine.game import TdplayError
from games.g2048.model import load_model, save_model
from games.g2048.ntuple import NTupleNet

PATS = "0123 0145"
ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def _reference(tables: np.ndarray, fill: float, step: float) -> np.ndarray:
    """What a packed file must rebuild, weight by weight, in plain Python floats (float32 sums)."""
    out = np.empty_like(tables)
    for r in range(tables.shape[0]):
        for i in range(tables.shape[1]):
            parent = np.float32(fill) if r == 0 else out[r - 1, i]
            original_parent = np.float32(fill) if r == 0 else tables[r - 1, i]
            if tables[r, i] == original_parent:
                out[r, i] = parent
            else:
                n = int(np.rint((float(tables[r, i]) - float(parent)) / step))
                out[r, i] = np.float32(parent + np.float32(n * step))
    return out


def _staged_net(seed: int) -> NTupleNet:
    rng = np.random.default_rng(seed)
    net = NTupleNet(PATS, np.zeros((3, NTupleNet(PATS).size), np.float32), stages=(256, 512))
    w = net.weights
    touched = rng.random(w.shape[1]) < 0.4
    w[0, touched] = rng.lognormal(5, 2, touched.sum()) * rng.choice([-1, 1], touched.sum())
    w[0, :5] = [0.0, 3.0, -3.0, 150000.0, -0.4]        # zero, tiny, beyond float16, below half a step
    for r in (1, 2):                                  # promoted copies, trained in places
        w[r] = w[r - 1]
        moved = rng.random(w.shape[1]) < 0.3
        w[r, moved] += rng.normal(0, 80, moved.sum()).astype(np.float32)
    net.stage_ready[:] = True
    return net


@pytest.mark.parametrize("step", [1.0, 4.0, 0.25])
def test_packed_rebuilds_the_reference_rounding(tmp_path, step):
    net = _staged_net(1)
    path = str(tmp_path / "m.npz")
    save_model(path, net, dtype="packed", step=step)
    back, meta = load_model(path)
    assert meta["dtype"] == "packed" and meta["step"] == step and meta["stage_tables"] == 3
    assert back.stages == (256, 512) and back.weights.shape == net.weights.shape
    np.testing.assert_array_equal(back.weights, _reference(net.weights, 0.0, step))
    assert np.abs(back.weights - net.weights).max() <= step / 2 * (1 + 1e-6) + 150000 * 2 ** -23
    # where a later stage equals its parent, it still does
    same = net.weights[2] == net.weights[1]
    np.testing.assert_array_equal(back.weights[2][same], back.weights[1][same])


def test_packed_is_smaller_than_sparse16_and_stores_stages_as_differences(tmp_path):
    net = _staged_net(2)
    packed, sparse = tmp_path / "p.npz", tmp_path / "s.npz"
    save_model(str(packed), net, dtype="packed", step=4.0)
    save_model(str(sparse), net, dtype="sparse16")
    assert packed.stat().st_size < 0.7 * sparse.stat().st_size
    with np.load(packed) as z:
        stored = sum(int(np.unpackbits(m).sum()) for m in z["masks"])
        assert z["classes"].size == stored
        expected = np.count_nonzero(net.weights[0]) + sum(
            np.count_nonzero(net.weights[r] != net.weights[r - 1]) for r in (1, 2))
        assert stored == expected


def test_packed_one_stage_net_with_a_fill_value(tmp_path):
    net = NTupleNet(PATS)
    rng = np.random.default_rng(3)
    net.weights[:] = 1234.5                           # an optimistic initial value most weights keep
    moved = rng.random(net.size) < 0.2
    net.weights[moved] = rng.normal(0, 3000, moved.sum())
    path = str(tmp_path / "one.npz")
    save_model(path, net, dtype="packed", step=2.0)
    back, meta = load_model(path)
    assert meta["fill"] == 1234.5 and not back.stages
    np.testing.assert_array_equal(back.weights, _reference(net.weights[None], 1234.5, 2.0)[0])
    assert np.all(back.weights[~moved] == np.float32(1234.5))


def test_packed_bad_step_and_damaged_files(tmp_path):
    net = _staged_net(4)
    with pytest.raises(TdplayError, match="step"):
        save_model(str(tmp_path / "x.npz"), net, dtype="packed", step=0)
    good = tmp_path / "good.npz"
    save_model(str(good), net, dtype="packed", step=4.0)
    with np.load(good) as z:
        arrays = {k: z[k] for k in z.files}
    for name, damage in (("classes", lambda a: a[:-10]), ("low_bits", lambda a: a[:-3]),
                         ("low_bits", lambda a: np.concatenate([a, a[:5]])), ("masks", lambda a: a[:2]),
                         ("masks", lambda a: a[:, :-1])):
        bad = dict(arrays, **{name: damage(arrays[name])})
        path = tmp_path / "bad.npz"
        with open(path, "wb") as f:
            np.savez_compressed(f, **bad)
        with pytest.raises(TdplayError) as e:
            load_model(str(path))
        assert "\n" not in str(e.value) and str(path) in str(e.value)
    data = good.read_bytes()
    (tmp_path / "cut.npz").write_bytes(data[: len(data) // 2])
    with pytest.raises(TdplayError):
        load_model(str(tmp_path / "cut.npz"))


def test_convert_command_writes_packed(tmp_path):
    net = _staged_net(5)
    src, out = tmp_path / "f32.npz", tmp_path / "packed.npz"
    save_model(str(src), net)
    r = subprocess.run([sys.executable, "-m", "scripts.cli", "convert", "2048", str(src), str(out), "--dtype", "packed",
                        "--step", "4"], cwd=ROOT, capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    back, meta = load_model(str(out))
    assert meta["step"] == 4.0 and np.abs(back.weights - net.weights).max() <= 2.0 + 1e-3
    r = subprocess.run([sys.executable, "-m", "scripts.cli", "convert", "2048", str(src), str(out), "--dtype", "packed",
                        "--step", "0"], cwd=ROOT, capture_output=True, text=True)
    assert r.returncode == 2 and "--step" in r.stderr and "Traceback" not in r.stderr
