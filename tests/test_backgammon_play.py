"""Terminal play, strength tool and demo for backgammon, driven by scripted stdin."""
from __future__ import annotations

import io
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("torch")

from engine.game import TdplayError  # noqa: E402
from games.backgammon.strength import demo, run_strength  # noqa: E402
from games.backgammon.terminal import parse_dice  # noqa: E402
from scripts.cli import services  # noqa: E402
from scripts.play import play_command  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
TDPLAY = str(Path(sys.executable).parent / "tdplay")


@pytest.fixture(scope="module")
def model(tmp_path_factory):
    from games.backgammon.learner import BackgammonTDLearner

    L = BackgammonTDLearner(hidden=10, init_seed=4)
    L.play_episodes(150, seed=9)
    path = tmp_path_factory.mktemp("bgplay") / "h10.pt"
    L.save_model(str(path))
    return str(path)


def _play(argv, text):
    out = io.StringIO()
    rc = play_command("backgammon", argv, stdin=io.StringIO(text), stdout=out)
    return rc, out.getvalue()


def test_parse_dice():
    for t in ("31", "3 1", "3-1", " 3,1 ", "3/1"):
        assert parse_dice(t) == (3, 1)
    for bad in ("", "7", "70", "3", "abc", "3-1-2", "0 1", "66 6"):
        with pytest.raises(TdplayError):
            parse_dice(bad)


def test_commands_garbage_hint_coach_quit(model):
    script = "\n".join(["help", "foo bar", "\x00\x1b[A", "24/1", "99", "0", "moves", "hint", "1", "quit"]) + "\n"
    rc, out = _play(["--agent", f"td:model={model},ply=2", "--coach", "--seed", "1"], script)
    assert rc == 0
    assert "commands:" in out and out.count("not accepted") >= 5
    assert "legal plays:" in out and "top plays" in out and "(2-ply)" in out
    assert "coach:" in out and "match stopped (quit)" in out
    assert "Traceback" not in out


def test_eof_quits_cleanly(model):
    rc, out = _play(["--agent", f"td:model={model},ply=1"], "hint\n")
    assert rc == 0 and "match stopped (end of input)" in out


def test_manual_dice_both_sides(model):
    # opening: a tie re-rolls, garbage re-prompts, then 3-1 for us (seat 0 moves first)
    script = "\n".join(["33", "xyz", "7 1", "31", "8/5 6/5", "6 5", "65", "quit"]) + "\n"
    rc, out = _play(["--agent", f"td:model={model},ply=1", "--dice", "manual"], script)
    assert rc == 0
    assert "a tie" in out and out.count("not accepted") == 2
    assert "opening roll 3-1: you move first" in out
    assert "rolls 6-5 and plays" in out     # the agent played the dice we typed for it
    assert "your move with 6-5" in out and "match stopped (quit)" in out


def test_full_match_running_score(model):
    # '1' always picks the first listed play: a complete two-game match
    rc, out = _play(["--agent", f"td:model={model},ply=1", "--games", "2", "--seat", "1", "--seed", "2"], "1\n" * 2000)
    assert rc == 0
    assert "score after 2 of 2" in out
    assert out.count(" win a ") + out.count(" wins a ") >= 2 and "game over:" in out
    assert any(w in out for w in ("single game (1 point)", "gammon (2 points)", "backgammon (3 points)"))


def test_non_td_agent_hint_says_why():
    pytest.importorskip("gnubg_nn")
    rc, out = _play(["--agent", "pubeval", "--coach", "--seed", "4"], "hint\n1\nquit\n")
    assert rc == 0 and "cannot analyse" in out


def test_bad_agent_and_missing_default_model(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert play_command("backgammon", [], stdin=io.StringIO(""), stdout=io.StringIO()) == 2
    err = capsys.readouterr().err
    assert "no trained model at models/backgammon/model.pt" in err and "--agent" in err
    assert play_command("backgammon", ["--agent", "nosuch"], stdin=io.StringIO(""), stdout=io.StringIO()) == 2


def test_subprocess_play(model, tmp_path):
    env = dict(os.environ, NUMBA_CACHE_DIR=os.environ.get("NUMBA_CACHE_DIR", str(ROOT / ".numba_cache")))
    script = "help\nnonsense !!\n42\n42\n1\nhint\n1\n"   # then EOF
    p = subprocess.run([TDPLAY, "play", "backgammon", "--agent", f"td:model={model},ply=1", "--dice", "manual"],
                       input=script, capture_output=True, text=True, timeout=240, cwd=ROOT, env=env)
    assert p.returncode == 0, p.stderr
    assert "opening roll" in p.stdout and "not accepted" in p.stdout and "end of input" in p.stdout
    assert "Traceback" not in p.stdout + p.stderr
    p = subprocess.run([TDPLAY, "play", "backgammon"], input="", capture_output=True, text=True,
                       timeout=240, cwd=tmp_path, env=env)
    assert p.returncode == 2 and "--agent" in p.stderr and "Traceback" not in p.stderr


def test_strength_tool(model):
    out = io.StringIO()
    assert run_strength(model, 4, 1, "random", seed=3, stdout=out, services=services()) == 0
    text = out.getvalue()
    assert "points per game" in text and "95% CI" in text and "gammon" in text and "4 games" in text
    with pytest.raises(TdplayError):
        run_strength(model, 1, 1, "random", services=services())


def test_strength_tool_resumes_from_its_results_folder(model, tmp_path):
    from eval.tournament import RESULTS, read_results
    first, again = io.StringIO(), io.StringIO()
    run_strength(model, 4, 1, "random", seed=3, out=str(tmp_path), stdout=first, services=services())
    run_strength(model, 6, 1, "random", seed=3, out=str(tmp_path), stdout=again, services=services())
    _, recs = read_results(str(tmp_path / RESULTS))
    assert sorted(r["index"] for r in recs) == list(range(6))     # 4 kept, 2 played
    assert "2/2 games" in again.getvalue() and "6 games" in again.getvalue()
    straight = io.StringIO()
    run_strength(model, 6, 1, "random", seed=3, stdout=straight, services=services())
    assert straight.getvalue().splitlines()[-5:-1] == again.getvalue().splitlines()[-5:-1]


def test_demo_without_model(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    demo(4, 0, services())
    assert "is missing" in capsys.readouterr().out


def test_demo_with_model(model, tmp_path, monkeypatch, capsys):
    pytest.importorskip("gnubg_nn")
    monkeypatch.chdir(tmp_path)
    os.makedirs("models/backgammon")
    os.symlink(model, "models/backgammon/model.pt")
    demo(4, 0, services())
    out = capsys.readouterr().out
    assert "ply=1" in out and "ply=2" in out and "pubeval" in out
