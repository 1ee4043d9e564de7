"""Checkers commands for the ``tdplay`` CLI: ``perft``, ``moves``, ``bench``, ``play`` (and ``demo``).

``COMMANDS[name](argv)`` returns the exit code; argv may start with the game name ``checkers``
(``tdplay perft checkers --depth 6`` passes ``["checkers", "--depth", "6"]`` or ``["--depth", "6"]``).
Errors are one line on stderr and exit code 2.
"""
from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path
from typing import Callable

from engine.game import TdplayError
from scripts.inputs import SEED, seconds, side

DEFAULT_MODEL = str(Path(__file__).resolve().parents[1] / "models" / "checkers" / "model.pt")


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
    from games.checkers.kernels import perft

    g, s = _game_and_state(a.fen)
    t0 = time.perf_counter()
    if a.divide and a.depth >= 1:
        total = 0
        moves = g.legal_moves(s) if a.unique else g.all_paths(s)
        for m in moves:
            c = g.afterstate(s, m, check=False)
            n = int(perft(c.b, c.w, c.k, c.turn, a.depth - 1, a.unique))
            total += n
            print(f"{m} {n}")
    else:
        total = int(perft(s.b, s.w, s.k, s.turn, a.depth, a.unique))
    dt = time.perf_counter() - t0
    print(f"# {dt:.3f} s, {total / max(dt, 1e-9) / 1e6:.1f} M leaves/s", file=sys.stderr)
    print(total)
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
    from games.checkers import Checkers
    from games.checkers.kernels import perft
    from games.checkers.search import AlphaBeta, Net

    g = Checkers()
    s = g.new_initial_state()
    perft(s.b, s.w, s.k, s.turn, 2, False)          # compile / load the cache
    AlphaBeta(tt_bits=10).search(g, s, depth=2)
    AlphaBeta(net=Net.random((8,)), tt_bits=10).search(g, s, depth=2)
    depth = 9 if a.quick else 11
    t0 = time.perf_counter()
    n = int(perft(s.b, s.w, s.k, s.turn, depth, False))
    dt = time.perf_counter() - t0
    print(f"perft depth {depth}: {n} leaves in {dt:.2f} s = {n / dt / 1e6:.1f} M leaves/s")
    fens = [None, "B:W21,26,27,32,K2:B1,4,5,8,10,28,K29", "W:W18,22,23,25,26,27,29,30:B5,6,9,10,11,13,K32"]
    for label, net, d in (("material", None, 10 if a.quick else 13),
                          ("mlp 134-64-1 (random weights)", Net.random((64,)), 7 if a.quick else 9)):
        nodes, secs = 0, 0.0
        for fen in fens:
            st = g.from_text(fen) if fen else s
            r = AlphaBeta(net=net).search(g, st, depth=d)
            nodes, secs = nodes + r.nodes, secs + r.seconds
        print(f"search {label}, depth {d} on {len(fens)} positions: {nodes} nodes in {secs:.2f} s = "
              f"{nodes / secs / 1e3:.0f} k nodes/s")
    from games.checkers.learner import CheckersTDLearner
    learner = CheckersTDLearner(g, depth=4)
    learner.play_episodes(1, 0)                       # compile / load the cache
    n_games = 10 if a.quick else 50
    t0 = time.perf_counter()
    st = learner.play_episodes(n_games, 1)
    dt = time.perf_counter() - t0
    print(f"training (TD-Leaf self-play, depth-4 alpha-beta, 134-32-1 net): {n_games} games in {dt:.2f} s = "
          f"{n_games / dt:.1f} games/s, {st.lengths.mean():.0f} plies/game")
    return 0


# --------------------------------------------------------------------------------------------
# terminal play
# --------------------------------------------------------------------------------------------
PLAY_HELP = """commands:
  a move        e.g. 11-15, or 22x15 / 22x15x8 for captures (short forms such as 9x27 work)
  moves         list the legal moves
  hint          the engine's top moves for you
  board         show the board again
  help          this text
  quit          stop (end of input also quits)"""


class _Quit(Exception):
    pass


def _default_spec(time_s: float) -> tuple[str, str | None]:
    if os.path.isfile(DEFAULT_MODEL):
        return f"alphabeta:time={time_s:g},eval=td:model={DEFAULT_MODEL}", None
    return (f"alphabeta:time={time_s:g}",
            f"note: no shipped model at {DEFAULT_MODEL}; playing the heuristic alpha-beta instead")


def _net_of(agent):
    searcher = getattr(agent, "searcher", None)
    return getattr(searcher, "net", None)


def play_cmd(argv: list[str], stdin=None, stdout=None, game_params: dict | None = None) -> int:
    """Play checkers against an engine in the terminal (``checkers:rules=openspiel``: game parameters)."""
    try:
        return _play(_strip_game(argv), stdin or sys.stdin, stdout or sys.stdout, game_params or {})
    except TdplayError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    except SystemExit as e:          # --help
        return int(e.code or 0)


