"""2048 phase 2: the optimised TD(0) kernel against the reference, terminal play (scripted stdin,
in-process and as a subprocess), ``--watch``, the scores tool and the demo."""
from __future__ import annotations

import io
import json
import os
import pathlib
import signal
import subprocess
import sys

import numpy as np
import pytest

from engine.game import TdplayError
from processes import alive, start_in_background, stop_and_wait, wait_until

from games.g2048 import kernels as B
from games.g2048.learner import NTupleLearner, train_td0_kernel, train_td0_reference_kernel
from games.g2048.ntuple import NTupleNet
from engine.terminal import play
from games.g2048.demo import demo
from games.g2048.scores import run_scores
from games.g2048.terminal import G2048Terminal
from scripts.cli import game_commands, services

COMMANDS = game_commands("2048")

ROOT = pathlib.Path(__file__).resolve().parents[1]
TINY = "01 56 0145"


def _kernel_run(kernel, W, tc, seed, n=40, L=None):
    E = np.zeros(W.size if tc else 1, np.float32)
    A = np.zeros(W.size if tc else 1, np.float32)
    sc, ln, mx = (np.zeros(n, np.int64) for _ in range(3))
    err = kernel(W, E, A, L, B.TABLES, n, seed, 0.1 if not tc else 1.0, tc, sc, ln, mx)
    return W, E, A, sc, ln, mx, err


@pytest.mark.parametrize("patterns,tc", [("sj2014_4", False), ("sj2014_4", True), (TINY, False), (TINY, True),
                                         ("4x6patt", False)])
def test_fast_td0_kernel_equals_reference(patterns, tc):
    """Same seed, same starting weights -> the same weights (bit for bit), scores, lengths and TD errors."""
    net = NTupleNet(patterns)
    rng = np.random.default_rng(7)
    if net.size < 1 << 20:  # random start: many ties broken differently would show up
        net.weights[:] = rng.normal(0, 50, net.size).astype(np.float32)
    n = 40 if net.size < 1 << 20 else 15
    fast = _kernel_run(train_td0_kernel, net.weights.copy(), tc, 3, n, net.layout())
    ref = _kernel_run(train_td0_reference_kernel, net.weights.copy(), tc, 3, n, net.layout())
    for a, b in zip(fast[:6], ref[:6]):
        assert np.array_equal(a, b)
    assert fast[6] == ref[6]
    assert fast[4].sum() > 0 and not np.array_equal(fast[0], net.weights)


def test_generic_path_equals_preset_path():
    fast = NTupleNet("sj2014_4")
    fast.weights[:] = np.random.default_rng(1).normal(0, 50, fast.size).astype(np.float32)
    slow = NTupleNet("sj2014_4", weights=fast.weights.copy(), generic=True)
    a = _kernel_run(train_td0_kernel, fast.weights, False, 9, 30, fast.layout())
    b = _kernel_run(train_td0_kernel, slow.weights, False, 9, 30, slow.layout())
    assert np.array_equal(a[0], b[0]) and np.array_equal(a[3], b[3]) and a[6] == b[6]


def test_learner_uses_fast_kernel_and_two_workers_still_run():
    L = NTupleLearner(TINY, alpha=0.1, workers=2)
    st = L.play_episodes(20, 1)
    assert st.lengths.sum() == L.moves > 0


# ------------------------------------------------------------------------------------------------
# terminal play
# ------------------------------------------------------------------------------------------------
def _play(text: str, *args: str):
    out = io.StringIO()
    rc = COMMANDS["play"](list(args), stdin=io.StringIO(text), stdout=out)
    return rc, out.getvalue()


def test_play_scripted_garbage_escapes_hint_quit():
    script = "hello\n\x1b[A\x1b[D\nw a s d\n\n;;;\nhint\nhelp\nboard\nleft up right down\nquit\nw\n"
    rc, out = _play(script, "--seed", "3", "--agent", "heuristic")
    assert rc == 0
    assert "not accepted: hello is not a move" in out and "not accepted: ;;; is not a move" in out
    assert "hint (heuristic" in out and "values:" in out
    assert "keys: arrow keys" in out
    last = out.strip().splitlines()[-1]
    assert last.startswith("game over (quit)") and "final score" in last and "max tile" in last
    moves = int(last.split(" after ")[1].split()[0])
    assert moves >= 4  # the escapes and the w a s d line were played


