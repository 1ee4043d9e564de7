"""2048 codec (``engine.adapters.codec``): the four moves are already single actions.

Actions ``0..3`` = up, right, down, left (OpenSpiel's ids). Chance ids as OpenSpiel's ``2048``:
``2 * cell + (0 for a 2, 1 for a 4)``, cells row-major from the top left (32 ids). The initial
state for the adapters is the empty board with two spawns to come (as OpenSpiel starts), whereas
``G2048.new_initial_state`` spawns both tiles itself.
"""
from __future__ import annotations

from engine.adapters.codec import CodecBase
from engine.game import IllegalMoveError

from . import kernels as B
from .game import G2048, G2048State

NUM_ACTIONS = 4


class G2048Codec(CodecBase):
    num_actions = NUM_ACTIONS
    max_chance_outcomes = 32
    max_actions_per_move = 1

    def __init__(self, game: G2048 | None = None):
        self.game = game if game is not None else G2048()

    def initial_state(self) -> G2048State:
        return G2048State(0, 0, True)

    def apply_chance_id(self, a: G2048State, cid: int) -> G2048State:
        s = self.game.apply_chance(a, self.chance_outcome(a, cid))
        return s._replace(chance=True) if a.board == 0 else s   # the first of the two opening spawns

    def plans(self, s: G2048State) -> dict[tuple[int, ...], int]:
        return {(m,): m for m in self.game.legal_moves(s)}

    def partial_state(self, s: G2048State, prefix: tuple[int, ...]) -> G2048State:
        if prefix:
            raise IllegalMoveError("2048 moves are single actions")
        return s

    def action_to_string(self, s: G2048State, prefix: tuple[int, ...], a: int) -> str:
        return B.MOVE_NAMES[int(a)]

    def chance_id(self, a: G2048State, outcome) -> int:
        cell, e = outcome
        return 2 * int(cell) + int(e) - 1

    def chance_outcome(self, a: G2048State, cid: int):
        return (int(cid) // 2, int(cid) % 2 + 1)

    def chance_to_string(self, a: G2048State, cid: int) -> str:
        cell, e = self.chance_outcome(a, cid)
        return f"spawn {1 << e} at row {cell // 4 + 1}, column {cell % 4 + 1}"
