"""Backgammon move generation: numba kernel vs the pure-Python reference and vs gnubg_nn."""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).parent))
from backgammon_helpers import (G, cross_check, pubeval_game_states, random_board_states,  # noqa: E402
                                random_game_states)

from games.backgammon import reference_plays  # noqa: E402

gnubg_nn = pytest.importorskip("gnubg_nn")


def _ref_boards(s):
    rows = s.rows()
    m = s.turn
    out = set()
    for k in reference_plays(rows[m], rows[1 - m], *s.dice):
        a = np.frombuffer(k, np.int8).reshape(2, 25)
        r = np.empty((2, 25), np.int8)
        r[m], r[1 - m] = a[0], a[1]
        out.add(r.tobytes())
    return out


def test_kernel_matches_reference():
    rng = np.random.default_rng(11)
    states = random_game_states(rng, 4)[:400] + random_board_states(rng, 400)
    for s in states:
        ours = [m.board for m in G.legal_moves(s)]
        assert len(ours) == len(set(ours)), G.render(s)
        assert set(ours) == _ref_boards(s), G.render(s)


def test_steps_lead_to_the_board():
    from games.backgammon.game import apply_steps

    rng = np.random.default_rng(5)
    for s in random_game_states(rng, 3):
        for m in G.legal_moves(s):
            assert apply_steps(s.rows(), s.turn, m.steps) == m.board


def test_gnubg_cross_check_default():
    """>= 5,000 positions from random games, pubeval self-play and random boards: 0 mismatches."""
    rng = np.random.default_rng(2024)
    states = random_game_states(rng, 25) + pubeval_game_states(rng, 25) + random_board_states(rng, 2000)
    assert len(states) >= 5000
    bad = cross_check(states)
    assert not bad, f"{len(bad)} mismatches, first:\n{G.render(bad[0])}"


@pytest.mark.slow
def test_gnubg_cross_check_100k():
    rng = np.random.default_rng(7)
    states = random_game_states(rng, 400) + pubeval_game_states(rng, 400) + random_board_states(rng, 40000)
    assert len(states) >= 100_000
    bad = cross_check(states)
    assert not bad, f"{len(bad)} mismatches, first:\n{G.render(bad[0])}"
