"""Backgammon sub-action codec, in OpenSpiel's style (``engine.adapters.codec``).

One action plays *two* checker moves, each given by its source point and the die it uses:

    action = dig1 * 26 + dig0 + (0 if the first move uses the higher die else 676)     (0..1351)

``dig`` is the source as OpenSpiel numbers it, its board index: player 0's point p is ``24 - p``,
player 1's point p is ``p - 1``, the bar is 24 and 25 means "no move" (pass). The first checker move uses the higher die when the
flag is clear (always, for a double with a move), the second the other die. A non-double roll is one
action; a double is two actions by the same player (four checker moves, padded with passes when
fewer can be played). A full pass is action ``25 * 26 + 25 + 676 = 1351``.

Chance ids: roll ``(d0, d1)`` is ``6 * (d0 - 1) + (d1 - 1)``; the opening node's 30 outcomes are the
ordered non-double pairs (player 0's die, player 1's die), later rolls are written high die first.
"""
from __future__ import annotations

from itertools import permutations

import numpy as np

from engine.adapters.codec import CodecBase
from engine.game import IllegalMoveError

from .game import Backgammon, Move, State

PASS_DIG = 25
BAR_DIG = 24
NUM_ACTIONS = 2 * 26 * 26
PASS_ACTION = PASS_DIG * 26 + PASS_DIG + 676


def dig_of(point: int, player: int) -> int:
    """OpenSpiel's source code of ``player``'s point (25 = bar): its board index, on which player 0
    owns point ``24 - index`` and player 1 point ``index + 1``."""
    if point == 25:
        return BAR_DIG
    return 24 - point if player == 0 else point - 1


def point_of(dig: int, player: int) -> int:
    if dig == BAR_DIG:
        return 25
    return 24 - dig if player == 0 else dig + 1


def encode(first: tuple[int, int] | None, second: tuple[int, int] | None, high: int, player: int) -> int:
    """Action id of up to two checker moves ``(source point, die)`` of ``player``."""
    dig0 = dig_of(first[0], player) if first else PASS_DIG
    dig1 = dig_of(second[0], player) if second else PASS_DIG
    high_first = first is not None and first[1] == high
    return dig1 * 26 + dig0 + (0 if high_first else 676)


def decode(a: int, dice: tuple[int, int], player: int) -> list[tuple[int, int]]:
    """``player``'s checker moves ``[(source point, die)]`` of action ``a`` with ``dice`` = (high, low)."""
    if not 0 <= a < NUM_ACTIONS:
        raise IllegalMoveError(f"backgammon action {a} out of range 0..{NUM_ACTIONS - 1}")
    high, low = dice
    high_first = a < 676
    a %= 676
    dig0, dig1 = a % 26, a // 26
    d0, d1 = (high, low) if high_first else (low, high)
    out = []
    if dig0 != PASS_DIG:
        out.append((point_of(dig0, player), d0))
    if dig1 != PASS_DIG:
        out.append((point_of(dig1, player), d1))
    return out


def play_step(me: list[int], opp: list[int], src: int, die: int) -> int | None:
    """Play one checker from mover point ``src`` (25 = bar) with ``die`` if physically legal (rows in
    each player's own numbering, index 24 = bar; modified in place). Returns the destination point
    (0 = off) or None, leaving the rows untouched, if the step is not allowed."""
    if me[src - 1] == 0 or (me[24] > 0 and src != 25):
        return None
    dst = src - die
    if dst >= 1:
        if opp[24 - dst] >= 2:
            return None
        me[src - 1] -= 1
        me[dst - 1] += 1
        if opp[24 - dst] == 1:
            opp[24 - dst] = 0
            opp[24] += 1
        return dst
    if any(me[i] for i in range(6, 25)):
        return None                       # not all checkers home
    if dst < 0 and any(me[i] for i in range(src, 6)):
        return None                       # a larger die bears off only from the highest point
    me[src - 1] -= 1
    return 0