def _play(argv: list[str], stdin, out, game_params: dict) -> int:
    p = _Parser(prog="tdplay play checkers", description="Play checkers (WCDF rules) against an engine.",
                epilog="example: tdplay play checkers --seat white --time 5")
    p.add_argument("--agent", help="opponent agent spec (default: the shipped net, alpha-beta at --time "
                                   "seconds per move; the heuristic alpha-beta if the model is missing)")
    p.add_argument("--seat", "--colour", "--color", dest="seat", default=0, metavar="SIDE",
                   type=side(("black", "b"), ("white", "w")),
                   help="your side: 0 or black (Black moves first), 1 or white; --colour is the same option")
    p.add_argument("--time", type=seconds(positive=True), default=2.0,
                   help="engine seconds per move for the default agent")
    p.add_argument("--seed", type=SEED, default=0)
    a = p.parse_args(argv)
    import numpy as np

    from engine.agents import HumanAgent, QuitGame
    from engine.registry import load_agent
    from games.checkers import Checkers
    from games.checkers.agents import NetSearch

    def say(text=""):
        print(text, file=out, flush=True)

    g = Checkers(**game_params)
    spec = a.agent
    if spec is None:
        spec, note = _default_spec(a.time)
        if note:
            say(note)
    engine = load_agent(g, spec)
    if isinstance(engine, HumanAgent):   # a second human at this terminal reads and writes where we do
        engine.stdin, engine.stdout = stdin, out
    human = a.seat
    names = ("Black", "White")
    rng = np.random.default_rng(a.seed)
    engine.reset(g, 1 - human, rng)
    hinter = NetSearch(g, _net_of(engine), depth=6)
    say(f"You play {names[human]} ({'b/B' if human == 0 else 'w/W'}) against {spec}. Type 'help' for commands.")
    s = g.new_initial_state()
    say(g.render(s))
    plies = 0
    try:
        while g.outcome(s) is None:
            moves = g.legal_moves(s)
            if s.turn == human:
                m = _ask(g, s, moves, hinter, stdin, say, out)
                say(f"you play {g.format_move(s, m)}")
            else:
                t0 = time.perf_counter()
                m = engine.act(s)
                say(f"{names[s.turn]} (engine) plays {g.format_move(s, m)}  [{time.perf_counter() - t0:.1f} s]")
            s = g.afterstate(s, m)
            plies += 1
            say(g.render(s))
    except (_Quit, QuitGame) as q:   # QuitGame: a human opponent (--agent human) quit
        say(f"result: game abandoned after {plies} plies ({q}); no result")
        return 0
    o = g.outcome(s)
    if o.winner is None:
        say(f"result: draw ({o.reason}) after {plies} plies")
    else:
        who = "you win" if o.winner == human else "you lose"
        say(f"result: {who}: {names[o.winner]} wins, {names[1 - o.winner]} has no legal move, after {plies} plies")
    return 0


def _ask(g, s, moves, hinter, stdin, say, out):
    from engine.game import IllegalMoveError
    capture = moves[0].is_capture
    listing = ", ".join(g.format_move(s, m) for m in moves)
    if capture:
        say(f"you must capture: {listing}")
    while True:
        print(f"{('Black', 'White')[s.turn]} to move> ", end="", file=out, flush=True)
        line = stdin.readline()
        if line == "":
            say("")
            raise _Quit("end of input")
        text = line.strip()
        low = text.lower()
        if not text:
            continue
        if low in ("quit", "exit", "q"):
            raise _Quit("you quit")
        if low in ("help", "?", "h"):
            say(PLAY_HELP)
            continue
        if low in ("moves", "list", "m"):
            say(("you must capture: " if capture else "legal moves: ") + listing)
            continue
        if low == "board":
            say(g.render(s))
            continue
        if low == "hint":
            rows = hinter.analyse(s)
            unit = "-1 lost .. +1 won" if hinter.scale == 1000.0 else "material, in men; +-1 = forced win/loss"
            say(f"engine's top moves (value for you: {unit}):")
            for i, (m, v) in enumerate(rows):
                say(f"  {i + 1}. {g.format_move(s, m):<12} {v:+.3f}")
            continue
        try:
            return g.parse_move(s, text)
        except IllegalMoveError as e:
            if capture and _looks_like_quiet_move(text):
                say(f"not accepted: capturing is compulsory; you must capture: {listing}")
            else:
                say(f"not accepted: {e}")
        except Exception as e:  # any string re-prompts, never crashes the session
            say(f"not accepted: could not read {text!r} ({type(e).__name__})")


def _looks_like_quiet_move(text: str) -> bool:
    import re
    return re.fullmatch(r"\s*\d+\s*-\s*\d+\s*", text) is not None


def demo(games: int | None = None, seed: int = 0) -> None:
    """The shipped net vs the heuristic, both alpha-beta depth 4, from ACF ballots x 2 colours."""
    from engine.registry import load_game
    from eval.tournament import Tournament, TournamentConfig
    g = load_game("checkers")
    n_open = max(1, (games or 20) // 2)
    if os.path.isfile(DEFAULT_MODEL):
        a, b = f"alphabeta:depth=4,eval=td:model={DEFAULT_MODEL}", "alphabeta:depth=4"
    else:
        print(f"checkers: {DEFAULT_MODEL} is missing (train one with 'tdplay train checkers'); "
              "showing the heuristic at depth 4 vs depth 2 instead")
        a, b = "alphabeta:depth=4", "alphabeta:depth=2"
    t0 = time.perf_counter()
    cfg = TournamentConfig(agents=[a, b], games=2 * n_open, seed=seed, openings=g.default_openings()[:n_open],
                           bootstrap=0)
    try:
        summary = Tournament(g, cfg).run()
    except TdplayError as e:
        print(f"checkers demo: {e}")
        return
    print(f"{n_open} ACF three-move ballots x 2 colours")
    print("\n".join(summary.lines()) + f"  [{time.perf_counter() - t0:.0f} s]", flush=True)


COMMANDS: dict[str, Callable[[list[str]], int]] = {"perft": perft_cmd, "moves": moves_cmd, "bench": bench_cmd,
                                                   "play": play_cmd}


if __name__ == "__main__":
    sys.exit(COMMANDS[sys.argv[1]](sys.argv[2:]) if len(sys.argv) > 1 and sys.argv[1] in COMMANDS
             else (print(f"usage: python -m scripts.checkers_commands {{{','.join(COMMANDS)}}} ...") or 2))
