"""TDL2048's .w weight files: exact both ways, read as ntuple models, and the side-by-side runner."""
from __future__ import annotations

import os
import stat
import struct
import subprocess
import sys

import numpy as np
import pytest

from engine.game import TdplayError
from engine.registry import load_agent, load_game
from games.g2048 import tdl2048
from games.g2048.versus_tdl2048 import side_by_side, training_side_by_side
from games.g2048.model import load_model, save_model
from games.g2048.ntuple import NTupleNet

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def small_net(seed: int = 0) -> NTupleNet:
    net = NTupleNet("0123 4567 0145")
    net.weights[:] = np.random.default_rng(seed).normal(0, 100, net.size).astype(np.float32)
    return net


def test_a_net_written_as_w_reads_back_bit_for_bit(tmp_path):
    net = small_net()
    path = tmp_path / "net.w"
    tdl2048.save_net(net, str(path))
    back = tdl2048.load_net(str(path))
    assert back.pattern_string == net.pattern_string
    assert np.array_equal(back.weights, net.weights)
    # the documented layout: file code 0, 3 tables, the first named 0x0123 with 4 digits, 16^4 floats
    raw = path.read_bytes()
    assert raw[:5] == struct.pack("<BI", 0, 3)
    assert raw[5:14] == struct.pack("<BIHH", 4, 0x0123, 4, 0)
    assert struct.unpack("<HQ", raw[14:24]) == (4, 16 ** 4)
    assert np.array_equal(np.frombuffer(raw[24:24 + 4 * 16 ** 4], "<f4"), net.weights[:16 ** 4])
    assert tdl2048.is_tdl2048_file(str(path)) and not tdl2048.is_tdl2048_file(os.path.join(ROOT, "README.md"))


def write_table(f, name: bytes, values: np.ndarray, extra_blocks: int = 0) -> None:
    f.write(struct.pack("<B", 4) + name + struct.pack("<HQ", 4, values.size) + values.astype("<f4").tobytes())
    for _ in range(extra_blocks):   # TC's accumulators follow as one block of twice the length
        f.write(struct.pack("<HQ", 4, 2 * values.size) + np.ones(2 * values.size, "<f4").tobytes())
    f.write(struct.pack("<H", 0))


def test_string_names_and_coherence_blocks_are_read(tmp_path):
    a = np.arange(16 ** 2, dtype=np.float32)
    b = -np.arange(16 ** 3, dtype=np.float32)
    path = tmp_path / "tc.w"
    with open(path, "wb") as f:
        f.write(struct.pack("<BI", 0, 2))
        write_table(f, b"ab      ", a, extra_blocks=1)               # a name stored as text
        write_table(f, struct.pack("<IHH", 0x012, 0, 0), b)          # digits from the table size: 012
    net = tdl2048.load_net(str(path))
    assert net.pattern_string == "ab 012"
    assert np.array_equal(net.weights[:a.size], a) and np.array_equal(net.weights[a.size:], b)


def test_bad_files_are_one_line_errors(tmp_path):
    net = small_net()
    good = tmp_path / "good.w"
    tdl2048.save_net(net, str(good))
    cut = tmp_path / "cut.w"
    cut.write_bytes(good.read_bytes()[:1000])
    with pytest.raises(TdplayError, match="truncated"):
        tdl2048.load_net(str(cut))
    odd = tmp_path / "odd.w"
    with open(odd, "wb") as f:
        f.write(struct.pack("<BI", 0, 1))
        write_table(f, b"mono    ", np.zeros(100, np.float32))
    with pytest.raises(TdplayError, match="not an n-tuple"):
        tdl2048.load_net(str(odd))


def test_a_w_file_plays_as_the_npz_it_came_from(tmp_path):
    net = small_net(1)
    npz, w = str(tmp_path / "m.npz"), str(tmp_path / "m.w")
    save_model(npz, net)
    tdl2048.save_net(load_model(npz)[0], w)
    assert np.array_equal(load_model(w)[0].weights, load_model(npz)[0].weights)
    game = load_game("2048")
    a, b = load_agent(game, f"ntuple:model={npz}"), load_agent(game, f"ntuple:model={w}")
    rng = np.random.default_rng(3)
    s = game.new_initial_state(rng)
    for _ in range(30):
        while game.current_player(s) < 0 and game.outcome(s) is None:
            s = game.sample_chance(s, rng)
        if game.outcome(s) is not None:
            break
        a.reset(game, 0, rng), b.reset(game, 0, rng)
        m = a.act(s)
        assert b.act(s) == m
        s = game.afterstate(s, m)


