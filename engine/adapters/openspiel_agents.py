"""OpenSpiel's bots as tdplay agents, and tdplay agents inside OpenSpiel's own games.

Agents (``make_openspiel_agent``; spec kind ``openspiel``):

- ``openspiel:bot=mcts,sims=N[,uct_c=C,rollouts=R]``: ``open_spiel.python.algorithms.mcts.MCTSBot``
  with ``RandomRolloutEvaluator``, searching our game through its ``tdplay_*`` pyspiel wrapper
  (``engine.adapters.openspiel_game``). Where a move is several sub-actions (backgammon doubles,
  checkers jump chains) the bot searches again for each sub-action until the player changes; the
  sub-actions are mapped back to our full move by the codec.
- ``openspiel:bot=random``: OpenSpiel's ``UniformRandomBot`` over the sub-actions.
  (``openspiel:mcts,sims=N`` / ``openspiel:random`` once the registry accepts a bare first word,
  see ``SPEC_POSITIONAL``.)

OpenSpiel's native games (``play_native``; ``eval.arena.native_match`` for a match): a tdplay agent
plays OpenSpiel's own ``backgammon``, ``checkers`` or ``2048``. At each of its turns the native state
is converted to ours (``NativeBridge.to_tdplay``; each game's bridge lives with its rules, e.g.
``games/checkers/openspiel_bridge.py``), the agent picks a full move, and the native actions that
play it are found by searching the native sub-actions until the player changes for the one whose
resulting board equals our afterstate.
"""
from __future__ import annotations

import math
import time
from typing import Any, Callable, Sequence

import numpy as np

from engine.adapters.codec import Turn, codec_for
from engine.game import Game, TdplayError
from engine.params import typed_params

SPEC_POSITIONAL = "bot"   # ``openspiel:mcts`` means ``openspiel:bot=mcts``


def openspiel_game_for(game: Game):
    """The ``tdplay_*`` pyspiel game that wraps ``game`` (same rules)."""
    import pyspiel

    import engine.adapters.openspiel_game  # noqa: F401  (registers the tdplay_* games)
    if game.openspiel_info() is None:
        raise TdplayError(f"{game.name} is not registered with OpenSpiel (it declares no openspiel_info)")
    return pyspiel.load_game(f"tdplay_{game.name}", game.openspiel_params())


def mcts_bot(os_game, sims: int, uct_c: float, rollouts: int, rs: np.random.RandomState):
    """OpenSpiel's ``MCTSBot`` with random rollouts on ``os_game``."""
    from open_spiel.python.algorithms import mcts
    evaluator = mcts.RandomRolloutEvaluator(n_rollouts=rollouts, random_state=rs)
    return mcts.MCTSBot(os_game, uct_c, sims, evaluator, random_state=rs, solve=False)


class OpenSpielBotAgent:
    """A tdplay agent that asks an OpenSpiel bot for each sub-action of its move."""

    def __init__(self, game: Game, bot: str = "mcts", sims: int = 100, uct_c: float = 2.0, rollouts: int = 1):
        self.game, self.bot_kind = game, bot
        self.sims, self.uct_c, self.rollouts = sims, uct_c, rollouts
        self.os_game = openspiel_game_for(game)
        self.codec = self.os_game.codec
        self.name = f"openspiel:{bot}" + (f",sims={sims}" if bot == "mcts" else "")

    def reset(self, game: Game, player: int, rng: np.random.Generator) -> None:
        self.player = player
        self.rs = np.random.RandomState(int(rng.integers(2 ** 31)))
        if self.bot_kind == "mcts":
            self.bot = mcts_bot(self.os_game, self.sims, self.uct_c, self.rollouts, self.rs)
        else:
            from open_spiel.python.bots.uniform_random import UniformRandomBot
            self.bot = UniformRandomBot(player, self.rs)

    def act(self, state: Any) -> Any:
        st = self.os_game.state_at(state)
        turn = Turn(self.codec, state)
        while True:
            a = int(self.bot.step(st))
            nxt = turn.push(a)
            if not isinstance(nxt, Turn):
                return nxt
            st.apply_action(a)
            turn = nxt


