"""Money cube decisions by Janowski's formulas (games/backgammon/cube.py) and the cube line of ``hint``."""
from __future__ import annotations

import io
import re

import numpy as np
import pytest

from games.backgammon import Backgammon
from games.backgammon.cube import (CENTRED, CONTACT_X, OPPONENT, OWNED, cash_point, cube_decision,
                                   cube_efficiency, cubeful_equity, cubeless_equity, format_decision,
                                   janowski_equity, on_roll_heads, take_point, win_and_values)

G = Backgammon()
OWNERS = (CENTRED, OWNED, OPPONENT)


def heads_for(p, W=1.0, L=1.0):
    """On-roll heads with win p and average values W, L (gammons 3/4 of the extra, backgammons 1/4)."""
    return (p, 0.75 * (W - 1) * p, 0.25 * (W - 1) * p, 0.75 * (L - 1) * (1 - p), 0.25 * (L - 1) * (1 - p))


# --- the formulas ---------------------------------------------------------------------------------
def test_live_gammonless_lines_and_dead_cube_identities():
    for p in np.linspace(0.0, 1.0, 21):
        # x = 1, W = L = 1: the live-cube lines (uncapped)
        assert janowski_equity(p, 1, 1, 1.0, OWNED) == pytest.approx(2.5 * p - 1)
        assert janowski_equity(p, 1, 1, 1.0, CENTRED) == pytest.approx(10 / 3 * p - 5 / 3)
        assert janowski_equity(p, 1, 1, 1.0, OPPONENT) == pytest.approx(2.5 * p - 1.5)
        # x = 0: every ownership gives the cubeless equity p(W+L) - L, with or without gammons
        for W, L in ((1, 1), (1.2, 1.1), (1.7, 1.05)):
            for owner in OWNERS:
                assert janowski_equity(p, W, L, 0.0, owner) == pytest.approx(p * (W + L) - L)
    # inside the window the caps change nothing: 0.2 <= p <= 0.8 (centred), p <= 0.8 (owned), p >= 0.2 (opponent's)
    for p in np.linspace(0.2, 0.8, 13):
        for owner in OWNERS:
            assert cubeful_equity(p, 1, 1, 1.0, owner) == pytest.approx(janowski_equity(p, 1, 1, 1.0, owner))


def test_hand_computed_case_with_gammons():
    # p = 0.7, W = 1.2, L = 1.1, x = 0.68:
    #   S = W + L + x/2 = 1.2 + 1.1 + 0.34 = 2.64;  p S = 0.7 * 2.64 = 1.848
    #   owned:    E = pS - L              = 1.848 - 1.1               = 0.748
    #   opponent: E = pS - L - x/2        = 0.748 - 0.34              = 0.408  -> DT = 2 * 0.408 = 0.816
    #   centred:  E = 4/(4-x)(pS - L - x/4) = (4 / 3.32)(1.848 - 1.1 - 0.17) = 2.312 / 3.32 = 0.696386
    #   cubeless: p(W+L) - L = 0.7 * 2.3 - 1.1 = 0.51
    #   centred: ND 0.696 < DT 0.816 < DP 1 -> "double, take", proper equity 0.816
    #   owned:   ND 0.748 < DT 0.816        -> "redouble, take"
    #   the opponent's take point (its W' = L = 1.1, L' = W = 1.2): (1.2 - 0.5) / (1.1 + 1.2 + 0.34) = 0.7 / 2.64 = 0.265152
    #   our cash point: (1.1 + 0.5 + 0.34) / 2.64 = 1.94 / 2.64 = 0.734848 = 1 - 0.265152
    heads = (0.7, 0.10, 0.04, 0.02, 0.01)           # wg + wbg = 0.14 = 0.2 * 0.7; lg + lbg = 0.03 = 0.1 * 0.3
    p, W, L = win_and_values(heads)
    assert (p, W, L) == pytest.approx((0.7, 1.2, 1.1))
    assert cubeless_equity(p, W, L) == pytest.approx(0.51)
    assert janowski_equity(p, W, L, 0.68, OWNED) == pytest.approx(0.748)
    assert janowski_equity(p, W, L, 0.68, OPPONENT) == pytest.approx(0.408)
    assert janowski_equity(p, W, L, 0.68, CENTRED) == pytest.approx(0.696386, abs=1e-6)
    d = cube_decision(heads, x=0.68)
    assert (d.nd, d.dt, d.dp, d.equity) == pytest.approx((0.696386, 0.816, 1.0, 0.816), abs=1e-6)
    assert d.action == "double, take" and d.double and d.take and d.response == "take"
    d = cube_decision(heads, x=0.68, owner=OWNED)
    assert (d.nd, d.dt, d.equity) == pytest.approx((0.748, 0.816, 0.816))
    assert d.action == "redouble, take"
    assert take_point(L, W, 0.68) == pytest.approx(0.7 / 2.64)
    assert cash_point(W, L, 0.68) == pytest.approx(1.94 / 2.64)
    assert format_decision(cube_decision(heads)) == \
        "cube (money, centred, x=0.68): double, take, ND +0.696  DT +0.816  DP +1.000"