def test_illegal_move_reprompts_with_reason():
    from games.g2048 import G2048
    g = G2048()
    args = G2048Terminal.parser(g).parse_args(["--agent", "heuristic", "--seed", "0", "--lines"])
    t = G2048Terminal(g, args, stdin=io.StringIO("up\nleft\nquit\n"), stdout=io.StringIO())
    start = g.from_text("2 4 . .\n. . . .\n. . . .\n. . . .")  # up and left change nothing
    t.g.new_initial_state = lambda rng=None: start
    assert play(t) == 0
    out = t.stdout.getvalue()
    assert "not accepted: up changes nothing; legal moves: right, down" in out
    assert "not accepted: left changes nothing" in out


def test_play_eof_is_quit_and_bad_args():
    rc, out = _play("", "--seed", "1", "--agent", "heuristic")
    assert rc == 0 and "game over (end of input) after 0 moves" in out
    assert _play("", "--agent", "nonsense")[0] == 2
    assert _play("", "--delay", "-1")[0] == 2


def test_watch_heuristic_and_tiny_net(tmp_path):
    rc, out = _play("", "--watch", "--delay", "0", "--seed", "2", "--agent", "heuristic")
    assert rc == 0 and "heuristic(empty=10,corner=5,mono=1) plays" in out
    assert "game over (no move left)" in out.splitlines()[-1]
    L = NTupleLearner(TINY, alpha=0.1)
    L.play_episodes(30, 1)
    p = tmp_path / "tiny.npz"
    L.save_model(str(p), dtype="sparse16")
    rc, out = _play("", "--watch", "--delay", "0", "--seed", "2", "--agent", f"ntuple:model={p},ply=1")
    assert rc == 0 and "ntuple(ply=1) plays" in out and "final score" in out.splitlines()[-1]
    rc, out = _play("hint\nquit\n", "--seed", "2", "--agent", f"ntuple:model={p},ply=2")
    assert "hint (ntuple(ply=2)):" in out and "values: " in out


def test_play_subprocess_piped():
    env = dict(os.environ, NUMBA_CACHE_DIR=str(ROOT / ".numba_cache"))
    p = subprocess.run([sys.executable, "-m", "scripts.cli", "play", "2048", "--seed", "4", "--agent", "heuristic"],
                       input="garbage\n\x1b[B\n\x1b[A\na\nw\nhint\nquit\n", capture_output=True, text=True, cwd=ROOT,
                       env=env, timeout=120)
    assert p.returncode == 0, p.stderr
    assert "not accepted" in p.stdout and "hint (heuristic" in p.stdout
    assert "game over (quit) after " in p.stdout and "final score" in p.stdout and "Traceback" not in p.stderr


# ------------------------------------------------------------------------------------------------
# scores tool and demo
# ------------------------------------------------------------------------------------------------
def _tiny_model(tmp_path) -> pathlib.Path:
    """A small net after 30 games, saved for the scores tool."""
    L = NTupleLearner(TINY, alpha=0.1)
    L.play_episodes(30, 1)
    model = tmp_path / "tiny.npz"
    L.save_model(str(model))
    return model


