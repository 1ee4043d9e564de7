"""Checkers' hooks for the terminal play loop (engine.terminal): the board after every move, the
forced-capture rule said as it applies, ``hint`` from a depth-6 search with the opponent's evaluation, and
the engine's time per move."""
from __future__ import annotations

import argparse
import os
import re
import sys
import time
from pathlib import Path

from engine.game import IllegalMoveError
from engine.inputs import SEED, Parser, seconds, side
from engine.terminal import TerminalPlay

DEFAULT_MODEL = str(Path(__file__).resolve().parents[2] / "models" / "checkers" / "model.pt")   # Checkers.default_model
# the shipped pattern net: 69.3% against the MLP above at equal time (0.1 s a move, 624 games)
DEFAULT_PATTERNS = str(Path(DEFAULT_MODEL).with_name("patterns.npz"))
# the alpha-beta options kept after a fixed-time self-match (BENCHMARKS.md): late-move reductions
SEARCH = "lmr=3"
NAMES = ("Black", "White")

PLAY_HELP = """commands:
  a move        e.g. 11-15, or 22x15 / 22x15x8 for captures (short forms such as 9x27 work)
  moves         list the legal moves
  hint          the engine's top moves for you
  board         show the board again
  help          this text
  quit          stop (end of input also quits)"""


def default_spec(time_s: float) -> tuple[str, str | None]:
    """(the default opponent, a note if it is not the strongest): the shipped pattern net in alpha-beta at
    ``time_s`` per move with the search options that won their fixed-time self-matches (``SEARCH``); the
    shipped MLP if that file is missing; the heuristic alpha-beta without either."""
    if os.path.isfile(DEFAULT_PATTERNS):
        return f"alphabeta:time={time_s:g},eval=ntuple:model={DEFAULT_PATTERNS},{SEARCH}", None
    if os.path.isfile(DEFAULT_MODEL):
        return (f"alphabeta:time={time_s:g},eval=td:model={DEFAULT_MODEL},{SEARCH}",
                f"note: no shipped pattern net at {DEFAULT_PATTERNS}; playing the shipped MLP instead")
    return (f"alphabeta:time={time_s:g},{SEARCH}",
            f"note: no shipped model at {DEFAULT_PATTERNS} or {DEFAULT_MODEL}; playing the heuristic alpha-beta instead")


def _looks_like_quiet_move(text: str) -> bool:
    return re.fullmatch(r"\s*\d+\s*-\s*\d+\s*", text) is not None


class CheckersTerminal(TerminalPlay):
    """One game between the human and ``--agent`` (default: the shipped pattern net at ``--time`` per move)."""

    quit_reason = "you quit"

    @classmethod
    def parser(cls, game) -> argparse.ArgumentParser:
        p = Parser(prog="tdplay play checkers", description="Play checkers (WCDF rules) against an engine.",
                   epilog="example: tdplay play checkers --seat white --time 5")
        p.add_argument("--agent", help="opponent agent spec (default: the shipped pattern net, alpha-beta at "
                                       "--time seconds per move; the shipped MLP, then the heuristic alpha-beta, "
                                       "if it is missing)")
        p.add_argument("--seat", "--colour", "--color", dest="seat", default=0, metavar="SIDE",
                       type=side(("black", "b"), ("white", "w")),
                       help="your side: 0 or black (Black moves first), 1 or white; --colour is the same option")
        p.add_argument("--time", type=seconds(positive=True), default=2.0,
                       help="engine seconds per move for the default agent")
        p.add_argument("--seed", type=SEED, default=0)
        return p

    def __init__(self, game, args, stdin=None, stdout=None):
        spec, note = (args.agent, None) if args.agent else default_spec(args.time)
        self.spec = spec
        if note:
            print(note, file=stdout or sys.stdout, flush=True)
        super().__init__(game, argparse.Namespace(**{**vars(args), "agent": spec, "hint": None}), stdin, stdout)
        from games.checkers.agents import NetSearch
        self.hinter = NetSearch(game, getattr(getattr(self.agent, "searcher", None), "net", None), depth=6)

    def start(self) -> None:
        self.say(f"You play {NAMES[self.seat]} ({'b/B' if self.seat == 0 else 'w/W'}) against {self.spec}. "
                 "Type 'help' for commands.")

    def new_game(self, number: int):
        self.agent.reset(self.g, 1 - self.seat, self.rng)
        s = self.g.new_initial_state()
        self.say(self.g.render(s))
        return s

    def agent_move(self, s):
        t0 = time.perf_counter()
        m = self.agent.act(s)
        self.say(f"{NAMES[s.turn]} (engine) plays {self.g.format_move(s, m)}  [{time.perf_counter() - t0:.1f} s]")
        return m

    def moved(self, s) -> None:
        self.say(self.g.render(s))

    def game_over(self, s, number: int) -> None:
        o = self.g.outcome(s)
        if o.winner is None:
            self.say(f"result: draw ({o.reason}) after {self.decisions} plies")
        else:
            who = "you win" if o.winner == self.seat else "you lose"
            self.say(f"result: {who}: {NAMES[o.winner]} wins, {NAMES[1 - o.winner]} has no legal move, "
                     f"after {self.decisions} plies")

    def stopped(self, reason: str, s) -> None:
        self.say(f"result: game abandoned after {self.decisions} plies ({reason}); no result")

    # --- the human's turn ------------------------------------------------------------------------
    def turn_starts(self, s, moves):
        if moves[0].is_capture:
            self.say(f"you must capture: {self._listing(s, moves)}")
        return None

    def _listing(self, s, moves) -> str:
        return ", ".join(self.g.format_move(s, m) for m in moves)

    def prompt(self, s) -> str:
        return f"{NAMES[s.turn]} to move> "

    def words(self, s, moves):
        listing = lambda: self.moves_text(s, moves)  # noqa: E731
        return {"help": lambda: PLAY_HELP, "?": lambda: PLAY_HELP, "h": lambda: PLAY_HELP, "moves": listing,
                "list": listing, "m": listing, "board": lambda: self.g.render(s), "hint": lambda: self.hint_text(s)}

    def moves_text(self, s, moves) -> str:
        return ("you must capture: " if moves[0].is_capture else "legal moves: ") + self._listing(s, moves)

    def hint_text(self, s) -> str:
        rows = self.hinter.analyse(s)
        unit = "-1 lost .. +1 won" if self.hinter.scale == 1000.0 else "material, in men; +-1 = forced win/loss"
        lines = [f"engine's top moves (value for you: {unit}):"]
        lines += [f"  {i + 1}. {self.g.format_move(s, m):<12} {v:+.3f}" for i, (m, v) in enumerate(rows)]
        return "\n".join(lines)

    def parse(self, s, text: str, moves):
        try:
            return self.g.parse_move(s, text)
        except IllegalMoveError:
            if moves[0].is_capture and _looks_like_quiet_move(text):
                raise IllegalMoveError("capturing is compulsory; you must capture: "
                                       f"{self._listing(s, moves)}") from None
            raise

    def after_human(self, s, m) -> None:
        self.say(f"you play {self.g.format_move(s, m)}")
