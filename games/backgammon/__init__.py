"""Backgammon for tdplay: rules, gnubg position IDs and notation, numba move generation, the
TD-Gammon 198-unit encoder and a numba self-play TD(lambda) trainer. See ``game`` for the rules."""
from .game import (BAR, INITIAL_BOARD, OPENING, Backgammon, Move, State, decode_position_id,
                    encode_position_id, reference_plays)

__all__ = ["Backgammon", "State", "Move", "BAR", "OPENING", "INITIAL_BOARD", "encode_position_id",
           "decode_position_id", "reference_plays"]
