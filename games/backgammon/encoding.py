"""The TD-Gammon encoder ``tesauro198_v1``, its successor ``tesauro200_v2`` (two backgammon flags and
consistent heads), ``tesauro211_v3`` (v2 and 11 hand-made features) and the heads' equity reducer.

Perspective: a fixed player-0 view with two side-to-move units. The value function's heads are
probabilities from player 0's view, ``HEADS = (win, win_gammon, win_backgammon, lose_gammon,
lose_backgammon)`` (win = P(player 0 wins); the gammon heads include backgammons). A state's
side-to-move units name ``State.turn``: the player on roll at a decision, the player to roll next at
a chance node, so an afterstate (after a play, opponent to roll) encodes the opponent as to move.
"""
from __future__ import annotations

from typing import Any, Sequence

import numpy as np

from engine.game import Outcome, TdplayError

from . import kernels as K
from .game import OPENING, State

HEADS = ("win", "win_gammon", "win_backgammon", "lose_gammon", "lose_backgammon")


def equity(heads: np.ndarray) -> np.ndarray:
    """Player-0 cubeless money equity of heads (..., 5): 2w - 1 + (wg - lg) + (wbg - lbg).

    With exact 0/1 heads this is the game's points for player 0 (+-1, +-2, +-3)."""
    h = np.asarray(heads, dtype=np.float64)
    return 2.0 * h[..., 0] - 1.0 + (h[..., 1] - h[..., 3]) + (h[..., 2] - h[..., 4])


def outcome_targets(outcome: Outcome) -> np.ndarray:
    """0/1 head values of a finished game."""
    t = np.zeros(5, np.float32)
    pts = abs(outcome.returns[0])
    if outcome.winner == 0:
        t[0] = 1.0
        t[1] = float(pts >= 2)
        t[2] = float(pts >= 3)
    else:
        t[3] = float(pts >= 2)
        t[4] = float(pts >= 3)
    return t


class Tesauro198:
    """TD-Gammon's 198 inputs (see ``kernels.encode_row`` for the exact layout).

    Per point (in player 0's numbering 1..24) and colour: [n>=1, n>=2, n>=3, (n-3)/2 if n>3 else 0]
    (2 x 96), bar n/2 (2), borne off n/15 (2), player 0 / player 1 to move (2)."""

    name = "tesauro198_v1"
    game = "backgammon"
    size = K.N_INPUTS
    heads = HEADS

    def encode(self, states: Sequence[State]) -> np.ndarray:
        boards, turns = _boards(states)
        out = np.empty((len(states), self.size), np.float32)
        K.encode_batch(boards, turns, out)
        return out

    def values(self, heads: np.ndarray, states: Sequence[State]) -> np.ndarray:
        return equity(heads)

    def targets(self, outcome: Outcome, state: State) -> np.ndarray:
        return outcome_targets(outcome)


class Tesauro200(Tesauro198):
    """``tesauro198_v1``'s inputs and two more, 1 if player 0 / player 1 can still be backgammoned
    (``kernels.can_be_backgammoned``); its heads are made consistent before use
    (``kernels.make_consistent``: a gammon never above the win, a backgammon never above the gammon,
    none once the loser has borne off a checker, none in a race for a side out of the winner's home
    board) — the inputs and overrides of the published raw-input reference nets."""

    name = "tesauro200_v2"
    size = K.N_INPUTS_V2       # encode: Tesauro198's, the kernels pick the layout by the row length

    def values(self, heads: np.ndarray, states: Sequence[State]) -> np.ndarray:
        return equity(consistent_heads(heads, states))


class Tesauro211(Tesauro200):
    """``tesauro200_v2``'s 200 inputs (its heads made consistent the same way) and 11 hand-made
    features in the spirit of TD-Gammon 2 / gnubg's inputs (``kernels.features_v3``), each player 0's
    then player 1's, all in about [0, 1]:

    * [200] / [201] pip count / 167 (the starting count; the bar counts 25);
    * [202] contact: 1 while some checker still has to pass one of the other side's (``in_contact``);
    * [203] / [204] shots: the fraction of the 36 rolls with which the *other* side, rolling next,
      has a legal play that hits at least one of this side's blots (direct and combination shots,
      blocked intermediate points, the bar first, every rule of the move generator; 0 out of contact);
    * [205] / [206] the longest prime (run of consecutive points holding 2+ checkers) / 6, at most 1;
    * [207] / [208] made points (2+ checkers) in the own home board / 6 (how hard the opponent's
      bar checkers find to enter);
    * [209] / [210] back checkers (in the opponent's home board or on the bar) / 5, at most 1: two
      at the start, rarely more than five, so /5 uses the input's range where it varies (/15 would
      keep it at or below 1/3 in almost every game)."""

    name = "tesauro211_v3"
    size = K.N_INPUTS_V3


def _boards(states: Sequence[State]) -> tuple[np.ndarray, np.ndarray]:
    n = len(states)
    boards = np.empty((n, 2, 25), np.int8)
    turns = np.empty(n, np.int8)
    for i, s in enumerate(states):
        boards[i] = np.frombuffer(s.board, np.int8).reshape(2, 25)
        turns[i] = 0 if s.turn == OPENING else s.turn
    return boards, turns


def consistent_heads(heads: np.ndarray, states: Sequence[State]) -> np.ndarray:
    """A copy of player-0 heads (n, 5) with the rules of ``kernels.make_consistent`` applied."""
    y = np.array(heads, dtype=np.float64).reshape(-1, 5)
    K.consistent_batch(_boards(states)[0], y)
    return y.reshape(np.shape(heads))


ENCODERS = {Tesauro198.name: Tesauro198, Tesauro200.name: Tesauro200, Tesauro211.name: Tesauro211}


def encoder_for(game: Any, name: str | None = None) -> Tesauro198:
    """The game's ``encoder`` capability: the versioned encoder by name (default ``tesauro198_v1``)."""
    cls = ENCODERS.get(name or Tesauro198.name)
    if cls is None:
        raise TdplayError(f"backgammon has no encoder {name!r}; known: {', '.join(ENCODERS)}")
    return cls()
