"""Sub-action codecs: our full plays <-> fixed ``Discrete(N)`` action ids, game-agnostic part.

The engine only knows full plays (a whole backgammon roll, a whole jump chain). Libraries such as
OpenSpiel and PettingZoo want a fixed action set and, in some games, several actions per play. A
codec describes that split for one game:

- ``plans(s)`` maps every *sequence* of action ids that plays a full move in decision state ``s``
  to that move (several sequences may reach the same move). The sequences of one state are
  prefix-free, so a sequence is complete exactly when it is a key.
- ``partial_state(s, prefix)`` is the position with the sub-actions of ``prefix`` played (same
  player to move); adapters observe and render it.
- ``chance_id`` / ``chance_outcome`` number the chance outcomes (``0 <= id < max_chance_outcomes``).

``Turn`` walks one player's turn action by action and is what every adapter uses. Per-game codecs
live in ``games/<game>/codec.py``; ``codec_for(game)`` finds them by game name.
"""
from __future__ import annotations

from typing import Any, Callable, Protocol, Sequence

import numpy as np

from engine.game import Game, IllegalMoveError, TdplayError

State = Any
Move = Any


class Codec(Protocol):
    game: Game
    num_actions: int                 # size of the fixed action space
    max_chance_outcomes: int
    max_actions_per_move: int        # the longest sequence ``plans`` can return

    def plans(self, s: State) -> dict[tuple[int, ...], Move]: ...
    def partial_state(self, s: State, prefix: tuple[int, ...]) -> State: ...
    def action_to_string(self, s: State, prefix: tuple[int, ...], a: int) -> str: ...
    def chance_id(self, a: State, outcome: Any) -> int: ...
    def chance_outcome(self, a: State, cid: int) -> Any: ...


class CodecBase:
    """Defaults: a state's own chance node comes first (``initial_state``); chance ids by table."""

    max_chance_outcomes = 0

    def initial_state(self) -> State:
        return self.game.new_initial_state(None)

    def apply_chance_id(self, a: State, cid: int) -> State:
        return self.game.apply_chance(a, self.chance_outcome(a, cid))

    def chance_actions(self, a: State) -> list[tuple[int, float]]:
        """``[(chance id, probability)]`` sorted by id."""
        return sorted((self.chance_id(a, c), float(p)) for c, p in self.game.chance_outcomes(a))

    def chance_to_string(self, a: State, cid: int) -> str:
        return f"chance {self.chance_outcome(a, cid)}"

    def actions_for(self, s: State, move: Move) -> tuple[int, ...]:
        """One action sequence that plays ``move`` in ``s`` (the smallest)."""
        seqs = [seq for seq, m in self.plans(s).items() if m == move]
        if not seqs:
            raise IllegalMoveError(f"{self.game.name}: no action sequence plays {move!r}")
        return min(seqs)


class Turn:
    """One player's turn in progress: the decision state, the sub-actions played so far, and the
    plans still consistent with them. ``push(a)`` returns the next ``Turn`` or, when ``a`` completes
    a play, the full move."""

    __slots__ = ("codec", "state", "prefix", "_plans")

    def __init__(self, codec: Codec, state: State, prefix: tuple[int, ...] = (),
                 plans: dict[tuple[int, ...], Move] | None = None):
        self.codec, self.state, self.prefix = codec, state, tuple(prefix)
        if plans is None:
            plans = codec.plans(state)
            if not plans:
                raise TdplayError(f"{codec.game.name}: no legal action in a decision state")
            k = len(self.prefix)
            plans = {seq: m for seq, m in plans.items() if seq[:k] == self.prefix}
            if not plans:
                raise IllegalMoveError(f"no play starts with actions {self.prefix}")
        self._plans = plans

    def __deepcopy__(self, memo):   # immutable: push() returns a new Turn
        return self

    def __reduce__(self):
        return (Turn, (self.codec, self.state, self.prefix))

    def legal_actions(self) -> list[int]:
        k = len(self.prefix)
        return sorted({seq[k] for seq in self._plans})

    def push(self, a: int) -> "Turn | Move":
        a = int(a)
        seq = self.prefix + (a,)
        done = self._plans.get(seq)
        if done is not None:
            return done
        k = len(self.prefix)
        rest = {s: m for s, m in self._plans.items() if s[k] == a}
        if not rest:
            legal = self.legal_actions()
            raise IllegalMoveError(f"illegal action {a}; legal actions: {legal}")
        return Turn(self.codec, self.state, seq, rest)

    def partial_state(self) -> State:
        return self.codec.partial_state(self.state, self.prefix) if self.prefix else self.state

    def action_to_string(self, a: int) -> str:
        return self.codec.action_to_string(self.state, self.prefix, int(a))

    def moves(self) -> list[Move]:
        """The full moves still reachable."""
        out: list[Move] = []
        for m in self._plans.values():
            if m not in out:
                out.append(m)
        return out


def action_mask(actions: Sequence[int], n: int) -> np.ndarray:
    mask = np.zeros(n, np.int8)
    mask[list(actions)] = 1
    return mask


def codec_for(game: Game) -> Codec:
    """The game's fixed-action codec (``Game.codec``), or one line saying it has none."""
    codec = game.codec() if hasattr(game, "codec") else None
    if codec is None:
        raise TdplayError(f"{game.name} has no fixed-action codec, so OpenSpiel and PettingZoo cannot play it")
    return codec
