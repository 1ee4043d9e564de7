"""The checkers CLI commands: perft / moves / bench (quick) and one-line errors."""
from __future__ import annotations

from scripts.cli import game_commands

COMMANDS = game_commands("checkers")


def test_perft_command(capsys):
    assert COMMANDS["perft"](["checkers", "--depth", "4"]) == 0
    assert capsys.readouterr().out.strip().splitlines()[-1] == "1469"
    assert COMMANDS["perft"](["--depth", "3", "--divide"]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    assert lines[-1] == "302" and len(lines) == 8 and lines[0].split()[0] == "9-13"
    assert COMMANDS["perft"](["--depth", "2", "--unique", "--fen", "B:W10,11,18,19,27:BK14,1"]) == 0
    assert capsys.readouterr().out.strip().splitlines()[-1] == "10"


def test_moves_command(capsys):
    assert COMMANDS["moves"](["--fen", "B:W9,10,17,18:B6"]) == 0
    out = capsys.readouterr().out
    assert "6x13x22          W:W10,18:B22" in out and "6x15x22" in out


def test_errors_are_one_line(capsys):
    assert COMMANDS["moves"](["--fen", "B:W9:B33"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "outside 1-32" in err and "Traceback" not in err
    assert COMMANDS["perft"](["--depth", "x"]) == 2
    assert COMMANDS["perft"](["--help"]) == 0


def test_bench_quick(capsys):
    assert COMMANDS["bench"](["--quick"]) == 0
    out = capsys.readouterr().out
    assert "M leaves/s" in out and "k nodes/s" in out
