"""The one terminal play loop of ``tdplay play GAME``, and the hooks a game gives it.

``play(session)`` runs a match (one or more games) between a human at the terminal and an agent:
chance nodes, the human's turns (a prompt, the game's prompt words, then a move), the agent's turns,
and the result lines. What differs between games is a ``TerminalPlay`` subclass the game returns
from ``Game.terminal()``: its options (``parser``), the words its prompt takes (``words``: hint,
moves, board, help ...), how a typed move is read (``parse``), how chance is entered (backgammon's
dice typed from a real board), how its board and results are shown. The defaults below are the
generic play every game gets: the board and the legal moves each turn, ``hint``, ``moves``,
``help``, ``quit``.

Every session keeps the same rules: any input re-prompts with the reason instead of failing,
``quit`` / ``exit`` / ``q`` and the end of input stop the match (``stopped``), and the human's
opponent may itself be a ``human`` agent at the same terminal.
"""
from __future__ import annotations

import argparse
import sys
from typing import Any, Callable

import numpy as np

from engine.game import CHANCE, TERMINAL, Game, IllegalMoveError, State, TdplayError

QUIT_WORDS = ("quit", "exit", "q")


class TerminalPlay:
    """One match at the terminal; subclass and override the hooks a game needs.

    ``games`` is the number of games of the match; ``decisions`` counts the moves of the game in play.
    """

    quit_reason = "quit"            # what ``stopped`` is told when the human types quit
    unreadable_tail = ""            # added to "not accepted: could not read ..." (e.g. "; type 'help'")
    stop_on_interrupt = False       # Ctrl-C ends the game with its result lines (instead of the command)

    # --- options ---------------------------------------------------------------------------------
    @classmethod
    def parser(cls, game: Game) -> argparse.ArgumentParser:
        """The options of ``tdplay play GAME`` (its --help shows an example)."""
        from engine.inputs import SEED, Parser
        p = Parser(prog=f"tdplay play {game.name}", description=f"Play {game.name} against an agent in the terminal.",
                   epilog=f"example:\n  tdplay play {game.name} --agent random --seat 1",
                   formatter_class=argparse.RawDescriptionHelpFormatter)
        p.add_argument("--agent", default="random", help="the opponent's agent spec")
        p.add_argument("--seat", type=int, choices=(0, 1), default=0, help="your seat (0 moves first)")
        p.add_argument("--hint", help="agent spec used for 'hint' (default: the opponent, if it ranks moves)")
        p.add_argument("--seed", type=SEED, default=None)
        return p

    def __init__(self, game: Game, args: argparse.Namespace | None, stdin=None, stdout=None):
        """``args``: the parsed options (None: no options, as for the ``human`` agent's prompt)."""
        from engine.registry import load_agent
        args = args if args is not None else argparse.Namespace()
        self.g, self.args = game, args
        self.stdin, self.stdout = stdin or sys.stdin, stdout or sys.stdout
        self.rng = np.random.default_rng(getattr(args, "seed", None))
        self.games = 1
        self.decisions = 0
        self.seat = 0 if game.num_players == 1 else getattr(args, "seat", 0)
        self.agent = load_agent(game, args.agent) if getattr(args, "agent", None) else None
        hint = getattr(args, "hint", None)
        self.hinter = load_agent(game, hint) if hint else (self.agent if hasattr(self.agent, "analyse") else None)
        self.at_this_terminal(self.agent, self.hinter)
        self.agent_name = getattr(self.agent, "name", getattr(args, "agent", "agent"))

    def at_this_terminal(self, *agents: Any) -> None:
        """A ``human`` opponent (or hint agent) reads and writes where the session does."""
        for agent in agents:
            if isinstance(agent, HumanAgent):
                agent.stdin, agent.stdout = self.stdin, self.stdout

    # --- input and output ------------------------------------------------------------------------
    def say(self, text: str = "") -> None:
        print(text, file=self.stdout, flush=True)

    def read(self, prompt: str) -> str:
        """The next thing the human typed (a line); the end of input stops the match."""
        print(prompt, end="", file=self.stdout, flush=True)
        line = self.stdin.readline()
        if line == "":
            self.say("")
            raise QuitGame("end of input")
        return line.strip()

    def discard(self) -> None:
        """Forget what was typed ahead (after a rejected move)."""

    # --- the match -------------------------------------------------------------------------------
    def start(self) -> None:
        """Say what is about to be played."""
        self.say(f"{self.g.name}: you play seat {self.seat} against {self.agent_name}. Type 'help' for commands.")

    def new_game(self, number: int) -> State:
        """Reset the agents and return the first state of game ``number`` (0-based)."""
        self._reset(self.agent, 1 - self.seat if self.g.num_players > 1 else 0)
        if self.hinter is not None and self.hinter is not self.agent:
            self._reset(self.hinter, self.seat)
        return self.g.new_initial_state(self.rng)

    def _reset(self, agent: Any, player: int) -> None:
        if agent is not None:
            agent.reset(self.g, player, np.random.default_rng(self.rng.integers(2 ** 63)))

    def chance(self, s: State) -> State:
        return self.g.sample_chance(s, self.rng)

    def is_human(self, player: int) -> bool:
        return player == self.seat

    def agent_move(self, s: State) -> Any:
        """The agent's move, said as it is played."""
        m = self.agent.act(s)
        self.say(f"{self.agent_name} plays {self.g.format_move(s, m)}")
        return m

    def moved(self, s: State) -> None:
        """After every move (``s`` is the position it led to)."""

    def game_over(self, s: State, number: int) -> None:
        """The result lines of a finished game."""
        g, o = self.g, self.g.outcome(s)
        self.say(g.render(s))
        if g.num_players == 1:
            self.say(f"game over after {self.decisions} moves: score {o.returns[0]:,.0f} ({o.reason})")
        elif o.winner is None:
            self.say(f"draw ({o.reason}) after {self.decisions} moves")
        else:
            who = "you win" if o.winner == self.seat else "you lose"
            self.say(f"{who}: {o.reason}, {abs(o.returns[self.seat]):g} point(s), after {self.decisions} moves")

    def stopped(self, reason: str, s: State) -> None:
        """The match was stopped (quit, end of input, a human opponent quit)."""
        self.say(f"game abandoned ({reason})")

    # --- the human's turn ------------------------------------------------------------------------
    def turn_starts(self, s: State, moves: list) -> Any:
        """Before the prompt: show what the human needs; return a move to play it without asking."""
        self.say(self.g.render(s))
        self.say(self.moves_text(s, moves))
        return None

    def prompt(self, s: State) -> str:
        return "your move (or hint, moves, help, quit)> "

    def words(self, s: State, moves: list) -> dict[str, Callable[[], str]]:
        """Prompt word -> what it shows (each alias a key)."""
        show_help = lambda: ("type a move in standard notation, 'moves' to list them, 'hint' for the "  # noqa: E731
                             "engine's top five, 'quit' to stop")
        listing = lambda: self.moves_text(s, moves)  # noqa: E731
        return {"help": show_help, "?": show_help, "moves": listing, "list": listing,
                "hint": lambda: self.hint_text(s)}

    def moves_text(self, s: State, moves: list) -> str:
        return "legal moves: " + ", ".join(self.g.format_move(s, m) for m in moves)

    def hint_text(self, s: State) -> str:
        return HumanAgent(self.g, self.hinter).hint_text(s)

    def parse(self, s: State, text: str, moves: list) -> Any:
        """The move ``text`` names; IllegalMoveError with the reason otherwise."""
        return self.g.parse_move(s, text)

    def after_human(self, s: State, m: Any) -> None:
        """After the human's move is accepted (a coach's comment, an echo)."""


