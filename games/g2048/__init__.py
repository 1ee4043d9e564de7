"""2048: bitboard rules (``kernels``), the Game object (``game``), n-tuple networks (``ntuple``),
learners (``learner``), expectimax (``search``) and agents (``agents``)."""
from games.g2048.game import G2048, G2048State

__all__ = ["G2048", "G2048State"]
