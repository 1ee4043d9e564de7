"""Backgammon's hooks for the terminal play loop (engine.terminal): a match of ``--games`` games with a
running score, dice rolled by the computer or typed from a real board (``--dice manual``), the N-th
play of the list, ``hint`` with equities and ``--coach`` after each of the human's plays."""
from __future__ import annotations

import argparse
import os
import re

import numpy as np

from engine.agents import QuitGame
from engine.game import IllegalMoveError, TdplayError
from engine.inputs import COUNT, SEED, Parser, side
from engine.terminal import TerminalPlay

DEFAULT_MODEL = "models/backgammon/model.pt"
DEFAULT_AGENT = f"td:model={DEFAULT_MODEL},ply=2"

_DICE = re.compile(r"^\s*([1-6])\s*[-/,x ]?\s*([1-6])\s*$")

HELP = """commands:
  a move in gnubg notation, e.g. 24/18 13/11, bar/22, 6/off, 8/4(2), 13/7*  (pass if no play)
  N          the N-th play of the 'moves' list
  moves      list every legal play
  hint       the engine's top five plays with their equities, and the money cube decision
             you had before this roll (Janowski's formula on the net's cubeless chances)
  board      show the board again
  help       this text
  quit       stop (end of input quits too)"""


def parse_dice(text: str) -> tuple[int, int]:
    """``31``, ``3 1``, ``3-1``, ``3,1``, ``3/1`` -> (3, 1); TdplayError with the reason otherwise."""
    m = _DICE.match(text)
    if not m:
        raise TdplayError(f"{text.strip()!r} is not a roll: type two dice 1-6, e.g. 31, 3 1 or 3-1")
    return int(m.group(1)), int(m.group(2))


