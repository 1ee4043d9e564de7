"""Every example in every --help works: the ``example:`` lines of each command's and each game
subcommand's --help are collected (not listed here, so a new example is checked too); all of them
parse in the default suite, and ``-m slow`` runs every one of them, shrunk (few games, a scratch
folder). ``play --help`` names each game's own play options and ``train GAME --help`` lists that
game's learner settings, both read from the code they describe."""
from __future__ import annotations

import argparse
import os
import pathlib
import re
import subprocess
import sys

import pytest

import scripts.cli as cli
from engine.registry import game_names
from scripts.cli import COMMANDS, game_commands

GAME_COMMANDS = game_names()

ROOT = pathlib.Path(__file__).resolve().parents[1]


def help_text(argv: list[str]) -> str:
    return cli.help_of(cli.main, argv)


def examples_in(text: str) -> list[str]:
    """The help text's example lines that run tdplay (the inline form included)."""
    return [line for line in cli.help_examples(text) if "tdplay " in line]


def help_pages() -> list[list[str]]:
    pages = [[name, "--help"] for name in COMMANDS]
    for game in GAME_COMMANDS:
        pages.append(["train", game, "--help"])
        pages += [[sub, game, "--help"] for sub in game_commands(game)]
    return pages


@pytest.fixture(scope="module")
def examples() -> dict[str, list[str]]:
    return {" ".join(page[:-1]): examples_in(help_text(page)) for page in help_pages()}


def test_every_command_and_game_subcommand_has_an_example(examples):
    missing = [page for page, found in examples.items() if not found]
    assert not missing, missing
    assert sum(len(v) for v in examples.values()) >= 30


def test_training_examples_write_to_folders_of_their_own(examples):
    # (the slow test runs them all in one folder, as a user would, one after another)
    outs = [re.search(r"--out (\S+)", e) for found in examples.values() for e in found if e.startswith("tdplay train ")]
    outs = [m.group(1) for m in outs if m]
    assert len(outs) == len(set(outs)), outs


def _words(example: str) -> list[str]:
    """The arguments after ``tdplay`` as the shell reads them (quotes, $'..', a # comment; the last
    command of a pipeline)."""
    command = example.rsplit("| ", 1)[-1]
    assert command.startswith("tdplay "), example
    r = subprocess.run(["bash", "-c", "printf '%s\\0' " + command[len("tdplay "):]], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    return r.stdout.split("\0")[:-1]


class Parsed(BaseException):
    """Raised in place of running a command once its arguments parsed."""


def test_every_example_parses(examples, monkeypatch):
    original = argparse.ArgumentParser.parse_args

    def parse_only(self, args=None, namespace=None):
        ns = original(self, args, namespace)         # --help (for a page built from others) exits here
        raise Parsed(self.prog, ns)

    monkeypatch.setattr(argparse.ArgumentParser, "parse_args", parse_only)
    monkeypatch.setattr(cli, "_stop_like_ctrl_c", lambda: None)
    for page, found in examples.items():
        for example in found:
            words = _words(example)
            with pytest.raises(Parsed) as parsed:
                cli.main(words)
            assert parsed.value.args[0].startswith(f"tdplay {words[0]}"), (page, example)


def test_play_help_names_every_games_play_options():
    text = help_text(["play", "--help"])
    assert "'tdplay play GAME --help'" in text
    for game in GAME_COMMANDS:
        own = help_text(["play", game, "--help"])
        options = set(re.findall(r"^\s+(?:-\w, )?(--[a-z-]+)", own, re.M)) - {"--help"}
        line = next(ln for ln in text.splitlines() if ln.strip().startswith(game + " "))
        assert options <= set(line.split()), (game, options - set(line.split()))
    for option in ("--coach", "--dice", "--colour", "--time", "--watch", "--seat"):
        assert option in text


@pytest.mark.parametrize("game", list(GAME_COMMANDS))
def test_train_help_lists_the_games_settings_with_defaults(game):
    import inspect
    import typing

    from engine.registry import load_game
    factory = cli._learner_factory(game)
    learner = typing.get_args(typing.get_type_hints(factory)["return"])[0]
    own = factory.game_defaults(load_game(game)) if hasattr(factory, "game_defaults") else {}   # the game's recipe
    params = {k: own.get(k, p.default) for k, p in inspect.signature(learner).parameters.items()
              if k not in ("self", "game") and p.kind is p.POSITIONAL_OR_KEYWORD}
    text = help_text(["train", game, "--help"])
    section = text.partition(f"{game} settings")[2].partition("\n\n")[0]
    rows = {ln.split()[0].partition("=")[0]: ln for ln in section.splitlines()[1:]}
    assert set(rows) == set(params)                   # every --set key the learner takes, no other
    for key, default in params.items():
        shown = str(default).lower() if isinstance(default, bool) else str(default)
        assert rows[key].split()[0] == f"{key}={shown}"
        assert len(rows[key].split()) > 1, f"{game}: setting {key} has no description"
    assert examples_in(text) and all(f"tdplay train {game} " in e for e in examples_in(text))


# ---- running them ---------------------------------------------------------------------------------
def _shrunk(example: str) -> str:
    """The example with few games, no sleeps and one worker, so that it runs in seconds."""
    command, _, comment = example.partition("  #")
    tail = ""
    if " tdplay train " in f" {command}":
        tail = " --games 4 --chunk 2 --checkpoint-every 2 --eval-every 2 --eval-games 2 --no-tensorboard --no-progress"
    elif " tdplay arena " in f" {command}":
        tail = " --games 4" + (" --workers 1" if "--workers" in command else "")
    elif "--strength" in command:
        tail = " --games 2"
    elif "--scores" in command:
        tail = " --games 4"
    elif " tdplay experiment " in f" {command}":
        tail = " --runs 2"
    elif " tdplay demo" in f" {command}":
        tail = " --games 2"
    if "--watch" in command:
        tail += " --delay 0"
    return command.rstrip() + tail


@pytest.mark.slow
def test_every_example_runs(examples, tmp_path):
    (tmp_path / "models").symlink_to(ROOT / "models")        # the shipped models, as from the repository
    env = dict(os.environ, PATH=os.path.dirname(sys.executable) + os.pathsep + os.environ.get("PATH", ""))
    everything = [e for found in examples.values() for e in found]
    # the side-by-side example runs a peer's binary built outside the project (build/tdl2048)
    if (ROOT / "build" / "tdl2048").exists():
        (tmp_path / "build").symlink_to(ROOT / "build")
    else:
        everything = [e for e in everything if "--vs-tdl2048" not in e]
    # replays read what the arena examples recorded; conversions and comparisons read a trained run
    order = {"arena": 0, "train": 0, "replay": 2}
    everything.sort(key=lambda e: order.get(_words(e)[0], 1))
    failed = []
    for example in everything:
        command = _shrunk(example)
        r = subprocess.run(["bash", "-c", command], cwd=tmp_path, env=env, input="quit\n", capture_output=True,
                           text=True, timeout=900)
        if r.returncode != 0 or "Traceback" in r.stdout + r.stderr:
            failed.append(f"{command}: exit {r.returncode}: {(r.stderr or r.stdout).strip()[-300:]}")
    assert not failed, "\n".join(failed)
