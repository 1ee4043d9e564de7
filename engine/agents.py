"""Agents: anything with ``reset(game, player, rng)`` and ``act(state) -> move``; a searching agent may
also answer ``move_stats()`` (``MoveStats``), which the arena records with each game."""
from __future__ import annotations

from typing import Any, Protocol, runtime_checkable

import numpy as np

from engine.game import Game, State
from engine.params import typed_params
from engine.terminal import HumanAgent, QuitGame  # noqa: F401  (the human agent prompts through the play loop)


@runtime_checkable
class Agent(Protocol):
    name: str

    def reset(self, game: Game, player: int, rng: np.random.Generator) -> None:
        """Called before every game with the seat the agent plays and the rng it may use."""

    def act(self, state: State) -> Any:
        """Return a legal full move for ``state`` (a decision node of the agent's seat)."""


class MoveStats:
    """The totals of an agent's searches since its last ``reset``, for ``move_stats()`` (optional in the
    agent protocol): how many moves it searched, the depths they completed and their nodes, so that a
    match at a fixed time per move can say the depth each side reached. A move answered without a
    search (depth 0: an endgame database, a single legal move) is not counted."""

    def __init__(self) -> None:
        self.clear()

    def clear(self) -> None:
        self.searched, self.depth, self.nodes = 0, 0, 0

    def add(self, result: Any) -> None:
        """Count one ``SearchResult``."""
        if result is not None and int(result.depth) > 0:
            self.searched += 1
            self.depth += int(result.depth)
            self.nodes += int(result.nodes)

    def as_dict(self) -> dict[str, int]:
        return {"searched": self.searched, "depth": self.depth, "nodes": self.nodes}


class RandomAgent:
    """Uniformly random legal move (the floor of every ladder)."""

    name = "random"

    def reset(self, game: Game, player: int, rng: np.random.Generator) -> None:
        self.game, self.player, self.rng = game, player, rng

    def act(self, state: State) -> Any:
        moves = self.game.legal_moves(state)
        return moves[int(self.rng.integers(len(moves)))]


class SearchAgent:
    """A value function plus a search: plays the search's best move; ``analyse`` exposes the ranking."""

    def __init__(self, game: Game, search: Any, name: str = "search"):
        self.game, self.search, self.name = game, search, name
        self.stats = MoveStats()

    def reset(self, game: Game, player: int, rng: np.random.Generator) -> None:
        self.player, self.rng = player, rng
        self.search.reset()
        self.stats.clear()

    def analyse(self, state: State):
        return self.search.search(state)

    def act(self, state: State) -> Any:
        result = self.search.search(state)
        self.stats.add(result)
        return result.move

    def move_stats(self) -> dict[str, int]:
        return self.stats.as_dict()


@typed_params("agent random")
def make_random_agent(game: Game) -> RandomAgent:
    return RandomAgent()


@typed_params("agent human")
def make_human_agent(game: Game, hint: str | None = None) -> HumanAgent:
    """``human`` or ``human:hint=SPEC`` (the agent whose top moves ``hint`` shows; a hint spec with more
    than one parameter is bracketed: ``human:hint=[td:model=PATH,ply=2]``)."""
    from engine.registry import load_agent
    return HumanAgent(game, load_agent(game, hint) if hint else None)


def make_heuristic_agent(game: Game, **params: str) -> Any:
    """``heuristic[:key=value,...]``: the game's hand-written evaluation as an agent, for every game that
    has one (``Game.heuristic_agent(**params)``: 2048's one-ply heuristic, checkers' alpha-beta on the
    material evaluation, ``heuristic:depth=N``)."""
    from engine.game import TdplayError
    if not hasattr(game, "heuristic_agent"):   # a game written to the bare Game protocol
        raise TdplayError(f"{game.name} has no hand-written evaluation to play as 'heuristic'")
    return game.heuristic_agent(**params)


def build_search(game: Game, evaluate, ply: int, time_s: float | None = None,
                 keep: int = 8, margin: float | None = None):
    """The search a ``ply`` asks for on ``game``: Greedy at 1, Expectimax (chance games) or AlphaBeta."""
    from engine.search import AlphaBeta, Expectimax, Greedy, Limits
    from engine.game import TdplayError
    if ply < 1:
        raise TdplayError(f"ply must be at least 1, got {ply}")
    if ply == 1 and time_s is None:
        return Greedy(game, evaluate)
    if game.stochastic:
        return Expectimax(game, evaluate, Limits(depth=ply, time=time_s), filter_keep=keep, filter_margin=margin)
    return AlphaBeta(game, evaluate, Limits(depth=ply, time=time_s))


@typed_params("agent td")
def make_td_agent(game: Game, model: str | None = None, ply: int = 1, time: float | None = None, keep: int = 8,
                  margin: float | None = None) -> SearchAgent:
    """``td:model=PATH,ply=N[,time=S,keep=K,margin=M]``: a trained torch value net (run by its numba twin) + search."""
    from engine.game import TdplayError
    from engine.value import load_numba_model, make_evaluator
    ply_n, time_s = ply, time
    if model is None:
        model = game.default_model if hasattr(game, "default_model") else None
        if model is None:
            raise TdplayError("td agent needs model=PATH")
    net, info = load_numba_model(model, game=game.name)   # numpy weights; torch is not imported
    if not hasattr(game, "encoder"):
        raise TdplayError(f"{game.name} has no encoders for torch value nets")
    encoder = game.encoder(info["encoder"])
    # a game may run the whole search in its own kernels (tested equal to the generic search):
    # Game.make_search(net, ply, *, time_s, keep, margin, encoder) -> Search, or None to use ours
    search = (game.make_search(net, ply_n, time_s=time_s, keep=keep, margin=margin, encoder=info["encoder"])
              if hasattr(game, "make_search") else None)
    if search is None:
        evaluate = make_evaluator(encoder, net)
        search = build_search(game, evaluate, ply_n, time_s, keep, margin)
    return SearchAgent(game, search, name=f"td(ply={ply_n})")