def ask(session: TerminalPlay, s: State) -> Any:
    """The human's move: prompt until a legal one is typed; prompt words answered on the way."""
    moves = list(session.g.legal_moves(s))
    forced = session.turn_starts(s, moves)
    if forced is not None:
        return forced
    while True:
        text = session.read(session.prompt(s))
        low = text.lower().strip()
        if not low:
            continue
        if low in QUIT_WORDS:
            raise QuitGame(session.quit_reason)
        word = session.words(s, moves).get(low)
        if word is not None:
            session.say(word())
            continue
        try:
            return session.parse(s, text, moves)
        except IllegalMoveError as e:
            session.discard()
            session.say(f"not accepted: {e}")
        except TdplayError:
            raise
        except Exception as e:  # noqa: BLE001 - any string re-prompts, never crashes the session
            session.discard()
            session.say(f"not accepted: could not read {text!r} ({type(e).__name__}){session.unreadable_tail}")


def play(session: TerminalPlay) -> int:
    """Run the session's match to its end (or until the human stops it); returns the exit code 0."""
    g = session.g
    session.start()
    s = None
    try:
        for number in range(session.games):
            s = session.new_game(number)
            session.decisions = 0
            while (player := g.current_player(s)) != TERMINAL:
                if player == CHANCE:
                    s = session.chance(s)
                    continue
                if session.is_human(player):
                    m = ask(session, s)
                    session.after_human(s, m)
                else:
                    m = session.agent_move(s)
                s = g.afterstate(s, m)
                session.decisions += 1
                session.moved(s)
            session.game_over(s, number)
    except QuitGame as e:        # the human quit, the input ended, or a human opponent quit
        session.stopped(str(e), s)
    except KeyboardInterrupt:
        if not session.stop_on_interrupt:
            raise
        session.stopped("interrupted", s)
    return 0


class QuitGame(Exception):
    """The human typed ``quit`` (or closed the input)."""


class HumanAgent:
    """Terminal player: shows the position and legal moves, re-prompts on bad input with the reason.

    Commands: a move in the game's notation, ``moves`` (list legal moves), ``hint`` (the helper
    agent's top five), ``help``, ``quit``. Any string is handled; end of input means quit."""

    name = "human"

    def __init__(self, game: Game, hint_agent: Any = None, stdin=None, stdout=None):
        import sys
        self.game, self.hint_agent = game, hint_agent
        self.stdin, self.stdout = stdin or sys.stdin, stdout or sys.stdout

    def reset(self, game: Game, player: int, rng: np.random.Generator) -> None:
        self.game, self.player, self.rng = game, player, rng
        if self.hint_agent is not None:
            self.hint_agent.reset(game, player, rng)

    def act(self, state: State) -> Any:
        """The move typed at the terminal: the prompt of ``tdplay play`` (engine.terminal), with its words."""
        session = TerminalPlay(self.game, None, stdin=self.stdin, stdout=self.stdout)
        session.hinter = self.hint_agent
        return ask(session, state)

    def hint_text(self, state: State) -> str:
        if self.hint_agent is None:
            return "no hint engine configured"
        if not hasattr(self.hint_agent, "analyse"):   # an agent that only chooses: its choice is the hint
            name = getattr(self.hint_agent, "name", "the hint agent")
            return f"{name} plays {self.game.format_move(state, self.hint_agent.act(state))} (it scores no moves)"
        result = self.hint_agent.analyse(state)
        rows = [f"  {i + 1}. {self.game.format_move(state, m):<24} {v:+.4f}"
                for i, (m, v) in enumerate(result.scores[:5])]
        return "engine's top moves (value for the side to move):\n" + "\n".join(rows)
