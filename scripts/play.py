"""``tdplay play GAME``: the game's options parsed, then the one terminal loop (engine.terminal)
with the game's hooks (``Game.terminal()``; the generic ones where a game declares none)."""
from __future__ import annotations

import sys

from engine.game import TdplayError


def play_command(game_name: str, argv: list[str], stdin=None, stdout=None, game_params: dict | None = None) -> int:
    """Parse ``argv`` with the game's play options and play the match; 2 with one line on a bad option,
    spec or file."""
    from engine.registry import load_game
    from engine.terminal import TerminalPlay, play
    argv = list(argv)
    if argv[:1] == [game_name]:          # a leading game name is accepted too
        argv = argv[1:]
    try:
        game = load_game(game_name, **(game_params or {}))
        session_type = game.terminal() or TerminalPlay
        args = session_type.parser(game).parse_args(argv)
        return play(session_type(game, args, stdin=stdin, stdout=stdout))
    except TdplayError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    except SystemExit as e:              # --help
        return int(e.code or 0)