def test_scores_tool_resumes(tmp_path):
    model = _tiny_model(tmp_path)
    out_file = tmp_path / "scores.jsonl"
    buf = io.StringIO()
    assert run_scores(str(model), 6, 1, seed=1, out=str(out_file), chunk=3, stdout=buf, services=services()) == 0
    text = buf.getvalue()
    assert "6 games" in text and "average score" in text and "(95% CI)" in text and "32768:" in text
    assert "moves/s" in text
    buf2 = io.StringIO()
    run_scores(str(model), 9, 1, seed=1, out=str(out_file), chunk=3, stdout=buf2, services=services())
    assert "resuming" in buf2.getvalue() and "9 games" in buf2.getvalue()
    rows = [json.loads(x) for x in out_file.read_text().splitlines()]
    assert rows[0]["type"] == "header" and rows[0]["batch"] == 3 and len(rows) == 4
    assert all(r["type"] == "batch" and r["games"] == 3 == len(r["returns"]) == len(r["lengths"]) for r in rows[1:])

    def figures(buf):       # the summary's lines: games, average and tile rates
        lines = buf.getvalue().splitlines()
        at = next(i for i, line in enumerate(lines) if " games" in line and "-ply" in line)
        return lines[at:at + 3]

    # the same games as one run without a file
    buf3 = io.StringIO()
    run_scores(str(model), 9, 1, seed=1, chunk=3, stdout=buf3, services=services())
    assert figures(buf3) == figures(buf2)

    # two worker processes play the same batches (recorded as they end, whatever the order)
    def games_of(path):
        recs = [json.loads(x) for x in path.read_text().splitlines()[1:]]
        return sorted((r["id"], r["batch_seed"], r["returns"], r["lengths"], r["summaries"]) for r in recs)

    out2 = tmp_path / "scores2.jsonl"
    run_scores(str(model), 9, 1, seed=1, out=str(out2), chunk=3, stdout=io.StringIO(), workers=2, services=services())
    assert games_of(out2) == games_of(out_file)
    buf4 = io.StringIO()
    run_scores(str(model), 8, 2, seed=2, chunk=2, stdout=buf4, workers=2, services=services())
    buf5 = io.StringIO()
    run_scores(str(model), 8, 2, seed=2, chunk=2, stdout=buf5, services=services())
    assert figures(buf4) == figures(buf5) and "2 workers" in buf4.getvalue()
    assert COMMANDS["bench"](["--scores", str(model), "--games", "2", "--ply", "2"]) == 0
    assert COMMANDS["bench"](["--scores", str(tmp_path / "missing.npz"), "--games", "2"]) == 2


def test_scores_tool_continues_a_file_of_the_old_format(tmp_path):
    """A scores file written before the score runs were tournaments (rows of chunk, scores, moves, maxexp)
    is rewritten in place and continued: the same games as a fresh run."""
    model = _tiny_model(tmp_path)
    fresh = io.StringIO()
    fresh_file = tmp_path / "fresh.jsonl"
    run_scores(str(model), 9, 1, seed=5, out=str(fresh_file), chunk=3, stdout=fresh, services=services())
    recs = sorted((json.loads(x) for x in fresh_file.read_text().splitlines()[1:]), key=lambda r: r["id"])
    old = tmp_path / "old.jsonl"
    rows = [{"type": "header", "model": str(model.resolve()), "ply": 1, "seed": 5, "chunk": 3}]
    rows += [{"chunk": r["id"], "scores": [int(x) for x in r["returns"]], "moves": r["lengths"],
              "maxexp": [int(t).bit_length() - 1 for t in r["summaries"]["max_tile"]]} for r in recs[:2]]
    old.write_text("".join(json.dumps(r) + "\n" for r in rows))
    again = io.StringIO()
    run_scores(str(model), 9, 1, seed=5, out=str(old), chunk=3, stdout=again, services=services())
    assert "resuming" in again.getvalue() and "6 games already played" in again.getvalue()
    pick = lambda buf: [ln for ln in buf.getvalue().splitlines() if "average score" in ln or "reached" in ln]
    assert pick(again) == pick(fresh)
    assert json.loads(old.read_text().splitlines()[0])["batch"] == 3
    other = tmp_path / "other.jsonl"
    other.write_text(json.dumps(dict(rows[0], ply=2)) + "\n")
    with pytest.raises(TdplayError, match="holds another scores run .its ply differ"):
        run_scores(str(model), 9, 1, seed=5, out=str(other), chunk=3, stdout=io.StringIO(), services=services())


