"""Conversions between OpenSpiel's native ``checkers`` and ours, for ``engine.adapters.openspiel_agents.play_native``
(tdplay agents in OpenSpiel's own game) and the rules cross-check."""
from __future__ import annotations

from engine.adapters.openspiel_agents import NativeBridge


class CheckersBridge(NativeBridge):
    """OpenSpiel ``checkers``: (row, col) is our (7-row, 7-col); its draw counter (40 plies without a
    capture) is followed from the moves, as its state string does not show it."""

    os_name = "checkers"

    def __init__(self):
        from games.checkers import Checkers
        self.game = Checkers(rules="openspiel")
        self.quiet = 0

    def new_game(self) -> None:
        self.quiet = 0

    def board_key(self, st):
        b = w = k = 0
        rows = str(st).splitlines()[:8]
        for row in range(8):
            for col in range(8):
                ch = rows[row][1 + col]
                if ch == ".":
                    continue
                bit = 1 << (4 * (7 - row) + (7 - col) // 2)
                if ch in "o8":
                    b |= bit
                else:
                    w |= bit
                if ch in "8*":
                    k |= bit
        return b, w, k

    def after_key(self, s):
        return s.b, s.w, s.k

    def to_tdplay(self, st):
        from games.checkers.game import CheckersState, position_code
        b, w, k = self.board_key(st)
        t = st.current_player()
        return CheckersState(b, w, k, t, self.quiet, (position_code(b, w, k, t),))

    def observe(self, st_before, st_after) -> None:
        nb = bin(sum(self.board_key(st_before)[:2])).count("1")
        na = bin(sum(self.board_key(st_after)[:2])).count("1")
        self.quiet = 0 if na < nb else self.quiet + 1
