"""tesauro200_v2: the two backgammon flags and the consistency rules on the heads, checked on random
positions against a direct reading of the rules."""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).parent))
from backgammon_helpers import G, pos, random_board_states, random_game_states  # noqa: E402

from games.backgammon import kernels as K  # noqa: E402
from games.backgammon.encoding import Tesauro198, Tesauro200, consistent_heads, equity  # noqa: E402


def _rows(s):
    return np.frombuffer(s.board, np.int8).reshape(2, 25)


def _can_be_backgammoned(row) -> bool:
    # own points 19..24 are the opponent's home board; index 24 the bar
    return row.sum() == 15 and (row[24] > 0 or row[18:24].sum() > 0)


def _contact(p0, p1) -> bool:
    """Some checker of player 0 (moving down its numbering) lies above one of player 1's."""
    mine = [i + 1 for i in range(25) if p0[i] > 0]            # player 0's points, bar = 25
    theirs = [25 - (j + 1) for j in range(25) if p1[j] > 0]   # player 1's checkers in player 0's points (bar = 0)
    return bool(mine and theirs and max(mine) > min(theirs))


def _states(n=400, seed=3):
    rng = np.random.default_rng(seed)
    return (random_game_states(rng, 6) + random_board_states(rng, 300))[:n]


def test_flags_follow_the_rule():
    states = _states()
    X = Tesauro200().encode(states)
    X1 = Tesauro198().encode(states)
    np.testing.assert_array_equal(X[:, :198], X1)      # the first 198 inputs are tesauro198_v1's
    for s, x in zip(states, X):
        p0, p1 = _rows(s)
        assert x[198] == _can_be_backgammoned(p0) and x[199] == _can_be_backgammoned(p1)
    assert 0 < X[:, 198].mean() < 1 and 0 < X[:, 199].mean() < 1   # both values occur


def test_contact_kernel_matches_the_rule():
    for s in _states():
        p0, p1 = _rows(s)
        assert K.in_contact(p0, p1) == _contact(p0, p1)


def test_consistent_heads_obey_every_rule():
    states = _states()
    rng = np.random.default_rng(0)
    raw = rng.random((len(states), 5))
    y = consistent_heads(raw, states)
    assert (y[:, 1] <= y[:, 0]).all() and (y[:, 2] <= y[:, 1]).all()
    assert (y[:, 3] <= 1 - y[:, 0] + 1e-12).all() and (y[:, 4] <= y[:, 3]).all()
    changed = 0
    for s, r, h in zip(states, raw, y):
        p0, p1 = _rows(s)
        if p1.sum() < 15:
            assert h[1] == h[2] == 0
        if p0.sum() < 15:
            assert h[3] == h[4] == 0
        if not _contact(p0, p1):
            if not _can_be_backgammoned(p1):
                assert h[2] == 0
            if not _can_be_backgammoned(p0):
                assert h[4] == 0
        assert h[0] == r[0]                              # the win probability is never touched
        changed += not np.allclose(h, r)
    assert changed > len(states) // 2
    # already consistent heads are left as they are
    np.testing.assert_array_equal(consistent_heads(y, states), y)


def test_known_cases():
    # player 1 has borne off 5 checkers: player 0 cannot win a gammon; player 0 has borne off none
    s = pos({6: 5, 5: 5, 13: 5}, {24: 5, 23: 5}, dice=(3, 1))   # opponent points in the mover's numbering
    y = consistent_heads(np.array([[0.9, 0.8, 0.7, 0.6, 0.5]]), [s])[0]
    np.testing.assert_allclose(y, [0.9, 0.0, 0.0, 0.1, 0.0])   # a race: player 0 is out of player 1's home
    # the equity of tesauro200_v2's values uses the consistent heads
    v = Tesauro200().values(np.array([[0.9, 0.8, 0.7, 0.6, 0.5]]), [s])
    assert v[0] == pytest.approx(float(equity(y)))
