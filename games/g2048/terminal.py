"""2048's hooks for the terminal play loop (engine.terminal): arrow keys and w/a/s/d (single keys on a
terminal, one or more per line when piped), ``hint`` with the agent's value of every direction, and
``--watch``, where the agent plays and the human watches."""
from __future__ import annotations

import argparse
import math
import os
import re
import time

import numpy as np

from engine.game import IllegalMoveError, TdplayError
from engine.inputs import SEED, Parser, seconds
from engine.terminal import TerminalPlay

DEFAULT_MODEL = "models/2048/model.npz"

# WASD first (d = right, as in every 2048 clone), then the u/l/r letters and the words; "down" or "s" is down.
KEYS = {"w": 0, "up": 0, "u": 0, "↑": 0,
        "d": 1, "right": 1, "r": 1, "→": 1,
        "s": 2, "down": 2, "↓": 2,
        "a": 3, "left": 3, "l": 3, "←": 3}
ESCAPES = {"\x1b[A": "up", "\x1b[B": "down", "\x1b[C": "right", "\x1b[D": "left",
           "\x1bOA": "up", "\x1bOB": "down", "\x1bOC": "right", "\x1bOD": "left"}
_ESC = re.compile("|".join(re.escape(k) for k in ESCAPES))

HELP = """keys: arrow keys or w/a/s/d (d is right), or type up/down/left/right, u/l/r (several per line
  are played in turn, e.g. 'w w a');
  hint   the agent's move and the value of every move;   board   show the board again
  help   this text;   quit   stop (end of input quits too)"""


HINT_PLY = 5   # the deepest search that answers within a second: 33 ms a move on average, at most 0.15 s
#                (BENCHMARKS.md, time per move); 6 plies took up to 1.7 s


def default_agent_spec() -> str:
    """The shipped model at ``HINT_PLY`` plies when it exists, else ``heuristic``."""
    return f"ntuple:model={DEFAULT_MODEL},ply={HINT_PLY}" if os.path.isfile(DEFAULT_MODEL) else "heuristic"


def agent_values(agent, board: int) -> list[float]:
    """The agent's value of each direction (up, right, down, left; -inf if illegal)."""
    from games.g2048 import kernels as B
    from games.g2048.agents import HeuristicAgent, heuristic_score
    if hasattr(agent, "search") and hasattr(agent.search, "scores"):
        return agent.search.scores(board)
    vals = [-math.inf] * 4
    if isinstance(agent, HeuristicAgent):
        mask = B.legal_mask_int(board)
        for d in range(4):
            if (mask >> d) & 1:
                a, r = B.move_int(board, d)
                vals[d] = heuristic_score(a, r, agent.empty, agent.corner, agent.mono)
    return vals