def test_scores_tool_stops_on_kill_with_its_workers_and_resumes(tmp_path):
    model = _tiny_model(tmp_path)
    out = tmp_path / "scores.jsonl"
    tdplay = os.path.join(os.path.dirname(sys.executable), "tdplay")
    cmd = [tdplay, "bench", "2048", "--scores", str(model), "--ply", "2", "--chunk", "1", "--seed", "4",
           "--workers", "2", "--out", str(out)]
    proc = start_in_background(cmd + ["--games", "1000000"])
    wait_until(lambda: out.exists() and len(out.read_text().splitlines()) >= 4, 120)
    stdout, err, workers = stop_and_wait(proc, signal.SIGTERM)
    assert len(workers) >= 2
    assert proc.returncode == 130 and "run the same command again to continue" in stdout and "Traceback" not in err
    assert not any(alive(w) for w in workers)
    n = len(out.read_text().splitlines()) - 1
    done = subprocess.run(cmd + ["--games", str(n + 2)], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0 and f"resuming {out}: {n} games already played" in done.stdout
    assert len(out.read_text().splitlines()) == 1 + n + 2


def test_demo_short():
    buf = io.StringIO()
    demo(2, 0, services(), train_seconds=1.0, stdout=buf)
    out = buf.getvalue()
    assert "training a fresh 4x6patt" in out and "games" in out and "mean score" in out
    assert "fresh net" in out and "heuristic" in out and "random" in out


def test_move_times_samples_two_games_and_times_each_search(tmp_path):
    from games.g2048.bench import move_times, sample_boards
    from games.g2048.model import load_model
    L = NTupleLearner(TINY, alpha=0.1)
    L.play_episodes(300, 1)
    p = str(tmp_path / "m.npz")
    L.save_model(p)
    net, _ = load_model(p)
    boards = sample_boards(net, seed=3, every=7)
    assert boards == sample_boards(net, seed=3, every=7)                     # the seed fixes the games
    assert len(boards) > 4 and all(B.legal_mask_int(b) for b in boards)     # decision boards, never a lost one
    assert sample_boards(net, seed=4, every=7) != boards
    out = io.StringIO()
    row = move_times(p, 2, None, 0, seed=3, every=7, out=out)
    assert row["boards"] == len(boards) and 0 < row["mean_s"] <= row["max_s"] and row["p99_s"] <= row["max_s"]
    assert row["over_1s"] == 0 and f"2-ply: {len(boards)} boards" in out.getvalue()
    cmd = game_commands("2048")["bench"]
    assert cmd(["--move-times", "--ply", "2"]) == 2                 # no --scores
    assert cmd(["--scores", p, "--move-times", "--ply", "2", "--limit", "x"]) == 2


def test_scores_file_of_the_fixed_cache_size_resumes(tmp_path):
    """Score runs wrote ``cache_bits=22`` into their spec when the cache was fixed at 2^22 entries; the
    cache's size never changes a game, so such a file continues with the games it holds."""
    model = _tiny_model(tmp_path)
    out_file = tmp_path / "scores.jsonl"
    run_scores(str(model), 4, 2, seed=3, out=str(out_file), chunk=2, stdout=io.StringIO(), services=services())
    rows = [json.loads(x) for x in out_file.read_text().splitlines()]
    assert "cache_bits" not in rows[0]["agents"][0]
    old = str(out_file) + ".old"
    with open(old, "w") as fh:           # the same file as the earlier code wrote it
        for row in rows:
            if row["type"] == "header":
                row["agents"] = [row["agents"][0] + ",cache_bits=22"]
            else:
                row["seats"] = [s + ",cache_bits=22" for s in row["seats"]]
            fh.write(json.dumps(row) + "\n")
    buf = io.StringIO()
    run_scores(str(model), 6, 2, seed=3, out=old, chunk=2, stdout=buf, services=services())
    assert "resuming" in buf.getvalue() and "4 games already played" in buf.getvalue()
    fresh = io.StringIO()
    run_scores(str(model), 6, 2, seed=3, out=str(out_file), chunk=2, stdout=fresh, services=services())
    assert [json.loads(x)["returns"] for x in open(old).read().splitlines()[1:]] == \
        [json.loads(x)["returns"] for x in out_file.read_text().splitlines()[1:]]
