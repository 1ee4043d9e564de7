"""``tdplay play checkers`` driven by scripted stdin (in-process and as a subprocess), and the demo."""
from __future__ import annotations

import io
import os
import subprocess
import sys
from pathlib import Path

from games.checkers.demo import demo
from scripts.cli import game_commands, services

COMMANDS = game_commands("checkers")

ROOT = Path(__file__).resolve().parents[1]


def _play(script: str, *args: str) -> tuple[int, str]:
    out = io.StringIO()
    rc = COMMANDS["play"](["checkers", "--agent", "alphabeta:depth=2", *args], stdin=io.StringIO(script), stdout=out)
    return rc, out.getvalue()


def test_play_commands_and_bad_input():
    rc, out = _play("help\nmoves\nfoo\n99-100\n12-13\n\x00\xff weird ;;\n11-15\nhint\n12-16\nquit\n")
    assert rc == 0
    assert "1     2     3     4" in out and "Black to move" in out            # board with square numbers
    assert "legal moves: 9-13, 9-14, 10-14, 10-15, 11-15, 11-16, 12-16" in out
    assert "not accepted" in out and out.count("not accepted") >= 4
    assert "you play 11-15" in out and "White (engine) plays" in out
    assert "result: game abandoned" in out and "you quit" in out
    assert "Traceback" not in out


def test_forced_capture_message_and_hint():
    # 11-15 24-19: Black must capture 15x24
    rc, out = _play("11-15\n15-18\nmoves\nhint\n15x24\n", "--agent", "alphabeta:depth=1")
    assert rc == 0 and "you must capture: 15x24" in out
    assert "capturing is compulsory" in out and "engine's top moves" in out
    assert "you play 15x24" in out and "end of input" in out


def test_play_as_white_and_game_to_the_end():
    # the engine opens as Black; end of input ends the game cleanly
    rc, out = _play("", "--colour", "white")
    assert rc == 0 and "You play White" in out and "Black (engine) plays" in out
    assert "result: game abandoned" in out


def test_full_game_result_line():
    # replay a game of a depth-4 Black against the deterministic depth-1 engine through the loop
    import numpy as np

    from games.checkers import Checkers
    from games.checkers.agents import AlphaBetaAgent
    g = Checkers()
    helper = AlphaBetaAgent(depth=4)
    helper.reset(g, 0, np.random.default_rng(0))
    engine = AlphaBetaAgent(depth=1)
    engine.reset(g, 1, np.random.default_rng(0))
    s, lines = g.new_initial_state(), []
    while g.outcome(s) is None:
        if s.turn == 0:
            m = helper.act(s)
            lines.append(str(m))
        else:
            m = engine.act(s)
        s = g.afterstate(s, m)
    rc, out = _play("\n".join(lines) + "\n", "--agent", "alphabeta:depth=1")
    assert rc == 0 and "result: " in out.splitlines()[-1]
    assert "game abandoned" not in out
    assert ("you win" in out) or ("draw" in out) or ("you lose" in out)


def test_play_subprocess_and_errors():
    env = dict(os.environ, NUMBA_CACHE_DIR=str(ROOT / ".numba_cache"))
    p = subprocess.run([sys.executable, "-m", "scripts.cli", "play", "checkers", "--agent", "alphabeta:depth=2"],
                       input="moves\n9-13\nquit\n", capture_output=True, text=True, cwd=ROOT, env=env, timeout=120)
    assert p.returncode == 0, p.stderr
    assert "legal moves:" in p.stdout and "you play 9-13" in p.stdout and "result:" in p.stdout
    rc = COMMANDS["play"](["--colour", "red"], stdin=io.StringIO(""), stdout=io.StringIO())
    assert rc == 2
    rc = COMMANDS["play"](["--agent", "nonsense"], stdin=io.StringIO(""), stdout=io.StringIO())
    assert rc == 2


def test_demo_runs(capsys):
    demo(2, 0, services())
    out = capsys.readouterr().out
    assert "1 ACF three-move ballots x 2 colours" in out and "alphabeta:depth=4" in out




def test_default_opponent_is_the_shipped_pattern_net_then_the_mlp_then_material(monkeypatch):
    """``tdplay play checkers`` without ``--agent`` plays the strongest shipped evaluation at ``--time``:
    the pattern net (it beat the MLP at equal time), the MLP if that file is missing, the heuristic
    without either, saying so; the hint searches with the opponent's own evaluation."""
    from games.checkers import terminal
    spec, note = terminal.default_spec(0.5)
    assert spec == f"alphabeta:time=0.5,eval=ntuple:model={terminal.DEFAULT_PATTERNS},lmr=3" and note is None
    assert Path(terminal.DEFAULT_PATTERNS).is_file()
    out = io.StringIO()
    rc = COMMANDS["play"](["checkers", "--time", "0.05"], stdin=io.StringIO("hint\n11-15\n"), stdout=out)
    assert rc == 0 and "eval=ntuple" in out.getvalue() and "engine's top moves" in out.getvalue()
    assert "White (engine) plays" in out.getvalue()
    monkeypatch.setattr(terminal, "DEFAULT_PATTERNS", str(ROOT / "no-such.npz"))
    spec, note = terminal.default_spec(2)
    assert spec == f"alphabeta:time=2,eval=td:model={terminal.DEFAULT_MODEL},lmr=3" and "shipped MLP" in note
    monkeypatch.setattr(terminal, "DEFAULT_MODEL", str(ROOT / "no-such.pt"))
    spec, note = terminal.default_spec(2)
    assert spec == "alphabeta:time=2,lmr=3" and "heuristic" in note
