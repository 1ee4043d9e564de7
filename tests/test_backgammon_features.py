"""tesauro211_v3: the 11 hand-made features against slow references from the rules (the shots from
the project's own move list: a roll counts when some legal play raises the victim's bar count), and
a learner on the encoder that trains, saves and plays."""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).parent))
from backgammon_helpers import G, pos, random_board_states, random_game_states  # noqa: E402

from games.backgammon import kernels as K  # noqa: E402
from games.backgammon.encoding import ENCODERS, Tesauro200, Tesauro211  # noqa: E402
from games.backgammon.game import INITIAL_BOARD, ROLLS, rows_of  # noqa: E402


def _rows(s):
    return np.frombuffer(s.board, np.int8).reshape(2, 25)


# --- slow references, straight from the definitions ------------------------------------------------
def _pips(row) -> int:
    return sum((i + 1) * int(row[i]) for i in range(24)) + 25 * int(row[24])


def _contact(p0, p1) -> bool:
    mine = [i + 1 for i in range(25) if p0[i] > 0]            # player 0's points, bar = 25
    theirs = [25 - (j + 1) for j in range(25) if p1[j] > 0]   # player 1's checkers in player 0's points
    return bool(mine and theirs and max(mine) > min(theirs))


def _slow_shots(rows, victim: int) -> int:
    """Of the 36 rolls, how many give the victim's opponent a legal play that hits (the victim's bar
    count rises), from ``Backgammon.legal_moves``."""
    n = 0
    for (a, b), p in ROLLS:
        s = G.state_from_rows(rows, 1 - victim, (a, b))
        if any(rows_of(m.board)[victim][24] > rows[victim][24] for m in G.legal_moves(s)):
            n += round(36 * p)
    return n


def _prime(row) -> int:
    best = 0
    for i in range(24):
        j = i
        while j < 24 and row[j] >= 2:
            j += 1
        best = max(best, j - i)
    return min(best, 6)


def _slow_features(rows) -> list[float]:
    p0, p1 = rows
    c = _contact(p0, p1)
    return [_pips(p0) / 167, _pips(p1) / 167, float(c),
            _slow_shots(rows, 0) / 36 if c else 0.0, _slow_shots(rows, 1) / 36 if c else 0.0,
            _prime(p0) / 6, _prime(p1) / 6,
            sum(p0[i] >= 2 for i in range(6)) / 6, sum(p1[i] >= 2 for i in range(6)) / 6,
            min(int(p0[18:25].sum()), 5) / 5, min(int(p1[18:25].sum()), 5) / 5]


def blocking_states(rng, n: int):
    """Positions where the move rules bite: player 1 holds several made points and a few blots,
    player 0 has few checkers (some on the bar, the rest borne off), either side to move."""
    out = []
    while len(out) < n:
        r = np.zeros((2, 25), np.int8)
        left = 15
        for i in rng.permutation(24)[:int(rng.integers(3, 8))]:
            k = int(rng.integers(2, 4))
            if k <= left:
                r[1, i] = k
                left -= k
        for i in rng.permutation([i for i in range(24) if r[1, i] == 0])[:int(rng.integers(1, 4))]:
            if left:
                r[1, i] = 1
                left -= 1
        bar = int(rng.integers(0, 4)) if rng.random() < 0.5 else 0
        r[0, 24] = bar
        for _ in range(int(rng.integers(0, 8))):
            j = int(rng.integers(0, 24))
            if r[1, 23 - j] == 0:
                r[0, j] += 1
        if r[0].sum() == 0:
            continue
        out.append(G.state_from_rows(r, int(rng.integers(2)), (2, 1)))
    return out


def _states(rng, games, boards, blocking):
    return random_game_states(rng, games)[::3] + random_board_states(rng, boards) + blocking_states(rng, blocking)