class G2048Terminal(TerminalPlay):
    """One game of 2048: the human plays (line by line, or single keys on a terminal), or with
    ``--watch`` the agent plays with ``--delay`` seconds between moves."""

    stop_on_interrupt = True

    @classmethod
    def parser(cls, game) -> argparse.ArgumentParser:
        ap = Parser(prog="tdplay play 2048", formatter_class=argparse.RawDescriptionHelpFormatter,
                    description="Play 2048 in the terminal: arrow keys or w/a/s/d (single keys on a terminal,\n"
                    "one or more per line when the input is piped), 'hint' for the agent's move and values, 'help',\n"
                    "'quit'. --watch lets the agent play.\n\n"
                    "examples:\n  tdplay play 2048\n  tdplay play 2048 --watch --delay 0.05\n"
                    "  tdplay play 2048 --agent ntuple:model=models/2048/model.npz,ply=1 --watch\n"
                    "  printf 'w\\na\\nhint\\nquit\\n' | tdplay play 2048 --seed 1")
        ap.add_argument("--agent", metavar="SPEC", help=f"agent for hint and --watch (default {default_agent_spec()})")
        ap.add_argument("--watch", action="store_true", help="the agent plays; you watch")
        ap.add_argument("--delay", type=seconds(), default=0.2, help="seconds between the agent's moves with --watch")
        ap.add_argument("--seed", type=SEED, default=None, help="tile seed")
        ap.add_argument("--lines", action="store_true", help="read whole lines even on a terminal")
        return ap

    def __init__(self, game, args, stdin=None, stdout=None):
        if args.agent:
            from engine.registry import load_agent
            load_agent(game, args.agent)  # fail early on a bad spec
        super().__init__(game, argparse.Namespace(seed=args.seed), stdin, stdout)
        self.spec = args.agent or default_agent_spec()
        self.watch, self.delay = args.watch, max(0.0, float(args.delay))
        isatty = getattr(self.stdin, "isatty", lambda: False)()
        self.raw = False if args.lines else isatty
        self._agent = None
        self.pending: list[str] = []

    @property
    def player(self):
        """The agent of hint and --watch, loaded when first needed."""
        if self._agent is None:
            from engine.registry import load_agent
            self._agent = load_agent(self.g, self.spec)
            self._agent.reset(self.g, 0, np.random.default_rng(self.rng.integers(2 ** 63)))
        return self._agent

    # --- input -----------------------------------------------------------------------------------
    def _read_key(self) -> str:
        """One key press in cbreak mode (arrow keys arrive as 3-character escape sequences)."""
        import termios
        import tty
        from engine.agents import QuitGame
        fd = self.stdin.fileno()
        old = termios.tcgetattr(fd)
        try:
            tty.setcbreak(fd)
            ch = os.read(fd, 1).decode("utf-8", "replace")
            if ch == "\x1b":
                ch += os.read(fd, 2).decode("utf-8", "replace")
        finally:
            termios.tcsetattr(fd, termios.TCSADRAIN, old)
        if ch in ("", "\x04", "\x03"):
            raise QuitGame("end of input")
        return {"q": "quit", "?": "help", "h": "hint", "b": "board"}.get(ch, ESCAPES.get(ch, ch))

    def read(self, prompt: str) -> str:
        while not self.pending:
            if self.raw:
                print(prompt, end="", file=self.stdout, flush=True)
                key = self._read_key()
                self.say(key if key.isprintable() else repr(key))
                return key
            line = super().read(prompt)
            line = _ESC.sub(lambda m: f" {ESCAPES[m.group(0)]} ", line)
            self.pending = line.split()
        return self.pending.pop(0)

    def discard(self) -> None:
        self.pending.clear()

    # --- the game --------------------------------------------------------------------------------
    def start(self) -> None:
        who = f"{self.spec} plays" if self.watch else "you play"
        self.say(f"2048: {who}. Reach 2048 (and beyond); the game ends when no move is left."
                 + ("" if self.watch else " Type 'help' for keys."))

    def new_game(self, number: int):
        s = self.g.new_initial_state(self.rng)
        if self.watch:
            _ = self.player  # load before the first board
        return s

    def is_human(self, player: int) -> bool:
        return not self.watch

    def agent_move(self, s):
        self.say(self.g.render(s))
        d = self.player.act(s)
        self.say(f"{getattr(self.player, 'name', self.spec)} plays {self.g.format_move(s, d)}")
        if self.delay:
            time.sleep(self.delay)
        return d

    def game_over(self, s, number: int) -> None:
        self.stopped("no move left", s)

    def stopped(self, reason: str, s) -> None:
        self.say(self.g.render(s))
        self.say(f"game over ({reason}) after {self.decisions} moves: final score {s.score:,}, "
                 f"max tile {self.g.max_tile(s):,}")

    # --- the human's turn ------------------------------------------------------------------------
    def turn_starts(self, s, moves):
        self.say(self.g.render(s))
        return None

    def prompt(self, s) -> str:
        return "your move (arrows/wasd, hint, help, quit)> "

    def words(self, s, moves):
        return {"help": lambda: HELP, "?": lambda: HELP, "hint": lambda: self.hint_text(s),
                "board": lambda: self.g.render(s)}

    def hint_text(self, s) -> str:
        try:
            agent = self.player
        except TdplayError as e:
            return f"no hint: {e}"
        vals = agent_values(agent, s.board)
        best = agent.act(s)
        name = getattr(agent, "name", self.spec)
        parts = [f"{self.g.format_move(s, d)} {v:,.1f}" for d, v in enumerate(vals) if v > -math.inf]
        text = f"hint ({name}): {self.g.format_move(s, best)}"
        if parts:
            text += "   values: " + ", ".join(parts)
        return text

    def parse(self, s, text: str, moves):
        d = KEYS.get(text.lower().strip())
        if d is None:
            shown = text if text.isprintable() else repr(text)
            raise IllegalMoveError(f"{shown!s} is not a move; use the arrow keys, w/a/s/d (d = right), "
                                   f"up/down/left/right, or type 'help'")
        if d not in moves:
            legal = ", ".join(self.g.format_move(s, m) for m in moves)
            raise IllegalMoveError(f"{self.g.format_move(s, d)} changes nothing; legal moves: {legal}")
        return d
