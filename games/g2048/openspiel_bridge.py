"""Conversions between OpenSpiel's native ``2048`` and ours, for ``engine.adapters.openspiel_agents.play_native``."""
from __future__ import annotations

from engine.adapters.openspiel_agents import NativeBridge


class G2048Bridge(NativeBridge):
    """OpenSpiel ``2048``: the observation tensor holds the 16 tile values row-major; the same move
    ids. Its returns so far are our score."""

    os_name = "2048"

    def __init__(self):
        from games.g2048.game import G2048
        self.game = G2048()

    def board_key(self, st):
        from games.g2048 import kernels as B
        vals = [int(v) for v in st.observation_tensor(0)]
        return B.from_cells(v.bit_length() - 1 if v else 0 for v in vals)

    def after_key(self, s):
        return s.board

    def native_actions(self, st, s, m) -> list[int]:
        # the same ids; OpenSpiel's legal list sometimes omits a move that does change the board
        # (see tests/test_g2048_openspiel.py) but its apply_action plays it
        return [int(m)]

    def to_tdplay(self, st):
        from games.g2048.game import G2048State
        return G2048State(self.board_key(st), int(round(st.returns()[0])), False)