def test_take_and_cash_points():
    assert take_point(1, 1, 1.0) == pytest.approx(0.2)      # live, gammonless
    assert take_point(1, 1, 0.0) == pytest.approx(0.25)     # dead cube
    assert cash_point(1, 1, 1.0) == pytest.approx(0.8) and cash_point(1, 1, 0.0) == pytest.approx(0.75)
    rng = np.random.default_rng(0)
    for _ in range(50):
        W, L, x = 1 + rng.random(), 1 + rng.random(), rng.random()
        assert cash_point(W, L, x) == pytest.approx(1 - take_point(L, W, x))
        # at the cash point DT = DP: the opponent owning the cube at 2 is worth exactly -1/2 each
        assert 2 * janowski_equity(cash_point(W, L, x), W, L, x, OPPONENT) == pytest.approx(1.0)


def test_response_flips_at_the_take_point():
    for W, L, x in ((1, 1, 0.68), (1.2, 1.1, 0.68), (1.5, 1.2, 0.6), (1, 1, 1.0), (1.3, 1.3, 0.0)):
        cp = cash_point(W, L, x)
        below, above = cube_decision(heads_for(cp - 1e-6, W, L), x=x), cube_decision(heads_for(cp + 1e-6, W, L), x=x)
        assert below.take and below.dt < 1 and not above.take and above.dt > 1
        if W == 1 and x < 1:    # gammonless: doubling right on both sides, the response flips (with a
            # fully live cube ND = DT = DP = 1 at the cash point: holding and doubling are the same there)
            assert below.action == "double, take" and above.action == "double, pass"


def test_decisions_worked_by_hand():
    # p = 0.55, no gammons, x = 0.68: ND = (4/3.32)(0.55 * 2.34 - 1.17) = 0.140964, DT = 2(1.287 - 1.34) = -0.106
    d = cube_decision(heads_for(0.55), x=0.68)
    assert (d.nd, d.dt) == pytest.approx((0.140964, -0.106), abs=1e-6)
    assert d.action == "no double" and d.take and d.equity == pytest.approx(d.nd)
    # p = 0.85, no gammons: ND = (4/3.32)(1.989 - 1.17) = 0.986747 < DP = 1 < DT = 2(1.989 - 1.34) = 1.298
    d = cube_decision(heads_for(0.85), x=0.68)
    assert (d.nd, d.dt) == pytest.approx((0.986747, 1.298), abs=1e-6)
    assert d.action == "double, pass" and not d.take and d.equity == 1.0
    # p = 0.8, win gammon 0.6 (W = 1.4 / 0.8 = 1.75), L = 1, x = 0.68: the formula gives
    # (4/3.32)(0.8 * 3.09 - 1 - 0.17) = 1.568675 > 1, so play-on applies: CP1 = 2 / 3.25 = 0.615385,
    # live = 1 + 0.75 (0.8 - CP1) / (1 - CP1) = 1 + 0.75 * 0.48 = 1.36, cubeless = 0.8 * 2.75 - 1 = 1.2,
    # ND = 0.68 * 1.36 + 0.32 * 1.2 = 1.3088 > DP; DT = 2(2.472 - 1 - 0.34) = 2.264: too good
    d = cube_decision((0.8, 0.6, 0.0, 0.0, 0.0), x=0.68)
    assert (d.W, d.nd, d.dt) == pytest.approx((1.75, 1.3088, 2.264))
    assert d.action == "too good to double" and not d.double and not d.take and d.equity == pytest.approx(1.3088)
    assert cube_decision((0.8, 0.6, 0.0, 0.0, 0.0), x=0.68, owner=OWNED).action == "too good to redouble"
    # the same position seen by the trailer, the opponent owning the cube: -1.3088 (below -1: the
    # opponent is too good and plays on)
    assert cubeful_equity(0.2, 1.0, 1.75, 0.68, OPPONENT) == pytest.approx(-1.3088)
    # past the cash point without gammons: ND capped at exactly +1 = DP, a tie that doubles
    d = cube_decision(heads_for(0.95), x=0.68)
    assert d.nd == 1.0 and d.action == "double, pass"
    # the trailer, cube centred, far behind without gammons: the opponent cashes, -1
    assert cubeful_equity(0.1, 1, 1, 0.68, CENTRED) == -1.0
    with pytest.raises(ValueError):
        cube_decision(heads_for(0.6), owner=OPPONENT)
    with pytest.raises(ValueError):
        cube_decision(heads_for(0.6), x=1.5)