class BackgammonCodec(CodecBase):
    num_actions = NUM_ACTIONS
    max_chance_outcomes = 36
    max_actions_per_move = 2

    def __init__(self, game: Backgammon | None = None):
        self.game = game if game is not None else Backgammon()

    # --- turns ----------------------------------------------------------------------------------
    def plans(self, s: State) -> dict[tuple[int, ...], Move]:
        rows = s.rows()
        me0, opp0 = [int(v) for v in rows[s.turn]], [int(v) for v in rows[1 - s.turn]]
        high, low = s.dice
        out: dict[tuple[int, ...], Move] = {}

        def run(seq):  # [(src, die, want_dst)] -> resulting 50-byte board or None
            me, opp = list(me0), list(opp0)
            for src, die, want in seq:
                if play_step(me, opp, src, die) != want:
                    return None
            r = np.zeros((2, 25), np.int8)
            r[s.turn], r[1 - s.turn] = me, opp
            return r.tobytes()

        for m in self.game.legal_moves(s):
            steps = m.steps
            if high != low:
                if not steps:
                    out[(PASS_ACTION,)] = m
                elif len(steps) == 1:
                    (f, t), = steps
                    for die in (high, low):
                        if run([(f, die, t)]) == m.board:
                            out[(encode((f, die), None, high, s.turn),)] = m
                            break
                else:   # both orders of the two checker moves (one die assignment each)
                    for a, b in {(steps[0], steps[1]), (steps[1], steps[0])}:
                        for da, db in ((high, low), (low, high)):
                            if run([(a[0], da, a[1]), (b[0], db, b[1])]) == m.board:
                                out[(encode((a[0], da), (b[0], db), high, s.turn),)] = m
                                break
            else:
                seqs = set()
                for order in set(permutations(steps)):
                    if run([(f, high, t) for f, t in order]) == m.board:
                        seqs.add(order)
                for order in seqs:
                    padded = list(order) + [None] * (4 - len(order))
                    acts = []
                    for i in (0, 2):
                        x, y = padded[i], padded[i + 1]
                        acts.append(encode((x[0], high) if x else None, (y[0], high) if y else None, high, s.turn))
                    out[tuple(acts)] = m
        return out

    def partial_state(self, s: State, prefix: tuple[int, ...]) -> State:
        if not prefix:
            return s
        rows = s.rows()
        me, opp = [int(v) for v in rows[s.turn]], [int(v) for v in rows[1 - s.turn]]
        for a in prefix:
            for src, die in decode(a, s.dice, s.turn):
                if play_step(me, opp, src, die) is None:
                    raise IllegalMoveError(f"action {a} cannot be played in {self.game.to_text(s)}")
        r = np.zeros((2, 25), np.int8)
        r[s.turn], r[1 - s.turn] = me, opp
        return State(r.tobytes(), s.turn, s.dice)

    def action_to_string(self, s: State, prefix: tuple[int, ...], a: int) -> str:
        p = self.partial_state(s, prefix)
        rows = p.rows()
        me, opp = [int(v) for v in rows[p.turn]], [int(v) for v in rows[1 - p.turn]]
        parts = []
        for src, die in decode(a, p.dice, p.turn):
            hit = 1 <= src - die and opp[24 - (src - die)] == 1
            dst = play_step(me, opp, src, die)
            if dst is None:
                return f"{a} (not playable)"
            parts.append(f"{'bar' if src == 25 else src}/{dst if dst else 'off'}{'*' if hit else ''}")
        return " ".join(parts) or "pass"

    # --- chance ---------------------------------------------------------------------------------
    def chance_id(self, a: State, outcome) -> int:
        return 6 * (int(outcome[0]) - 1) + int(outcome[1]) - 1

    def chance_outcome(self, a: State, cid: int):
        return (cid // 6 + 1, cid % 6 + 1)

    def chance_to_string(self, a: State, cid: int) -> str:
        d0, d1 = self.chance_outcome(a, cid)
        return f"opening roll {d0}-{d1}" if a.turn == -1 else f"roll {d0}-{d1}"
