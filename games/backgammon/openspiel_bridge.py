"""Conversions between OpenSpiel's native ``backgammon`` and ours, for ``engine.adapters.openspiel_agents.play_native``."""
from __future__ import annotations

import numpy as np

from engine.adapters.openspiel_agents import NativeBridge
from engine.game import TdplayError


class BackgammonBridge(NativeBridge):
    """OpenSpiel ``backgammon``: ``board(p, pos)``; player 0 ('x') owns point ``24 - pos``, player 1
    ('o') point ``pos + 1``; borne-off counts come from the state string (``Scores, X: a, O: b``),
    the bar holds the rest, the dice from ``Dice: dd``."""

    os_name = "backgammon"

    def __init__(self):
        from games.backgammon import Backgammon
        self.game = Backgammon()

    def _rows(self, st):
        text = str(st)
        line = next(ln for ln in text.splitlines() if ln.startswith("Scores"))
        off = [int(line.split("X:")[1].split(",")[0]), int(line.split("O:")[1])]
        rows = np.zeros((2, 25), np.int64)
        for pos in range(24):
            rows[0, 23 - pos] = st.board(0, pos)
            rows[1, pos] = st.board(1, pos)
        for p in (0, 1):
            rows[p, 24] = 15 - rows[p, :24].sum() - off[p]
        return rows, text

    def board_key(self, st):
        rows, _ = self._rows(st)
        return rows.astype(np.int8).tobytes()

    def after_key(self, s):
        return s.board

    def to_tdplay(self, st):
        rows, text = self._rows(st)
        dice_line = next(ln for ln in text.splitlines() if ln.startswith("Dice:"))
        d = [int(c) for c in dice_line.split(":")[1].strip()]
        if len(d) != 2:
            raise TdplayError(f"cannot read the dice from {dice_line!r}")
        return self.game.state_from_rows(rows, st.current_player(), (d[0], d[1]))