def test_convert_command_goes_both_ways_exactly(tmp_path):
    net = small_net(2)
    npz = str(tmp_path / "m.npz")
    save_model(npz, net)
    run = lambda *a: subprocess.run([sys.executable, "-m", "scripts.cli", "convert", "2048", *a], cwd=ROOT,
                                    capture_output=True, text=True)
    r = run(npz, str(tmp_path / "m.w"))
    assert r.returncode == 0, r.stderr
    r = run(str(tmp_path / "m.w"), str(tmp_path / "back.npz"))
    assert r.returncode == 0, r.stderr
    assert np.array_equal(load_model(str(tmp_path / "back.npz"))[0].weights, net.weights)
    r = run(npz, str(tmp_path / "m16.npz"), "--dtype", "sparse16")     # how shipped models are stored
    assert r.returncode == 0, r.stderr
    small, meta16 = load_model(str(tmp_path / "m16.npz"))
    assert meta16["dtype"] == "sparse16"
    np.testing.assert_allclose(small.weights, net.weights, rtol=1e-3, atol=0.1)
    r = run(npz, str(tmp_path / "m.txt"))
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "Traceback" not in r.stderr


def test_side_by_side_runs_both_and_reports_the_ratio(tmp_path, capsys):
    """A stand-in for TDL2048's binary that prints its summary line; tdplay is stood in for too."""
    fake = tmp_path / "tdl2048"
    fake.write_text("#!/bin/sh\necho 'summary 10ms'\necho 'total:    avg=1234 max=2000 tile=128'\n"
                    "echo 'tile     count   score    move     rate      win'\n"
                    "echo '64           2     800      90   40.00%  100.00%'\n"
                    "echo '128          3    1500     130   60.00%   60.00%'\n")
    fake.chmod(fake.stat().st_mode | stat.S_IEXEC)
    ours = tmp_path / "tdplay"
    ours.write_text("#!/bin/sh\necho 'm.npz at 1-ply: 5 games'\necho '  average score 1,500 ± 10 (95% CI)'\n"
                    "echo '  1,000 moves, 9,000 moves/s wall (1 worker), 9,100 per CPU second; 0.1 s; seed 7'\n")
    ours.chmod(ours.stat().st_mode | stat.S_IEXEC)
    npz = str(tmp_path / "m.npz")
    save_model(npz, small_net())
    rows = side_by_side(npz, str(fake), games=5, ply=1, seed=7, rounds=2, tdplay_argv=[str(ours)])
    assert [r["seed"] for r in rows] == [7, 8]
    assert all(r["tdl2048_average"] == 1234 and r["tdplay_average"] == 1500 for r in rows)
    assert all(r["tdplay_cpu_s"] >= 0 and r["tdl2048_cpu_s"] >= 0 for r in rows)
    assert all(r["tdplay_moves"] == 1000 and r["tdl2048_moves"] == 2 * 90 + 3 * 130 for r in rows)
    out = capsys.readouterr().out
    assert "the CPU" in out and "per move played" in out
    assert "summed: tdplay" in out and "fastest run: tdplay" in out
    with pytest.raises(TdplayError, match="not an executable"):
        side_by_side(npz, str(tmp_path / "missing"), 5, 1, 0, 1, [str(ours)])


def test_training_side_by_side_counts_each_programs_moves(tmp_path, capsys):
    """Stand-ins for both programs: TDL2048's block lines give its moves (ms x ops), tdplay's
    metrics.csv its own (games per chunk x mean length); a games count TDL2048 cannot train is refused."""
    fake = tmp_path / "tdl2048"
    fake.write_text("#!/bin/sh\necho '001/002 500ms 1000000.00ops'\necho 'local:  avg=900 max=2000'\n"
                    "echo '002/002 250ms 2000000.00ops'\n")
    fake.chmod(fake.stat().st_mode | stat.S_IEXEC)
    ours = tmp_path / "tdplay"
    ours.write_text('#!/bin/sh\nwhile [ $# -gt 0 ]; do [ "$1" = --out ] && out=$2; shift; done\nmkdir -p "$out"\n'
                    "printf 'games,seconds,games_per_s,mean_return,mean_length\\n1000,1,1,700,100.5\\n"
                    "2000,2,1,900,200\\n' > \"$out/metrics.csv\"\n")
    ours.chmod(ours.stat().st_mode | stat.S_IEXEC)
    rows = training_side_by_side(str(fake), games=2000, seed=3, rounds=2, tdplay_argv=[str(ours)])
    assert [r["seed"] for r in rows] == [3, 4]
    assert all(r["tdl2048_moves"] == 500 * 1000 + 250 * 2000 for r in rows)
    assert all(r["tdplay_moves"] == 1000 * 100.5 + 1000 * 200 and r["tdplay_last_score"] == 900 for r in rows)
    out = capsys.readouterr().out
    assert "TD(0) training of 4x6patt, 2,000 games" in out and "summed: tdplay" in out
    with pytest.raises(TdplayError, match="multiple of 1000"):
        training_side_by_side(str(fake), 1500, 0, 1, [str(ours)])
