"""The one game protocol every tdplay game implements.

A game is a set of pure functions over immutable states. The cycle shared by all games is

    state --(a full move)--> afterstate --(chance, or the opponent)--> next state

so ``afterstate`` is first class: it never mutates its input and, unless ``check=False`` is passed
(only search and training do that, with moves taken from ``legal_moves``), it verifies legality.

Conventions stated once:
- ``current_player(s)`` is 0 or 1 at a decision node, ``CHANCE`` at a chance node and ``TERMINAL``
  when the game is over.
- A move is always a *full play* (all dice of a roll, a whole jump chain, one slide); ``legal_moves``
  returns one move per distinct afterstate. A forced pass is a legal move too.
- ``Outcome.returns`` is indexed by player; for two-player games it is zero-sum.
- Values handed to and returned by search are *player-0 returns* (the expected final
  ``returns[0]``, plus the rewards still to come for one-player games); search converts them to
  the mover's view in one place (``engine.search.for_player``).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Callable, Hashable, Protocol, Sequence, runtime_checkable

import numpy as np

CHANCE = -1
TERMINAL = -2

State = Any
Move = Any
ChanceOutcome = Any


class TdplayError(Exception):
    """Base of every error tdplay reports to a user as one clear line."""


class IllegalMoveError(TdplayError, ValueError):
    """A move string that does not parse, or a move that is not legal in the position."""


class InvalidPositionError(TdplayError, ValueError):
    """Malformed position text (position ID, FEN, board string)."""


def caused_by_interrupt(e: BaseException) -> bool:
    """True if ``e`` is a KeyboardInterrupt or was raised because of one (its ``__cause__`` or
    ``__context__`` chain holds one). Ctrl-C, or a kill the command turns into one, that lands while
    numba runs Python code (an ``objmode`` block) comes out of the kernel as a SystemError caused by
    the KeyboardInterrupt; such an error is the user's interrupt, never an agent's failure."""
    seen: set[int] = set()
    x: BaseException | None = e
    while x is not None and id(x) not in seen:
        if isinstance(x, KeyboardInterrupt):
            return True
        seen.add(id(x))
        x = x.__cause__ or x.__context__
    return False


@dataclass(frozen=True)
class Outcome:
    """How a game ended: per-player returns, the winner (None for a draw or a one-player game) and why."""

    returns: tuple[float, ...]
    winner: int | None
    reason: str


def resolve(path: str) -> Any:
    """The object a ``"module:attr.attr"`` path names (an entry point's or a game plugin's), imported now;
    one line if this installation lacks it."""
    from importlib import import_module
    module, _, attr = path.partition(":")
    try:
        obj: Any = import_module(module)
        for part in attr.split("."):
            obj = getattr(obj, part)
    except (ImportError, AttributeError) as e:
        raise TdplayError(f"{path} is not available in this installation ({e})") from None
    return obj


@dataclass(frozen=True)
class OpenSpielInfo:
    """What OpenSpiel's registration of a game needs beyond the Game protocol (``Game.openspiel_info``)."""

    long_name: str
    min_utility: float
    max_utility: float
    params: dict[str, Any] = field(default_factory=dict)   # its parameters and their defaults
    actions_per_move: int = 1     # the most sub-actions one full move takes (bounds the game length)


@dataclass(frozen=True)
class RecordExport:
    """One export format of arena records (``Game.record_exports``): ``write(game, records) -> text``;
    ``per_pair``: one file per pair of seats (``pair<N><suffix>``); ``per_record``: one file per record
    (``game<ID><suffix>``: a backgammon match is one record and one file); else one file (``games<suffix>``)."""

    write: Callable[[Any, Sequence[dict]], str]
    suffix: str
    per_pair: bool = False
    per_record: bool = False


@runtime_checkable
class Game(Protocol):
    name: str
    num_players: int
    stochastic: bool
    max_game_length: int  # a bound on the number of decisions in one game, used by tests and arenas

    def new_initial_state(self, rng: np.random.Generator | None = None) -> State: ...
    def current_player(self, s: State) -> int: ...
    def legal_moves(self, s: State) -> Sequence[Move]: ...
    def afterstate(self, s: State, m: Move, *, check: bool = True) -> State: ...
    def move_reward(self, s: State, m: Move) -> float: ...
    def chance_outcomes(self, a: State) -> Sequence[tuple[ChanceOutcome, float]]: ...
    def apply_chance(self, a: State, c: ChanceOutcome) -> State: ...
    def sample_chance(self, a: State, rng: np.random.Generator) -> State: ...
    def outcome(self, s: State) -> Outcome | None: ...
    def key(self, s: State) -> Hashable: ...
    def to_text(self, s: State) -> str: ...
    def from_text(self, text: str) -> State: ...
    def render(self, s: State) -> str: ...
    def format_move(self, s: State, m: Move) -> str: ...
    def parse_move(self, s: State, text: str) -> Move:
        """The legal move that ``text`` names, or IllegalMoveError: never a move that is not legal
        (a replay applies parsed moves without checking them again)."""

    def encoder(self, name: str | None = None) -> Any:
        """The game's versioned feature encoder (engine.encoding.Encoder); the default if no name."""