# --- tests ---------------------------------------------------------------------------------------
def test_encoder_layout_and_names():
    assert K.N_INPUTS_V3 == 211 == Tesauro211.size == 200 + K.N_FEATURES_V3
    assert ENCODERS["tesauro211_v3"] is Tesauro211
    from games.backgammon.model import encoder_of_inputs
    assert encoder_of_inputs(211) == "tesauro211_v3" and encoder_of_inputs(200) == "tesauro200_v2"
    assert [K.consistent_inputs(n) for n in (198, 200, 211)] == [False, True, True]
    assert G.encoder("tesauro211_v3").size == 211


def _check(states):
    X = Tesauro211().encode(states)
    np.testing.assert_array_equal(X[:, :200], Tesauro200().encode(states))   # v2's inputs first
    for s, x in zip(states, X):
        np.testing.assert_allclose(x[200:], _slow_features(_rows(s)), atol=1e-6, err_msg=str(_rows(s).tolist()))
    return X


def test_features_equal_slow_reference():
    X = _check(_states(np.random.default_rng(1), 4, 120, 120))
    f = X[:, 200:]
    assert (f >= 0).all() and (f[:, 2:] <= 1).all()
    for i in range(K.N_FEATURES_V3):                     # every feature varies over the sample
        assert f[:, i].min() < f[:, i].max(), i
    assert ((f[:, 3] > 0) & (f[:, 3] < 1)).sum() > 30 and ((f[:, 4] > 0) & (f[:, 4] < 1)).sum() > 30


@pytest.mark.slow
def test_features_equal_slow_reference_many():
    _check(_states(np.random.default_rng(7), 30, 1500, 1500))


def test_shots_constructed_cases():
    def h_v(s):
        r = _rows(s)
        return r[0].copy(), r[1].copy()       # player 0 (the mover here) hits player 1

    # one checker on 10, blot on 9, 3 blocked: the 1 hits but then the 6 is blocked; with 4 blocked
    # too the 6 cannot be played at all, so the lone 1 (the hit) is legal
    h, v = h_v(pos({10: 1}, {9: 1, 4: 2, 3: 2, 20: 5}))
    assert K._roll_hits(h.copy(), v, 6, 1)
    # 4 open: the 6 alone can be played, and the higher die must be: no hit
    h, v = h_v(pos({10: 1}, {9: 1, 3: 2, 20: 5}))
    assert not K._roll_hits(h.copy(), v, 6, 1) and K._roll_hits(h.copy(), v, 1, 1)
    # a second checker on 2 lets 6-then-1 play both dice without hitting, so 1-then-stuck is illegal
    h, v = h_v(pos({10: 1, 2: 1}, {9: 1, 3: 2, 20: 5}))
    assert not K._roll_hits(h.copy(), v, 6, 1)
    # one on the bar, only the 20 open for entry: 5-3 enters and hits on 3 with the 6 point's checker
    s = pos({25: 1, 6: 5}, {19: 2, 21: 2, 22: 2, 23: 2, 24: 2, 3: 1})
    h, v = h_v(s)
    assert K.shots_against(v, h, np.empty(50, np.int8)) == 2 == _slow_shots(_rows(s), 1)
    # two on the bar, 3-3: both enter on 22 and one goes on 22-19-16 to hit; with three on the bar
    # only one 3 is left, so the 13s cannot reach 7
    h, v = h_v(pos({25: 2, 13: 2}, {16: 1, 24: 2, 1: 5}))
    assert K._roll_hits(h.copy(), v, 3, 3)
    h, v = h_v(pos({25: 3, 13: 2}, {7: 1, 24: 2, 1: 5}))
    assert not K._roll_hits(h.copy(), v, 3, 3)
    for s in (pos({10: 1}, {9: 1, 4: 2, 3: 2, 20: 5}), pos({10: 1, 2: 1}, {9: 1, 3: 2, 20: 5}),
              pos({25: 2, 13: 2}, {16: 1, 24: 2, 1: 5}), pos({25: 3, 13: 2}, {7: 1, 24: 2, 1: 5}),
              pos({6: 5, 8: 3, 13: 5, 22: 1, 24: 1}, {1: 2, 5: 1, 12: 5, 17: 3, 19: 3, 20: 1})):
        h, v = h_v(s)
        assert K.shots_against(v, h, np.empty(50, np.int8)) == _slow_shots(_rows(s), 1)
    # the starting position: nobody has a blot; a race has no shots
    start = G.state_from_rows(np.frombuffer(INITIAL_BOARD, np.int8).reshape(2, 25), 0, (2, 1))
    assert list(Tesauro211().encode([start])[0, 200:]) == pytest.approx(
        [1, 1, 1, 0, 0, 1 / 6, 1 / 6, 1 / 6, 1 / 6, 2 / 5, 2 / 5])
    race = pos({1: 1, 2: 1}, {20: 1, 23: 1})
    assert Tesauro211().encode([race])[0, 202:205].tolist() == [0, 0, 0]