class BackgammonTerminal(TerminalPlay):
    """A match between the human and ``--agent`` (the hint/coach engine: ``--hint``, else the agent)."""

    unreadable_tail = "; type 'help'"

    @classmethod
    def parser(cls, game) -> argparse.ArgumentParser:
        ap = Parser(
            prog="tdplay play backgammon",
            description="Play backgammon against an agent in the terminal: type moves in gnubg notation "
                        "(24/18 13/11, bar/22, 6/off, 8/4(2)), or 'hint', 'moves', 'help', 'quit'.",
            epilog="examples:\n  tdplay play backgammon --coach\n"
                   "  tdplay play backgammon --agent td:model=models/backgammon/model.pt,ply=1 --seat O --games 3\n"
                   "  tdplay play backgammon --agent pubeval --dice manual",
            formatter_class=argparse.RawDescriptionHelpFormatter)
        ap.add_argument("--agent", default=DEFAULT_AGENT, help=f"the opponent (default {DEFAULT_AGENT})")
        ap.add_argument("--seat", type=side(("x",), ("o",)), default=0,
                        help="your side: 0 or X (the computer's opening die is the second), 1 or O")
        ap.add_argument("--dice", choices=("auto", "manual"), default="auto",
                        help="auto: the computer rolls; manual: type the dice rolled on a real board, for both sides")
        ap.add_argument("--coach", action="store_true", help="after each of your moves, show the equity lost vs the best play")
        ap.add_argument("--hint", metavar="SPEC", help="engine for hint / coach (default: the opponent, if it is a td agent)")
        ap.add_argument("--games", type=COUNT, default=1, help="games in the match (running score)")
        ap.add_argument("--seed", type=SEED, default=None, help="dice seed (auto dice)")
        return ap

    def __init__(self, game, args, stdin=None, stdout=None):
        if args.agent == DEFAULT_AGENT and not os.path.isfile(DEFAULT_MODEL):
            raise TdplayError(f"no trained model at {DEFAULT_MODEL}; pass an opponent with --agent, e.g. "
                              f"--agent pubeval or --agent td:model=runs/backgammon/model.pt,ply=2")
        super().__init__(game, args, stdin, stdout)
        self.agent.name = self.agent_name
        self.analyst = self.hinter
        self.manual, self.coach, self.games = args.dice == "manual", args.coach, args.games
        self.names = ["you", self.agent_name] if self.seat == 0 else [self.agent_name, "you"]
        self.score = [0, 0]   # human, agent

    def board(self, s) -> str:
        return self.g.render(s, player=self.seat, names=self.names)

    # --- the match -------------------------------------------------------------------------------
    def start(self) -> None:
        self.say(f"backgammon: you ({'X' if self.seat == 0 else 'O'}, player {self.seat}) vs "
                 f"{self.agent_name}; {self.games} game(s); dice {'entered by you' if self.manual else 'rolled by the computer'}"
                 f"{'; coach on' if self.coach else ''}. Type 'help' for commands.")

    def new_game(self, number: int):
        self.say(f"\n=== game {number + 1} of {self.games}")
        s = self.g.new_initial_state()
        self.agent.reset(self.g, 1 - self.seat, np.random.default_rng(self.rng.integers(2 ** 63)))
        if self.analyst is not None and self.analyst is not self.agent:
            self.analyst.reset(self.g, self.seat, np.random.default_rng(0))
        return s

    def chance(self, s):
        opening = s.turn < 0
        s = self.roll(s)
        if opening:
            who = "you" if s.turn == self.seat else self.agent_name
            self.say(f"opening roll {s.dice[0]}-{s.dice[1]}: {who} move{'' if who == 'you' else 's'} first")
        return s

    def roll(self, s):
        g = self.g
        if not self.manual:
            return g.sample_chance(s, self.rng)
        opening = s.turn < 0
        while True:
            if opening:
                text = self.read("opening roll: your die then the engine's die (e.g. 31)> ")
            else:
                who = "your" if s.turn == self.seat else f"{self.agent_name}'s"
                text = self.read(f"dice for {who} roll (e.g. 31, 3 1, 3-1)> ")
            low = text.lower()
            if low in ("quit", "exit", "q"):
                raise QuitGame("quit")
            if low in ("help", "?"):
                self.say("type the two dice as rolled on your board, e.g. 31, 3 1 or 3-1; 'quit' to stop")
                continue
            if low == "board":
                self.say(self.board(s))
                continue
            try:
                a, b = parse_dice(text)
            except TdplayError as e:
                self.say(f"not accepted: {e}")
                continue
            if opening:
                if a == b:
                    self.say("a tie: both dice are rolled again")
                    continue
                return g.apply_chance(s, (a, b) if self.seat == 0 else (b, a))
            return g.apply_chance(s, (a, b))

    def agent_move(self, s):
        m = self.agent.act(s)
        self.say(f"{self.agent_name} rolls {s.dice[0]}-{s.dice[1]} and plays {self.g.format_move(s, m)}")
        return m

    def game_over(self, s, number: int) -> None:
        o = self.g.outcome(s)
        pts, reason = int(o.returns[self.seat]), {"single": "single game"}.get(o.reason, o.reason)
        self.say(self.board(s))
        if pts > 0:
            self.score[0] += pts
            self.say(f"you win a {reason} ({pts} point{'s' if pts > 1 else ''})")
        else:
            self.score[1] += -pts
            self.say(f"{self.agent_name} wins a {reason} ({-pts} point{'s' if -pts > 1 else ''})")
        self.say(f"score after {number + 1} of {self.games}: you {self.score[0]}, {self.agent_name} {self.score[1]}")

    def stopped(self, reason: str, s) -> None:
        self.say(f"match stopped ({reason}); score: you {self.score[0]}, {self.agent_name} {self.score[1]}")

    # --- the human's turn ------------------------------------------------------------------------
    def turn_starts(self, s, moves):
        self.say(self.board(s))
        if len(moves) == 1:
            text = self.g.format_move(s, moves[0])
            self.say(f"you rolled {s.dice[0]}-{s.dice[1]}: "
                     + ("no legal play, you pass" if text == "pass" else f"the only legal play is {text}, played"))
            return moves[0]
        return None

    def prompt(self, s) -> str:
        return f"your move with {s.dice[0]}-{s.dice[1]} (or moves, hint, help, quit)> "

    def words(self, s, moves):
        listing = lambda: self.moves_text(s, moves)  # noqa: E731
        board = lambda: self.board(s)  # noqa: E731
        return {"help": lambda: HELP, "?": lambda: HELP, "h": lambda: HELP, "moves": listing, "list": listing,
                "m": listing, "hint": lambda: self.hint_text(s), "board": board}

    def moves_text(self, s, moves) -> str:
        return "legal plays:\n" + "\n".join(f"  {i + 1:>3}. {self.g.format_move(s, m)}" for i, m in enumerate(moves))

    def parse(self, s, text: str, moves):
        if text.isdigit():
            k = int(text)
            if 1 <= k <= len(moves):
                return moves[k - 1]
            raise IllegalMoveError(f"there are {len(moves)} legal plays; pick 1-{len(moves)} or type the move")
        try:
            return self.g.parse_move(s, text)
        except IllegalMoveError as e:
            msg = str(e)
            if "legal moves:" in msg and len(moves) > 8:
                msg = msg.split("; legal moves:")[0] + " (type 'moves' to list the legal plays)"
            raise IllegalMoveError(msg) from None

    def after_human(self, s, m) -> None:
        if self.coach:
            self.say(self.coach_text(s, m))

    # --- analysis --------------------------------------------------------------------------------
    def _analysis(self, s):
        if self.analyst is None or not hasattr(self.analyst, "analyse"):
            return None
        return self.analyst.analyse(s)

    def _choice(self, s):
        """The play of an analyst that only chooses (pubeval, gnubg, random): (its name, its play), or None."""
        if self.analyst is None or hasattr(self.analyst, "analyse"):
            return None
        return getattr(self.analyst, "name", "the hint agent"), self.analyst.act(s)

    def hint_text(self, s) -> str:
        choice = self._choice(s)
        if choice is not None:
            name, m = choice
            return f"{name} plays {self.g.format_move(s, m)} (it ranks no other plays, so no equities)"
        res = self._analysis(s)
        if res is None:
            return f"no hint: {self.agent_name} cannot analyse positions (use a td:... agent)"
        g = self.g
        rows = list(res.scores[:5])
        depth = getattr(res, "depth", 1)
        seen = {m for m, _ in rows}
        extra = [(m, v) for m, v in res.info.get("shallow", []) if m not in seen][:5 - len(rows)]
        best = rows[0][1]
        lines = [f"{self.agent_name}'s top plays ({self.value_label()}):"]
        for i, (m, v) in enumerate(rows):
            lines.append(f"  {i + 1}. {g.format_move(s, m):<26} {v:+.3f}  ({depth}-ply)"
                         + ("" if i == 0 else f"  {v - best:+.3f}"))
        for j, (m, v) in enumerate(extra):
            lines.append(f"  {len(rows) + j + 1}. {g.format_move(s, m):<26} {v:+.3f}  (1-ply; dropped by the filter)")
        cube = self.cube_text(s)
        if cube:
            lines.append(cube)
        return "\n".join(lines)

    def value_label(self) -> str:
        """What the hint's and coach's play values are."""
        return "equity for you, cubeless"

    def cube_text(self, s) -> str | None:
        """The money cube decision the player on roll had before this roll (the game itself is
        cubeless, so it is advice only): the cubeless heads of the position with that player to
        roll, i.e. the average over the 21 rolls of the heads of the net's best 1-ply play (the
        2-ply backup, ``search.two_ply_targets``), turned into cubeful equities by Janowski's
        formulas (``cube.py``), cube centred, x from the board. None where the hint engine is not
        the numba search on a backgammon net, or before the opening roll's play (no cube then)."""
        from .cube import CENTRED, cube_decision, cube_efficiency, format_decision, on_roll_heads
        from .search import BackgammonSearch, two_ply_targets
        search = getattr(self.analyst, "search", None)
        if not isinstance(search, BackgammonSearch) or s.turn not in (0, 1) \
                or s.board == self.g.new_initial_state().board:
            return None
        try:
            rows = np.frombuffer(s.board, np.int8).reshape(1, 2, 25)
            heads0 = two_ply_targets((search.W1, search.b1, search.W2, search.b2), rows,
                                     np.array([1 - s.turn], np.int64))[0]
        except TdplayError:
            return None
        heads = on_roll_heads(heads0, s.turn)
        d = cube_decision(heads, x=cube_efficiency(rows[0], s.turn), owner=CENTRED)
        return (f"{format_decision(d)}\n"
                f"  before this roll: win {d.p:.1%}, win gammon {heads[1]:.1%}, lose gammon {heads[3]:.1%}, "
                f"cubeless {d.cubeless:+.3f} (the net's best 1-ply play averaged over the 21 rolls); "
                f"doubled, the opponent should {d.response}")

    def coach_text(self, s, move) -> str:
        g = self.g
        choice = self._choice(s)
        if choice is not None:
            name, m = choice
            if m == move:
                return f"coach: {g.format_move(s, move)} is {name}'s play too"
            return f"coach: you played {g.format_move(s, move)}; {name} plays {g.format_move(s, m)}"
        res = self._analysis(s)
        if res is None:
            return f"coach: {self.agent_name} cannot analyse positions (use a td:... agent)"
        best_m, best_v = res.scores[0]
        mine = dict(res.scores).get(move)
        if mine is None and hasattr(getattr(self.analyst, "search", None), "evaluate_moves"):
            mine = float(self.analyst.search.evaluate_moves(s, [move])[0])
        depth = getattr(res, "depth", 1)
        if mine is None:
            return (f"coach: your play is outside {self.agent_name}'s candidates; its best is "
                    f"{g.format_move(s, best_m)} ({best_v:+.3f})")
        lost = max(0.0, best_v - mine)
        if move == best_m or lost < 1e-9:
            return f"coach: {g.format_move(s, move)} is the engine's best play ({mine:+.3f}, {depth}-ply)"
        return (f"coach: you played {g.format_move(s, move)} ({mine:+.3f}); best was "
                f"{g.format_move(s, best_m)} ({best_v:+.3f}): equity lost {lost:.3f} ({depth}-ply)")


