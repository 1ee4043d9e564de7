"""The command line: help with examples, one-line errors without tracebacks, working experiments."""
import os
import subprocess
import sys

import pytest

from scripts.cli import COMMANDS, main

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def run(*args, stdin=""):
    return subprocess.run([sys.executable, "-m", "scripts.cli", *args], cwd=ROOT, input=stdin,
                          capture_output=True, text=True, timeout=300)


def test_top_level_help_lists_every_command():
    r = run("--help")
    assert r.returncode == 0
    for name in ("train", "play", "arena", "replay", "bench", "perft", "moves", "experiment", "demo"):
        assert f"  {name}" in r.stdout


@pytest.mark.parametrize("command", ["train", "play", "arena", "replay", "experiment", "demo"])
def test_each_command_has_help_with_an_example_and_a_seed(command, capsys):
    with pytest.raises(SystemExit) as e:
        main([command, "--help"])
    assert e.value.code == 0
    text = capsys.readouterr().out
    assert "example:" in text and "--seed" in text


@pytest.mark.parametrize("args,message", [
    (["nosuch"], "unknown command"),
    (["train", "nosuch"], "unknown game 'nosuch'"),
    (["arena", "checkers", "--agents", "random"], "at least two agents"),
    (["arena", "checkers", "--agents", "random", "bogus:x=1"], "unknown agent 'bogus'"),
    (["experiment", "random-walk", "--runs", "many"], "invalid int value"),
    (["experiment", "coin-flip"], "invalid choice"),
    (["arena", "checkers", "--agents", "td:model=/no/such.pt", "random"], "no such file"),
])
def test_bad_input_gives_one_line_and_no_traceback(args, message):
    r = run(*args)
    assert r.returncode == 2
    assert message in r.stderr
    assert "Traceback" not in r.stderr + r.stdout
    assert len(r.stderr.strip().splitlines()) == 1


def test_random_walk_experiment_command(tmp_path):
    png = tmp_path / "rw.png"
    r = run("experiment", "random-walk", "--runs", "10", "--out", str(png), "--seed", "1")
    assert r.returncode == 0, r.stderr
    assert "0.8" in r.stdout and png.stat().st_size > 5000


def test_command_table_is_complete():
    assert set(COMMANDS) == {"train", "play", "arena", "replay", "bench", "perft", "moves", "experiment", "demo",
                             "warmup", "convert"}


@pytest.mark.parametrize("args", [["bench", "checkers"], ["perft", "checkers"], ["moves", "checkers"],
                                  ["moves", "backgammon"], ["moves", "2048"], ["bench", "2048"],
                                  ["bench", "backgammon"], ["play", "2048"], ["play", "checkers"],
                                  ["play", "backgammon"], ["convert", "2048"]])
def test_game_subcommands_have_help_with_an_example_and_a_seed(args):
    r = run(*args, "--help")
    assert r.returncode == 0, r.stderr
    assert "example" in r.stdout.lower() and "--seed" in r.stdout