def _bar_heavy(rng, rows_list):
    """The positions with some of each side's checkers sent to its bar (up to 4), still legal: the
    cases of entering before hitting."""
    out = []
    for r in rows_list:
        r = r.copy()
        for p in range(2):
            for _ in range(int(rng.integers(0, 5))):
                pts = np.flatnonzero(r[p, :24])
                if len(pts):
                    i = int(rng.choice(pts))
                    r[p, i] -= 1
                    r[p, 24] += 1
        out.append(r)
    return out


def test_fast_shots_and_features_equal_plain_kernels():
    """The bitmask ``shots_against`` and the one-pass ``features_v3`` give exactly the values of the
    roll-by-roll ``shots_against_search`` and of ``features_v3_parts`` (each feature's own kernel)
    on many positions: game states, random boards, blocking ones, and all of them again with
    checkers on both bars."""
    rng = np.random.default_rng(11)
    rows = [_rows(s).copy() for s in _states(rng, 12, 1500, 1500)]
    rows += _bar_heavy(rng, rows)
    work = np.empty(50, np.int8)
    f, g = np.zeros(K.N_FEATURES_V3), np.zeros(K.N_FEATURES_V3)
    bar_hits = 0
    for r in rows:
        for victim in range(2):
            v, h = r[victim], r[1 - victim]
            n = K.shots_against(v, h, work)
            assert n == K.shots_against_search(v, h, work) == K.shots_against(v, h), r.tolist()
            bar_hits += h[24] > 0 and n > 0
        K.features_v3(r[0], r[1], f)
        K.features_v3_parts(r[0], r[1], g)
        np.testing.assert_array_equal(f, g, err_msg=str(r.tolist()))
    assert bar_hits > 300                 # the entering cases are well covered


@pytest.mark.slow
def test_fast_shots_equal_slow_reference_bar_heavy():
    rng = np.random.default_rng(12)
    states = _states(rng, 4, 300, 300)
    for r in _bar_heavy(rng, [_rows(s).copy() for s in states]):
        s = G.state_from_rows(r, 0, (2, 1))
        np.testing.assert_allclose(Tesauro211().encode([s])[0, 200:], _slow_features(r), atol=1e-6,
                                   err_msg=str(r.tolist()))

def test_learner_trains_saves_and_plays(tmp_path):
    from engine.registry import load_agent
    from engine.value import load_model
    from games.backgammon.learner import BackgammonTDLearner

    L = BackgammonTDLearner(hidden=8, init_seed=1, encoder="tesauro211_v3", lam=0.0)
    W0 = L.W1.copy()
    st = L.play_episodes(4, seed=3)
    assert L.W1.shape == (8, 211) and not np.array_equal(L.W1, W0) and st.td_error > 0
    assert np.abs(L.W1[:, 200:] - W0[:, 200:]).max() > 0       # the features' weights learn too
    path = tmp_path / "v3.pt"
    L.save_model(str(path))
    _, info = load_model(str(path), game="backgammon")
    assert info["encoder"] == "tesauro211_v3"
    for spec in (f"td:model={path}", f"td:model={path},ply=2"):
        agent = load_agent(G, spec)
        for s in random_game_states(np.random.default_rng(0), 1)[:6]:
            agent.reset(G, s.turn, np.random.default_rng(0))
            assert agent.act(s) in G.legal_moves(s)