CUBE_HELP = """at a cube decision:
  double     offer the cube (also: redouble, d)     roll   no double: roll the dice (also: r)
  take       accept a double (also: t)              pass   give up the game for the cube (also: drop)
  hint       the engine's cube decision with its no double / double, take / double, pass equities
  board, help, quit as at a play"""


class CubefulTerminal(BackgammonTerminal):
    """``tdplay play backgammon:cube=money``: the match with the doubling cube. Before each roll of yours
    with the cube available you double or roll; a double of the engine's you take or pass; ``hint``
    there gives the engine's cube decision and its three equities, and ``--coach`` says after each of
    your cube decisions what it cost by those equities."""

    def agent_move(self, s):
        if s.phase == 0:
            return super().agent_move(s)
        m = self.agent.act(s)
        if m.name == "double":
            self.say(f"{self.agent_name} doubles to {2 * s.cube}")
        elif m.name in ("take", "pass"):
            self.say(f"{self.agent_name} {'takes: the cube is at ' + str(2 * s.cube) if m.name == 'take' else 'passes'}")
        return m

    def turn_starts(self, s, moves):
        if s.phase == 0:
            return super().turn_starts(s, moves)
        self.say(self.board(s))
        return None

    def prompt(self, s) -> str:
        if s.phase == 1:
            return "double or roll (or hint, help, quit)> "
        if s.phase == 2:
            return f"{self.agent_name} doubles to {2 * s.cube}: take or pass (or hint, help, quit)> "
        return super().prompt(s)

    def words(self, s, moves):
        w = super().words(s, moves)
        if s.phase != 0:
            w.update({"help": lambda: CUBE_HELP, "?": lambda: CUBE_HELP, "h": lambda: CUBE_HELP})
        return w

    def parse(self, s, text: str, moves):
        if s.phase != 0:
            return self.g.parse_move(s, text)
        return super().parse(s, text, moves)

    def value_label(self) -> str:
        if self.g.match_length and getattr(self.analyst, "score_aware", False):
            return "your match-winning chance at this score, normalised: +1 = a single win, -1 = a single loss"
        return super().value_label()

    def _decision(self, s):
        decide = getattr(self.analyst, "decision", None)
        return decide(s) if decide is not None else None

    def hint_text(self, s) -> str:
        if s.phase == 0:
            return super().hint_text(s)
        from .cube import format_decision
        from .match import format_match_decision
        d = self._decision(s)
        if d is None:
            return f"no cube hint: {self.agent_name} takes no cube decisions from chances (use a td:... agent)"
        match = bool(self.g.match_length)
        if s.phase == 1:
            return format_match_decision(d) if match else format_decision(d)
        # the engine doubled: the taker's view is the doubler's equities turned round
        if match:
            return (f"take or pass: taking leaves you {100 * (1 - d.dt):.1f}% to win the match, passing "
                    f"{100 * (1 - d.dp):.1f}%; the proper response: {d.response}")
        return (f"take or pass: taking is worth {-d.dt:+.3f} to you, passing {-d.dp:+.3f} "
                f"(per unit of the cube before the double); the proper response: {d.response}")

    def cube_text(self, s) -> str | None:
        return None   # the cube is played here: its decisions come at the cube, not with the checker play

    def coach_text(self, s, move) -> str:
        if s.phase == 0:
            return super().coach_text(s, move)
        d = self._decision(s)
        if d is None:
            return f"coach: {self.agent_name} cannot judge cube decisions (use a td:... agent)"
        match = bool(self.g.match_length)
        turn = (lambda v: 1.0 - v) if match else (lambda v: -v)     # the taker's view of the doubler's value
        if s.phase == 1:
            mine = min(d.dt, d.dp) if move.name == "double" else d.nd
            best = max(d.nd, min(d.dt, d.dp)) if getattr(d, "can_double", True) else d.nd
            right = "double" if d.double else "roll"
        else:
            mine, best = (turn(d.dt) if move.name == "take" else turn(d.dp)), max(turn(d.dt), turn(d.dp))
            right = d.response
        lost = max(0.0, best - mine)
        if lost < 1e-9:
            return f"coach: {move.name} is right ({d.action})"
        unit = "of match-winning chance" if match else "equity per unit of the cube"
        amount = f"{100 * lost:.1f}%" if match else f"{lost:.3f}"
        return f"coach: you chose {move.name}; right was {right} ({d.action}): lost {amount} {unit}"

    def game_over(self, s, number: int) -> None:
        if self.g.match_length:
            o = self.g.outcome(s)
            self.say(self.board(s))
            won = o.winner == self.seat
            self.score[0 if won else 1] += 1
            self.say(f"{'you win' if won else self.agent_name + ' wins'} the {self.g.match_length}-point match"
                     f"{' (a double was passed)' if s.dropped >= 0 else ''}")
            self.say(f"matches after {number + 1} of {self.games}: you {self.score[0]}, {self.agent_name} {self.score[1]}")
            return
        if s.dropped >= 0:
            o = self.g.outcome(s)
            pts = int(o.returns[self.seat])
            self.say(self.board(s))
            if pts > 0:
                self.score[0] += pts
                self.say(f"{self.agent_name} passes: you win {pts} point{'s' if pts > 1 else ''}")
            else:
                self.score[1] += -pts
                self.say(f"you pass: {self.agent_name} wins {-pts} point{'s' if -pts > 1 else ''}")
            self.say(f"score after {number + 1} of {self.games}: you {self.score[0]}, {self.agent_name} {self.score[1]}")
            return
        super().game_over(s, number)
