"""Checkers' own subcommands (``Checkers.commands``): ``perft``, ``moves``, ``bench``, ``egdb``.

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


def _egdb_pieces(text: str) -> int:
    value = int(text)
    if not 2 <= value <= 6:
        raise argparse.ArgumentTypeError(f"must be between 2 and 6, got {value}")
    return value


_egdb_pieces.__name__ = "int"


@_run
def egdb_cmd(argv: list[str]) -> int:
    """Endgame databases (games.checkers.egdb): build, verify, probe."""
    import time

    from engine.inputs import Parser, out_dir
    from games.checkers import egdb

    p = Parser(prog="tdplay egdb checkers",
               description="Checkers endgame databases built here by retrograde analysis: win/loss/draw and plies "
                           "to mate for every position of at most --pieces pieces (draw rules not counted).",
               epilog=f"examples:\n  tdplay egdb checkers build --pieces 4\n  tdplay egdb checkers verify --pieces 4\n"
                      f"  tdplay egdb checkers probe --position B:WK30:BK1,K2\n(default folder: {egdb.default_dir()})",
               formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = p.add_subparsers(dest="action", required=True, metavar="{build,verify,probe}")
    for name, text in (("build", "build the slices missing from --out (a rerun skips those on disk)"),
                       ("verify", "check every stored value against its successors' values"),
                       ("probe", "the value of one position and of each of its moves")):
        q = sub.add_parser(name, help=text, description=text)
        if name == "probe":
            q.add_argument("--position", "--fen", dest="position", required=True, help="PDN FEN, e.g. B:WK30:BK1,K2")
        else:
            q.add_argument("--pieces", type=_egdb_pieces, required=True, help="pieces in all, 2..6 (5 takes minutes)")
        q.add_argument("--out", default=None, help=f"the databases' folder (default {egdb.default_dir()})")
        q.add_argument("--quiet", action="store_true", help="no progress bar")
    a = p.parse_args(argv)
    folder = out_dir(a.out) if a.out is not None else egdb.default_dir()
    if a.action == "build":
        t0 = time.perf_counter()
        db = egdb.build(a.pieces, out=folder, progress=not a.quiet)
        for line in egdb.summary(db):
            print(line)
        total = sum(st["bytes"] for st in db.stats.values())
        built = sum(st["built"] for st in db.stats.values())
        print(f"{db.positions:,} indices in {len(db.slices)} slices ({built} built now), {total / 1e6:.2f} MB in "
              f"{folder}; {time.perf_counter() - t0:.1f} s")
        return 0
    try:
        if a.action == "verify":
            db = egdb.load(a.pieces, out=folder)
            rep = egdb.verify(db, progress=not a.quiet)
            print(f"verify <= {a.pieces} pieces: {rep.positions:,} positions, {rep.errors} errors "
                  f"({rep.wins:,} wins, {rep.losses:,} losses, {rep.draws:,} draws, Black to move)"
                  + (f"; first: {rep.first_error}" if rep.first_error else ""))
            return 0 if rep.ok else 1
        g, s = _game_and_state(a.position)
        n = bin(s.b).count("1") + bin(s.w).count("1")
        if n > 6:
            raise TdplayError(f"probe: the databases have at most 6 pieces; this position has {n}")
        kids = [(m, g.afterstate(s, m)) for m in g.legal_moves(s)]
        sigs = {egdb.signature(c.b, c.w, c.k, c.turn) for _, c in kids} | {egdb.signature(s.b, s.w, s.k, s.turn)}
        db = egdb.load(max(n, 2), out=folder, sigs=sigs)
    except FileNotFoundError as e:
        raise TdplayError(str(e)) from None

    def said(r, side):
        if r is None:
            return "not in the database"
        if r.result == 0:
            return f"{side} to move: draw"
        return f"{side} to move {'wins' if r.result > 0 else 'loses'} in {r.distance} plies"

    side = ("Black", "White")
    print(g.render(s))
    print(said(egdb.probe(db, s), side[s.turn]) + " (perfect play, no move limit)")
    for m, c in kids:
        print(f"  {g.format_move(s, m):<12} then {said(egdb.probe(db, c), side[c.turn])}")
    return 0


COMMANDS: dict[str, Callable[..., int]] = {"perft": perft_cmd, "moves": moves_cmd, "bench": bench_cmd,
                                           "egdb": egdb_cmd}