def test_symmetry_and_bounds():
    rng = np.random.default_rng(1)
    for _ in range(300):
        p, W, L, x = rng.random(), 1 + 2 * rng.random(), 1 + 2 * rng.random(), rng.random()
        # one side's equity is minus the other's, the owner's view swapped
        assert cubeful_equity(p, W, L, x, CENTRED) == pytest.approx(-cubeful_equity(1 - p, L, W, x, CENTRED))
        assert cubeful_equity(p, W, L, x, OWNED) == pytest.approx(-cubeful_equity(1 - p, L, W, x, OPPONENT))
        dead = cubeless_equity(p, W, L)
        for owner in OWNERS:
            e = cubeful_equity(p, W, L, x, owner)
            assert -L - 1e-12 <= e <= W + 1e-12
        # owning the cube is worth at least the cubeless game, the opponent owning it at most
        assert cubeful_equity(p, W, L, x, OWNED) >= dead - 1e-12 >= cubeful_equity(p, W, L, x, OPPONENT) - 2e-12
        d = cube_decision(heads_for(p, W, L), x=x)
        assert d.equity == pytest.approx(max(d.nd, min(d.dt, d.dp)))


def test_mirror_for_player_one():
    assert on_roll_heads((0.7, 0.2, 0.05, 0.1, 0.01), 0) == (0.7, 0.2, 0.05, 0.1, 0.01)
    assert on_roll_heads((0.7, 0.2, 0.05, 0.1, 0.01), 1) == pytest.approx((0.3, 0.1, 0.01, 0.2, 0.05))


def test_cube_efficiency_of_boards():
    assert cube_efficiency(G.new_initial_state().rows(), 0) == CONTACT_X
    race = np.zeros((2, 25), np.int8)
    race[0, 5], race[0, 4] = 10, 4            # 80 pips, all home
    race[1, 9] = 15                           # 150 pips, past player 0's checkers: no contact
    assert cube_efficiency(race, 0) == pytest.approx(0.65) and cube_efficiency(race, 1) == pytest.approx(0.7)
    home = np.zeros((2, 25), np.int8)
    home[0, 5], home[1, 5] = 15, 15           # both sides bearing off
    assert cube_efficiency(home, 0) == pytest.approx(0.6)


