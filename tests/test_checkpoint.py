"""Training checkpoints: the numpy encoding (no torch) for plain learner states, torch's for tensors,
both read by one loader; a damaged file is refused in one line."""
from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from engine.checkpoint import load_checkpoint, save_checkpoint
from engine.value import ModelFileError


def _save(path, state):
    save_checkpoint(str(path), game="2048", encoder="e1", games_played=7, chunks_done=2,
                    config={"alpha": 0.5}, learner_state=state, extra={"note": 1})


def test_plain_state_round_trips_without_torch(tmp_path):
    state = {"weights": np.arange(6, dtype=np.float32).reshape(2, 3), "moves": np.int64(11),
             "rng": {"seed": 2 ** 70, "pos": [1, (2, 3)]}, "alpha": 0.25, "name": "x", "none": None,
             "flags": np.array([True, False])}
    path = tmp_path / "checkpoint.pt"
    _save(path, state)
    ck = load_checkpoint(str(path), game="2048", encoder="e1")
    back = ck["learner"]
    np.testing.assert_array_equal(back["weights"], state["weights"])
    assert back["weights"].dtype == np.float32 and back["flags"].dtype == np.bool_
    assert back["moves"] == 11 and back["rng"] == {"seed": 2 ** 70, "pos": [1, [2, 3]]}
    assert back["alpha"] == 0.25 and back["name"] == "x" and back["none"] is None
    assert ck["games_played"] == 7 and ck["config"] == {"alpha": 0.5} and ck["extra"] == {"note": 1}
    code = (f"import sys, numpy as np\nfrom engine.checkpoint import save_checkpoint, load_checkpoint\n"
            f"save_checkpoint({str(tmp_path / 'b.pt')!r}, game='g', encoder='e', games_played=1, chunks_done=1, "
            f"config={{}}, learner_state={{'w': np.zeros(3)}})\n"
            f"load_checkpoint({str(tmp_path / 'b.pt')!r})\nprint('torch' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


def test_tensor_state_uses_torch_and_both_read_the_same(tmp_path):
    torch = pytest.importorskip("torch")
    path = tmp_path / "checkpoint.pt"
    _save(path, {"net": {"w": torch.ones(2, 2)}, "table": np.arange(3)})
    ck = load_checkpoint(str(path))
    assert torch.equal(ck["learner"]["net"]["w"], torch.ones(2, 2))
    np.testing.assert_array_equal(ck["learner"]["table"], np.arange(3))


def test_damaged_or_foreign_checkpoints_are_refused(tmp_path):
    path = tmp_path / "checkpoint.pt"
    _save(path, {"w": np.zeros(1000, np.float32)})
    data = path.read_bytes()
    (tmp_path / "cut.pt").write_bytes(data[: len(data) // 2])
    with pytest.raises(ModelFileError, match="unreadable or corrupt"):
        load_checkpoint(str(tmp_path / "cut.pt"))
    with pytest.raises(ModelFileError, match="for game '2048', not 'othello'"):
        load_checkpoint(str(path), game="othello")
    (tmp_path / "junk.pt").write_text("not a checkpoint")
    with pytest.raises(ModelFileError):
        load_checkpoint(str(tmp_path / "junk.pt"))


def test_tensorboard_scalars_are_written_without_torch(tmp_path):
    """The trainer's TensorBoard writer: events tensorboard's own reader reads back, torch not imported."""
    pytest.importorskip("tensorboard")
    code = ("import sys\nfrom training.trainer import ScalarWriter\n"
            f"w = ScalarWriter({str(tmp_path / 'tb')!r}, purge_step=5)\n"
            "w.add_scalar('train/score', 1.5, 10)\nw.add_scalar('train/score', 2.5, 20)\nw.close()\n"
            "print('torch' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator
    acc = EventAccumulator(str(tmp_path / "tb"))
    acc.Reload()
    assert [(e.step, e.value) for e in acc.Scalars("train/score")] == [(10, 1.5), (20, 2.5)]