class GameBase:
    """Default implementations shared by the concrete games (subclass and override for speed)."""

    name = "abstract"
    num_players = 2
    stochastic = False
    max_game_length = 10_000
    # ---- capabilities ------------------------------------------------------------------------
    # What only some games have, declared here once with its default, so that the engine's adapters,
    # eval and scripts ask the game and keep no table of games (in the spirit of OpenSpiel's
    # GameType/GameInfo). A game overrides a method where it has logic of its own, or names the object
    # that provides a capability in ``plugins`` ("module:attr", imported on first use, so that loading
    # a game stays cheap and its rules module imports none of the modules built on it):
    #   commands   dict word -> engine.commands.GameCommand: its subcommands (perft, moves, bench ...)
    #   terminal   an engine.terminal.TerminalPlay subclass: its hooks for ``tdplay play``
    #   demo       demo(games, seed, services): its part of ``tdplay demo``
    #   warmup     warmup(game): compile its kernels (``tdplay warmup``)
    #   codec      codec(game) -> engine.adapters.codec.Codec: fixed actions for OpenSpiel / PettingZoo
    #   openspiel_bridge   bridge() -> engine.adapters.openspiel_agents.NativeBridge: OpenSpiel's own game
    #   records    {format: engine.game.RecordExport}: exports of its arena records (PDN, .mat)
    #   encoder    encoder(game, name) -> its versioned feature encoder for torch value nets
    #   make_search        make_search(game, net, ply, *, time_s, keep, margin, encoder) -> a fast search
    #   heuristic_agent    heuristic_agent(game, **params) -> its hand-written evaluation as an agent
    #   default_openings   default_openings(game) -> the position texts tournaments start from
    #   agents     {kind: factory(game, **params)}: agent kinds only this game has (``alphabeta`` for
    #              checkers, ``ntuple`` for 2048, ``pubeval``); its kinds come before the common ones
    #   learner    make_learner(game, **settings) -> (Learner, run defaults): ``tdplay train GAME``
    #              (a game without one trains with the generic torch learner on its ``encoder``)
    #   ntuple_board       an engine.ntuple.NTupleBoard: its cells, symmetries and numba afterstate
    #              expansion, for the general n-tuple learner (``"learner": "training.ntuple_learner:make_learner"``)
    plugins: dict[str, str] = {}
    # the default model file of its ``td`` agent (None: ``model=PATH`` is required)
    default_model: str | None = None

    def plugin(self, capability: str) -> Any:
        """The object ``plugins[capability]`` names, or None when the game has no such capability."""
        path = self.plugins.get(capability)
        return resolve(path) if path is not None else None

    def agents(self) -> dict[str, Any]:
        """The agent kinds only this game has, kind -> ``factory(game, **params)`` (``load_agent`` looks here
        before the common kinds, so two games may each have their own ``alphabeta``)."""
        return dict(self.plugin("agents") or {})

    def learner(self) -> Any:
        """The game's own self-play learner factory, ``make_learner(game, **settings) -> (Learner,
        defaults)``; None: ``tdplay train`` uses the generic torch TD(λ) learner on the game's encoder."""
        return self.plugin("learner")

    def ntuple_board(self) -> Any:
        """The game as the general n-tuple learner sees it (``engine.ntuple.NTupleBoard``); None if it has none."""
        return self.plugin("ntuple_board")

    def commands(self) -> dict[str, Any]:
        """The game's own subcommands (``tdplay WORD GAME ...``: perft, moves, bench, convert), word ->
        ``engine.commands.GameCommand``; ``tdplay WORD --help`` lists the games that have WORD."""
        return dict(self.plugin("commands") or {})

    def terminal(self) -> Any:
        """The game's hooks for ``tdplay play GAME``: an ``engine.terminal.TerminalPlay`` subclass (its
        options, board, prompt words, chance entry, result lines) that the one terminal play loop runs;
        None: the loop's generic hooks (the board, legal moves, hint, help, quit)."""
        return self.plugin("terminal")

    def demo(self, games: int | None, seed: int, services: Any) -> bool:
        """``tdplay demo``'s part for this game: short matches of its shipped agents (and any training)
        through the arena and trainer in ``services`` (engine.commands.Services); ``games`` None means
        the game's own default. Returns whether it showed anything."""
        show = self.plugin("demo")
        if show is None:
            return False
        show(games, seed, services)
        return True

    def codec(self) -> Any:
        """The fixed-action codec (``engine.adapters.codec.Codec``) through which OpenSpiel and
        PettingZoo see the game's full moves as sub-actions; None if it has none."""
        make = self.plugin("codec")
        return make(self) if make is not None else None

    def openspiel_info(self) -> "OpenSpielInfo | None":
        """How the game is registered with OpenSpiel as ``tdplay_<name>`` (utility bounds, parameters,
        sub-actions per move); None: not registered. A game with a codec should have one."""
        return None

    def openspiel_params(self) -> dict[str, Any]:
        """This instance's values of the parameters ``openspiel_info().params`` declares."""
        info = self.openspiel_info()
        return {k: getattr(self, k) for k in (info.params if info else {})}

    def openspiel_bridge(self) -> Any:
        """The bridge to OpenSpiel's native game of the same rules (engine.adapters.openspiel_agents.
        NativeBridge), for native agents and cross-checks; None if OpenSpiel has no such game."""
        make = self.plugin("openspiel_bridge")
        return make() if make is not None else None

    def record_exports(self) -> dict[str, "RecordExport"]:
        """The formats its arena records export to (``tdplay arena`` writes them beside the results,
        ``tdplay replay --export FORMAT`` prints one game): format name -> RecordExport."""
        return dict(self.plugin("records") or {})

    def summary(self, s: State) -> dict[str, Any]:
        """Figures of a finished game kept in its tournament record beside the outcome (2048's top
        tile); JSON numbers only. Default: none."""
        return {}

    def default_openings(self) -> list[str] | None:
        """Position texts two-player tournaments start from, one pair of games each, unless the user
        gives ``--openings`` (checkers' three-move ballots); None: the initial position."""
        make = self.plugin("default_openings")
        return make(self) if make is not None else None

    def encoder(self, name: str | None = None) -> Any:
        """The game's versioned feature encoder by name (the default if None), for torch value nets."""
        make = self.plugin("encoder")
        if make is None:
            raise TdplayError(f"{self.name} has no encoders for torch value nets")
        return make(self, name)

    def make_search(self, net: Any, ply: int, *, time_s: float | None = None, keep: int | None = None,
                    margin: float | None = None, encoder: str | None = None) -> Any:
        """A search the game runs in its own kernels for a ``td`` agent's net (tested equal to the generic
        ``engine.search`` on the same positions), or None to use the generic search."""
        make = self.plugin("make_search")
        return (make(self, net, ply, time_s=time_s, keep=keep, margin=margin, encoder=encoder)
                if make is not None else None)

    def heuristic_agent(self, **params: Any) -> Any:
        """The game's hand-written evaluation as the ``heuristic`` agent."""
        make = self.plugin("heuristic_agent")
        if make is None:
            raise TdplayError(f"{self.name} has no hand-written evaluation to play as 'heuristic'")
        return make(self, **params)

    def move_reward(self, s: State, m: Move) -> float:
        return 0.0

    def chance_outcomes(self, a: State) -> Sequence[tuple[ChanceOutcome, float]]:
        raise TdplayError(f"{self.name} has no chance nodes")

    def apply_chance(self, a: State, c: ChanceOutcome) -> State:
        raise TdplayError(f"{self.name} has no chance nodes")

    def sample_chance(self, a: State, rng: np.random.Generator) -> State:
        outcomes = self.chance_outcomes(a)
        probs = np.fromiter((p for _, p in outcomes), dtype=np.float64, count=len(outcomes))
        i = int(np.searchsorted(np.cumsum(probs), rng.random() * probs.sum(), side="right"))
        return self.apply_chance(a, outcomes[min(i, len(outcomes) - 1)][0])

    def check_move(self, s: State, m: Move) -> None:
        """Raise IllegalMoveError unless ``m`` is one of ``legal_moves(s)``."""
        if self.current_player(s) < 0:
            raise IllegalMoveError("no move can be made: it is not a player's turn")
        if m not in list(self.legal_moves(s)):
            raise IllegalMoveError(f"illegal move {m!r}")

    def parse_move(self, s: State, text: str) -> Move:
        """Default: match the text against the formatted legal moves (case and spaces ignored)."""
        moves = list(self.legal_moves(s))
        wanted = " ".join(str(text).lower().split())
        for m in moves:
            if " ".join(self.format_move(s, m).lower().split()) == wanted:
                return m
        legal = ", ".join(self.format_move(s, m) for m in moves) or "none"
        raise IllegalMoveError(f"illegal or unknown move {text!r}; legal moves: {legal}")

    def render(self, s: State) -> str:
        return self.to_text(s)

    def warmup(self) -> None:
        """Compile (or load from the numba cache) the game's kernels on tiny inputs, as ``tdplay
        warmup`` does for every game (engine.kernel_cache). A game with kernels beyond its rules
        (search, learner, encoding) names a ``warmup(game)`` that runs each of them once in
        ``plugins``; the default plays one random game."""
        run = self.plugin("warmup")
        if run is not None:
            run(self)
        else:
            play_random_game(self, np.random.default_rng(0))


def play_random_game(game: Game, rng: np.random.Generator, max_decisions: int | None = None) -> list[State]:
    """Play one uniformly random game; returns every state visited (decision, chance and terminal)."""
    s = game.new_initial_state(rng)
    states = [s]
    decisions = 0
    limit = max_decisions if max_decisions is not None else game.max_game_length
    while True:
        p = game.current_player(s)
        if p == TERMINAL:
            return states
        if p == CHANCE:
            s = game.sample_chance(s, rng)
        else:
            moves = game.legal_moves(s)
            s = game.afterstate(s, moves[int(rng.integers(len(moves)))], check=False)
            decisions += 1
            if decisions > limit:
                raise TdplayError(f"{game.name}: random game exceeded {limit} decisions")
        states.append(s)
