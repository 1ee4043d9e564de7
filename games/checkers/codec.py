"""Checkers sub-action codec (``engine.adapters.codec``): one action per step or jump.

``action = 4 * source + direction`` (128 ids): ``source`` is the 0-based square (square 1 = 0) the
piece stands on before this hop and ``direction`` is 0 = down-left, 1 = down-right, 2 = up-left,
3 = up-right ("down" = towards square 32, see ``games.checkers.kernels``). Captures are
compulsory, so from one square in one direction only a step or only a jump can be legal: the id
never needs to say which. A jump chain is one action per jump by the same player; every capture
path is accepted (paths that take the same pieces to the same square play the same move).
"""
from __future__ import annotations

from engine.adapters.codec import CodecBase
from engine.game import IllegalMoveError

from . import kernels as bb
from .game import Checkers, CheckersState, Move

NUM_ACTIONS = 128


def hop_action(a: int, b: int) -> int:
    """Action id of one hop between 0-based squares ``a`` -> ``b`` (a step or a jump)."""
    for d in range(4):
        if bb.STEP[a * 4 + d] == b or bb.JLAND[a * 4 + d] == b:
            return 4 * a + d
    raise IllegalMoveError(f"squares {a + 1} and {b + 1} are not one hop apart")


class CheckersCodec(CodecBase):
    num_actions = NUM_ACTIONS
    max_chance_outcomes = 0
    max_actions_per_move = 12

    def __init__(self, game: Checkers | None = None):
        self.game = game if game is not None else Checkers()

    def plans(self, s: CheckersState) -> dict[tuple[int, ...], Move]:
        g = self.game
        moves = g.legal_moves(s)
        if not moves:
            return {}
        canon = {g.key(g.afterstate(s, m, check=False)): m for m in moves}
        out = {}
        for p in g.all_paths(s):
            m = canon[g.key(g.afterstate(s, p, check=False))]
            sq = [x - 1 for x in p.path]
            out[tuple(hop_action(a, b) for a, b in zip(sq, sq[1:]))] = m
        return out

    def partial_state(self, s: CheckersState, prefix: tuple[int, ...]) -> CheckersState:
        """The position after the jumps of ``prefix`` (same side to move; a chain never crowns
        before its end)."""
        b, w, k = s.b, s.w, s.k
        for a in prefix:
            src = int(a) // 4
            land = int(bb.JLAND[a])
            if land < 0:
                raise IllegalMoveError(f"action {a} is not a jump")
            over = int(bb.JOVER[a])
            bit_s, bit_o, bit_l = 1 << src, 1 << over, 1 << land
            king = k & bit_s
            if s.turn == 0:
                b = (b & ~bit_s) | bit_l
                w &= ~bit_o
            else:
                w = (w & ~bit_s) | bit_l
                b &= ~bit_o
            k &= ~(bit_s | bit_o)
            if king:
                k |= bit_l
        return CheckersState(b, w, k, s.turn, s.quiet, s.history)

    def action_to_string(self, s: CheckersState, prefix: tuple[int, ...], a: int) -> str:
        src = int(a) // 4
        step = int(bb.STEP[a])
        p = self.partial_state(s, prefix)
        occupied = p.b | p.w
        if step >= 0 and not (occupied >> step) & 1:
            return f"{src + 1}-{step + 1}"
        land = int(bb.JLAND[a])
        return f"{src + 1}x{land + 1}" if land >= 0 else f"{a} (off the board)"

    def chance_id(self, a, outcome) -> int:
        raise IllegalMoveError("checkers has no chance nodes")

    def chance_outcome(self, a, cid: int):
        raise IllegalMoveError("checkers has no chance nodes")
