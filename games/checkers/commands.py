"""Checkers' own subcommands (``Checkers.commands``): ``perft``, ``moves``, ``bench``.

``COMMANDS[name](argv)`` returns the exit code; argv may start with the game name ``checkers``
(``tdplay perft checkers --depth 6`` passes ``["checkers", "--depth", "6"]`` or ``["--depth", "6"]``).
Errors are one line on stderr and exit code 2.
"""
from __future__ import annotations

import argparse
import sys
from typing import Callable

from engine.game import TdplayError
from engine.inputs import SEED


def _game_and_state(fen: str | None, rules: str = "wcdf", game_params: dict | None = None):
    from games.checkers import Checkers

    g = Checkers(**{"rules": rules, **(game_params or {})})   # checkers:rules=... wins over --rules
    return g, (g.from_text(fen) if fen else g.new_initial_state())


def _strip_game(argv: list[str]) -> list[str]:
    argv = list(argv)
    if argv and argv[0] == "checkers":
        argv = argv[1:]
    return argv


class _Parser(argparse.ArgumentParser):
    def error(self, message):
        raise TdplayError(f"{self.prog}: {message}")


def _run(fn: Callable[..., int]) -> Callable[..., int]:
    import functools

    @functools.wraps(fn)
    def wrapped(argv: list[str], **game: dict) -> int:
        try:
            return fn(_strip_game(argv), **game)
        except TdplayError as e:
            print(f"error: {e}", file=sys.stderr)
            return 2
        except SystemExit as e:          # --help
            return int(e.code or 0)

    wrapped.__doc__ = fn.__doc__
    return wrapped


@_run
def perft_cmd(argv: list[str]) -> int:
    """Count leaf positions at a depth (bulk-counting numba perft)."""
    p = _Parser(prog="tdplay perft checkers", description="Checkers perft: leaf count at --depth plies.",
                epilog="example: tdplay perft checkers --depth 8 --divide")
    p.add_argument("--depth", type=int, required=True)
    p.add_argument("--fen", help="PDN FEN, e.g. B:W21-32:B1-12 (default: the start)")
    p.add_argument("--seed", type=SEED, default=0, help="accepted like every tdplay command; this result is deterministic")
    p.add_argument("--divide", action="store_true", help="print each root move with its count first")
    p.add_argument("--unique", action="store_true",
                   help="count each distinct afterstate once (default: every capture path, as OEIS A133046)")
    a = p.parse_args(argv)
    if a.depth < 0 or a.depth > 30:
        raise TdplayError("perft: --depth must be between 0 and 30")
    from games.checkers.bench import perft_count
    g, s = _game_and_state(a.fen)
    print(perft_count(g, s, a.depth, a.divide, a.unique))
    return 0


@_run
def moves_cmd(argv: list[str], game_params: dict | None = None) -> int:
    """List the legal moves with the resulting FEN."""
    p = _Parser(prog="tdplay moves checkers", description="Legal checkers moves (one per afterstate) and the FEN after each.",
                epilog='example: tdplay moves checkers --fen "B:W18,24:B12,K22"')
    p.add_argument("--fen")
    p.add_argument("--seed", type=SEED, default=0, help="accepted like every tdplay command; this result is deterministic")
    p.add_argument("--rules", default="wcdf", choices=["wcdf", "openspiel"])
    a = p.parse_args(argv)
    g, s = _game_and_state(a.fen, a.rules, game_params)
    print(g.render(s))
    o = g.outcome(s)
    if o is not None:
        print(f"game over: {o.reason}; winner: {'none' if o.winner is None else ('Black', 'White')[o.winner]}")
        return 0
    for m in g.legal_moves(s):
        print(f"{g.format_move(s, m):<16} {g.to_text(g.afterstate(s, m))}")
    return 0


@_run
def bench_cmd(argv: list[str]) -> int:
    """Perft leaves/s and search nodes/s (material eval and a random-weights numba MLP)."""
    p = _Parser(prog="tdplay bench checkers", description="Checkers speed benchmark (one core).",
                epilog="example: tdplay bench checkers --quick")
    p.add_argument("--quick", action="store_true", help="short runs")
    p.add_argument("--seed", type=SEED, default=0, help="accepted like every tdplay command; this result is deterministic")
    a = p.parse_args(argv)
    from games.checkers.bench import speed
    speed(a.quick)
    return 0


COMMANDS: dict[str, Callable[..., int]] = {"perft": perft_cmd, "moves": moves_cmd, "bench": bench_cmd}
