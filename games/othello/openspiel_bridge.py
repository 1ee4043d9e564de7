"""Conversions between OpenSpiel's native ``othello`` and ours, for ``engine.adapters.openspiel_agents.play_native``
(tdplay agents in OpenSpiel's own game) and the rules cross-check. Its squares and action ids are
ours (row 1 printed on top, ``x`` Black moves first, pass = 64)."""
from __future__ import annotations

from engine.adapters.openspiel_agents import NativeBridge
from games.othello.game import PASS


def board_of(st) -> tuple[int, int]:
    """(black, white) masks of an OpenSpiel othello state, read from its board string."""
    b = w = 0
    rows = [line.split() for line in str(st).splitlines()[2:10]]
    for r, toks in enumerate(rows):
        for f, ch in enumerate(toks[1:9]):
            if ch == "x":
                b |= 1 << (8 * r + f)
            elif ch == "o":
                w |= 1 << (8 * r + f)
    return b, w


class OthelloBridge(NativeBridge):
    os_name = "othello"

    def __init__(self):
        from games.othello import Othello
        self.game = Othello()

    def board_key(self, st):
        return board_of(st) + ((st.current_player() if not st.is_terminal() else -1),)

    def after_key(self, s):
        t = s.turn if self.game.outcome(s) is None else -1
        return s.black, s.white, t

    def to_tdplay(self, st):
        from games.othello import OthelloState
        b, w = board_of(st)
        return OthelloState(b, w, st.current_player())

    def native_state(self, os_game, s):
        """The native state of position ``s``, found by a search from the initial position over
        the native moves that fill only squares ``s`` has filled (discs are never removed, so the
        search is short for an opening of a few plies)."""
        from engine.game import TdplayError
        target = self.after_key(s)
        filled = s.black | s.white

        def search(st):
            if self.board_key(st) == target:
                return st
            if st.is_terminal():
                return None
            for a in st.legal_actions():
                if a != PASS and not (filled >> a) & 1:
                    continue
                child = st.child(a)
                b, w = board_of(child)
                if (b | w) & ~filled == 0:
                    found = search(child)   # a pass fills nothing; two in a row end the game
                    if found is not None:
                        return found
            return None

        found = search(os_game.new_initial_state())
        if found is None:
            raise TdplayError(f"othello: no sequence of moves from the start reaches {self.game.to_text(s)}")
        return found