@typed_params("agent openspiel")
def make_openspiel_agent(game: Game, bot: str = "mcts", sims: int = 100, uct_c: float = 2.0,
                         rollouts: int = 1) -> OpenSpielBotAgent:
    """``openspiel:bot=mcts,sims=N[,uct_c=C,rollouts=R]`` or ``openspiel:bot=random``."""
    if bot == "mcts":
        if sims < 1 or rollouts < 1 or uct_c <= 0:
            raise TdplayError("agent openspiel: sims and rollouts must be >= 1 and uct_c > 0")
        return OpenSpielBotAgent(game, "mcts", sims, uct_c, rollouts)
    if bot == "random":
        return OpenSpielBotAgent(game, "random")
    raise TdplayError(f"agent openspiel: unknown bot {bot!r}; use mcts or random")


make_openspiel_agent.spec_positional = SPEC_POSITIONAL


# ------------------------------------------------------------------------------------------------
# tdplay agents in OpenSpiel's own games
# ------------------------------------------------------------------------------------------------
class NativeBridge:
    """Conversions between one OpenSpiel native game and ours."""

    os_name: str
    game: Game

    def to_tdplay(self, st) -> Any:
        """Our decision state for the native state ``st`` at the start of a player's turn."""
        raise NotImplementedError

    def board_key(self, st) -> Any:
        """The position of native state ``st`` in a form comparable with ``after_key``."""
        raise NotImplementedError

    def after_key(self, s: Any) -> Any:
        raise NotImplementedError

    def native_actions(self, st, s: Any, m: Any) -> list[int]:
        """The native actions that play our move ``m`` (from our state ``s`` = ``to_tdplay(st)``)."""
        return native_actions_for(self, st, self.after_key(self.game.afterstate(s, m)))

    def observe(self, st_before, st_after) -> None:
        """Follow a full move in the native game (for counters the native state does not show)."""

    def new_game(self) -> None:
        pass

    def native_state(self, os_game, s: Any):
        """A native state of position ``s`` (for matches from set openings); games whose native
        state cannot be set up from a position say so."""
        raise TdplayError(f"{self.os_name}: the native game cannot be set up at a given position")


def native_bridge(os_game_name: str) -> NativeBridge:
    """The bridge to OpenSpiel's native game of that name, from the tdplay game of the same name
    (its ``openspiel_bridge()``, kept with the game's rules in ``games/``)."""
    from engine.registry import load_game
    game = load_game(os_game_name)
    bridge = game.openspiel_bridge()
    if bridge is None:
        raise TdplayError(f"{os_game_name}: no bridge to an OpenSpiel native game")
    return bridge


def native_actions_for(bridge: NativeBridge, st, target) -> list[int]:
    """The native actions, from ``st`` until the player changes, that reach position ``target``."""
    player = st.current_player()

    def search(s, path):
        for a in s.legal_actions():
            child = s.child(a)
            if not child.is_terminal() and child.current_player() == player:
                found = search(child, path + [a])
                if found is not None:
                    return found
            elif bridge.board_key(child) == target:
                return path + [a]
        return None

    found = search(st, [])
    if found is None:
        raise TdplayError(f"{bridge.os_name}: the native game has no play reaching our move's position")
    return found


def play_native(bridge: NativeBridge, seats: Sequence[Any], os_game, rng: np.random.Generator,
                max_actions: int = 100_000, start: Any = None) -> tuple[list[float], int]:
    """Play one game of OpenSpiel's native game, from its initial state or from our position
    ``start``. ``seats[p]`` is a tdplay agent (``act``) or an OpenSpiel bot (``step``). Returns
    (native returns, our-agent moves played)."""
    bridge.new_game()
    g = bridge.game
    st = os_game.new_initial_state() if start is None else bridge.native_state(os_game, start)
    for p, agent in enumerate(seats):
        if hasattr(agent, "act"):
            agent.reset(g, p, np.random.default_rng(rng.integers(2 ** 63)))
    moves = 0
    for _ in range(max_actions):
        if st.is_terminal():
            return list(st.returns()), moves
        if st.is_chance_node():
            acts, probs = zip(*st.chance_outcomes())
            st.apply_action(int(rng.choice(acts, p=np.asarray(probs) / sum(probs))))
            continue
        p = st.current_player()
        agent = seats[p]
        before = st.clone()
        if hasattr(agent, "act"):
            s = bridge.to_tdplay(st)
            for a in bridge.native_actions(st, s, agent.act(s)):
                st.apply_action(a)
            moves += 1
        else:
            while not st.is_terminal() and st.current_player() == p and not st.is_chance_node():
                st.apply_action(int(agent.step(st)))
        bridge.observe(before, st)
    raise TdplayError(f"{bridge.os_name}: game exceeded {max_actions} actions")