# --- gnubg_nn cross-check ------------------------------------------------------------------------
def test_agrees_with_gnubg_on_clear_cut_decisions():
    """gnubg_nn.evaluate_cube_decision refuses money play ("Not implemented for money"), so it is
    called at 25-away, 25-away (the longest match it takes), cube centred: it returns (double,
    take, too good, ND, DT, DP) in match-winning chances, DP = 0.53 at that score, turned into
    money-like equities by (mwc - 0.5) / (DP - 0.5). Fed gnubg's own 0-ply cubeless probabilities
    (gnubg_nn.probabilities), our Janowski decision, x from the board, must agree on every
    position whose gnubg margins (|ND - min(DT, DP)| and |DT - DP|) exceed 0.05. Two-sided
    bear-offs are left out: gnubg values them from its exact cubeful database, not Janowski."""
    gnubg = pytest.importorskip("gnubg_nn")
    from backgammon_helpers import pubeval_game_states
    from games.backgammon.game import gnubg_board

    states = pubeval_game_states(np.random.default_rng(1), 8)
    labels = {(0, 1, 0): "no double", (0, 0, 0): "no double", (1, 1, 0): "double, take",
              (1, 0, 0): "double, pass", (0, 0, 1): "too good to double"}
    seen, agree, clear, kinds = set(), 0, 0, set()
    gnubg.set.score(25, 25)
    try:
        for s in states:
            b = gnubg_board(s)
            key = gnubg.key_of_board(b)
            if key in seen or gnubg.classify(b) < gnubg.c_bearoff:     # over / two-sided bear-off
                continue
            seen.add(key)
            probs = gnubg.probabilities(b, 0)
            r = gnubg.evaluate_cube_decision(key, i=1)
            scale = r[5] - 0.5
            nd, dt = (r[3] - 0.5) / scale, (r[4] - 0.5) / scale
            if min(abs(nd - min(dt, 1.0)), abs(dt - 1.0)) <= 0.05:
                continue
            ours = cube_decision(probs, x=cube_efficiency(np.array([b[1], b[0]]), 0))
            clear += 1
            kinds.add(labels[tuple(r[:3])])
            agree += ours.action == labels[tuple(r[:3])]
    finally:
        gnubg.set.score(0, 0)
    assert clear >= 200 and kinds == set(labels.values())
    assert agree == clear, f"{agree} of {clear} clear-cut decisions agree"


# --- the hint's cube line -----------------------------------------------------------------------
@pytest.fixture(scope="module")
def model(tmp_path_factory):
    pytest.importorskip("torch")
    from games.backgammon.learner import BackgammonTDLearner

    path = tmp_path_factory.mktemp("bgcube") / "h8.pt"
    BackgammonTDLearner(hidden=8, init_seed=3).save_model(str(path))
    return str(path)


LINE = re.compile(r"cube \(money, centred, x=0\.(60|6\d|70)\): (no double|double, take|double, pass|too good to double), "
                  r"ND [+-]\d\.\d{3}  DT [+-]\d\.\d{3}  DP \+1\.000\n  before this roll: win \d+\.\d%")


def test_hint_shows_the_cube_line(model):
    from scripts.play import play_command

    out = io.StringIO()
    rc = play_command("backgammon", ["--agent", f"td:model={model},ply=1", "--seed", "5"],
                      stdin=io.StringIO("1\nhint\nquit\n"), stdout=out)
    text = out.getvalue()
    assert rc == 0 and "top plays" in text and "Traceback" not in text
    assert LINE.search(text), text[-1500:]


def test_cube_line_numbers_and_omissions(model):
    from games.backgammon.search import two_ply_targets
    from games.backgammon.terminal import BackgammonTerminal

    def terminal(agent):
        args = BackgammonTerminal.parser(G).parse_args(["--agent", agent])
        return BackgammonTerminal(G, args, stdin=io.StringIO(""), stdout=io.StringIO())

    t = terminal(f"td:model={model},ply=2")
    search = t.analyst.search
    rows = G.new_initial_state().rows()
    rows[0, 5], rows[0, 3] = 4, 1                # player 0 has played 6/4
    for turn in (0, 1):
        s = G.state_from_rows(rows, turn, (3, 1))
        heads0 = two_ply_targets((search.W1, search.b1, search.W2, search.b2), rows[None].astype(np.int8),
                                 np.array([1 - turn]))[0]
        want = format_decision(cube_decision(on_roll_heads(heads0, turn), x=CONTACT_X))
        hint = t.hint_text(s)
        assert want in hint and hint.index("top plays") < hint.index("cube (money")
    # the opening play has no cube decision before it; a generic (time-limited) search has no weights to read
    assert "cube (" not in t.hint_text(G.state_from_rows(G.new_initial_state().rows(), 0, (3, 1)))
    t = terminal(f"td:model={model},ply=1,time=5")
    assert "top plays" in t.hint_text(G.state_from_rows(rows, 1, (3, 1)))
    assert t.cube_text(G.state_from_rows(rows, 1, (3, 1))) is None
