"""The one terminal play loop with its generic hooks, and a game's own subcommands reached through
what the game declares (no table in the command line)."""
from __future__ import annotations

import io

import numpy as np

from engine import registry
from engine.game import GameBase
from engine.registry import load_game
from engine.terminal import TerminalPlay, play
from scripts import cli


def _generic(game_name: str, argv: list[str], typed: str) -> str:
    game = load_game(game_name)
    out = io.StringIO()
    session = TerminalPlay(game, TerminalPlay.parser(game).parse_args(argv), stdin=io.StringIO(typed), stdout=out)
    assert play(session) == 0
    return out.getvalue()


def test_generic_hooks_take_the_words_and_reprompt_on_anything():
    out = _generic("checkers", ["--agent", "random", "--seed", "1", "--hint", "random"],
                   "help\nmoves\nhint\nfoo\n\x00;;\n11-15\nquit\n")
    assert "type a move in standard notation" in out and "legal moves: 9-13" in out
    assert "random plays" in out and out.count("not accepted") >= 2
    assert out.rstrip().endswith("game abandoned (quit)")


def test_generic_hooks_end_of_input_in_a_one_player_game():
    out = _generic("2048", ["--seed", "2"], "up\nleft\n")
    assert "legal moves:" in out and out.rstrip().endswith("game abandoned (end of input)")


def test_human_agent_prompts_through_the_same_loop():
    from engine.agents import HumanAgent
    g = load_game("checkers")
    out = io.StringIO()
    human = HumanAgent(g, None, stdin=io.StringIO("moves\nxyz\n9-13\n"), stdout=out)
    human.reset(g, 0, np.random.default_rng(0))
    s = g.new_initial_state()
    assert g.format_move(s, human.act(s)) == "9-13"
    assert "legal moves:" in out.getvalue() and "not accepted" in out.getvalue()


class _Tiny(GameBase):
    """A game that declares one subcommand of its own."""

    name = "tiny"

    def commands(self) -> dict:
        def solve(argv: list[str]) -> int:
            if argv[:1] == ["--help"]:
                print("usage: tdplay solve tiny\n\nexample:\n  tdplay solve tiny")
                return 0
            print(f"solved {argv}")
            return 0
        return {"solve": solve}


def test_a_games_own_subcommand_needs_no_entry_in_the_command_line(monkeypatch, capsys):
    monkeypatch.setitem(registry._GAMES, "tiny", _Tiny)
    assert cli.main(["solve", "tiny", "--fast"]) == 0
    assert "solved ['--fast']" in capsys.readouterr().out
    assert cli.main(["solve", "--help"]) == 0
    text = capsys.readouterr().out
    assert "games with 'solve': tiny" in text and "tdplay solve tiny" in text
    assert "solve" in cli.game_commands("tiny") and "play" in cli.game_commands("tiny")
    assert cli.main(["solve", "checkers"]) == 2        # a game without it says so
