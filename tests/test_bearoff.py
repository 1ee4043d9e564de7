"""The one-sided bearoff database (games.backgammon.bearoff): its numbering, the numba build against a
plain recursive reference on every position of up to 4 checkers, facts that follow from the rules
alone, the race probability, the file and the ``tdplay bearoff backgammon`` command."""
from __future__ import annotations

import itertools
import os
from functools import lru_cache
from math import comb

import numpy as np
import pytest

from games.backgammon import bearoff as B
from games.backgammon.commands import COMMANDS

SMALL = 4                                      # the reduced table checked position by position


@pytest.fixture(scope="module")
def full() -> B.BearoffTable:
    return B.build_bearoff()


@pytest.fixture(scope="module")
def small() -> B.BearoffTable:
    return B.build_bearoff(SMALL)


def _counts_of_table(n: int) -> np.ndarray:
    return np.array([B.position_of(i) for i in range(B.n_positions(n))], np.int64)


def _indices(counts: np.ndarray) -> np.ndarray:
    """position_index of each row, vectorised (the same formula, numpy)."""
    bars = np.cumsum(counts, axis=1) + np.arange(6)
    return B._BINOM[bars, np.arange(1, 7)].sum(axis=1)


# ---- numbering ---------------------------------------------------------------------------------------
def test_the_index_numbers_every_position_once_and_the_small_table_is_a_prefix():
    for n in (0, 1, 2, 3, SMALL):
        every = [c for c in itertools.product(range(n + 1), repeat=6) if sum(c) <= n]
        assert len(every) == comb(n + 6, 6) == B.n_positions(n)
        assert sorted(B.position_index(c) for c in every) == list(range(len(every)))
    assert B.n_positions() == 54264
    assert B.position_index([0] * 6) == 0


def test_position_of_inverts_position_index_over_the_whole_table():
    counts = _counts_of_table(15)
    assert counts.sum(axis=1).max() == 15 and (counts >= 0).all()
    assert (_indices(counts) == np.arange(len(counts))).all()
    assert np.array_equal(counts, B._all_positions(15, B._BINOM))          # the kernel's table too
    for i in (0, 1, 209, 210, 30000, 54263):
        assert B.position_index(B.position_of(i)) == i


@pytest.mark.parametrize("bad", [[1, 2], [0, 0, 0, 0, 0, 16], [9, 9, 0, 0, 0, 0], [-1, 0, 0, 0, 0, 2],
                                 [0.5, 0, 0, 0, 0, 0]])
def test_a_bad_position_is_refused(bad):
    with pytest.raises(ValueError):
        B.position_index(bad)


def test_a_bad_index_is_refused():
    for i in (-1, 54264):
        with pytest.raises(ValueError):
            B.position_of(i)


# ---- the build against a plain reference ------------------------------------------------------------
def _one_die(c: tuple, d: int) -> set:
    """Positions one die d reaches from c (written from the rules, not from the module)."""
    high = max(p for p in range(1, 7) if c[p - 1])
    out = set()
    for p in range(1, 7):
        if not c[p - 1]:
            continue
        x = list(c)
        x[p - 1] -= 1
        if p - d >= 1:
            x[p - d - 1] += 1
        elif p != d and p != high:          # a larger die bears off from the highest point only
            continue
        out.add(tuple(x))
    return out


def _finals(c: tuple, dice: tuple) -> set:
    """Every position reached by playing the dice in this order, one checker move at a time."""
    if not dice or sum(c) == 0:
        return {c}
    return set().union(*(_finals(x, dice[1:]) for x in _one_die(c, dice[0])))


@lru_cache(maxsize=None)
def _reference(c: tuple) -> tuple[float, tuple]:
    """(expected rolls, P(n rolls)) by recursion over the 36 ordered rolls; each roll takes the play
    of least expectation, ties (1e-10) going to the lowest index, as the module documents."""
    if sum(c) == 0:
        return 0.0, (1.0,) + (0.0,) * (B.SLOTS - 1)
    e, dist = 1.0, [0.0] * B.SLOTS
    for a, b in itertools.product(range(1, 7), repeat=2):
        orders = [(a,) * 4] if a == b else [(a, b), (b, a)]
        finals = set().union(*(_finals(c, o) for o in orders))
        least = min(_reference(f)[0] for f in finals)
        best = min((f for f in finals if _reference(f)[0] <= least + 1e-10), key=B.position_index)
        fe, fd = _reference(best)
        e += fe / 36
        for n in range(1, B.SLOTS):
            dist[n] += fd[n - 1] / 36
    return e, tuple(dist)


def test_the_build_equals_the_reference_on_every_position_of_up_to_4_checkers(small, full):
    assert len(small.expected) == comb(SMALL + 6, 6) == 210
    for i in range(len(small.expected)):
        e, dist = _reference(tuple(B.position_of(i)))
        assert abs(small.expected[i] - e) <= 1e-12, (i, B.position_of(i))
        assert np.abs(small.dist[i] - np.array(dist)).max() <= 1e-12, (i, B.position_of(i))
    # the numbering makes the small table a prefix of the full one, value for value
    assert np.array_equal(full.expected[:210], small.expected) and np.array_equal(full.dist[:210], small.dist)


@pytest.mark.slow
def test_the_build_equals_the_reference_on_every_position_of_up_to_6_checkers(full):
    for i in range(B.n_positions(6)):
        e, dist = _reference(tuple(B.position_of(i)))
        assert abs(full.expected[i] - e) <= 1e-12
        assert np.abs(full.dist[i] - np.array(dist)).max() <= 1e-12


# ---- facts from the rules ---------------------------------------------------------------------------
def test_small_positions_worked_by_hand(full):
    def dist(counts):
        return full.dist[B.position_index(counts)]

    assert full.expected[0] == 0.0 and dist([0] * 6)[0] == 1.0
    for counts in ([1, 0, 0, 0, 0, 0], [2, 0, 0, 0, 0, 0], [0, 1, 0, 0, 0, 0], [1, 1, 0, 0, 0, 0]):
        assert dist(counts)[1] == 1.0 and B.expected_rolls(counts, full) == 1.0   # any roll bears them off
    # One checker on the 6-point is off in one roll when the roll moves it 6 pips: a 6 (11 of 36), or
    # two dice summing to 6 or more (the second die then bears it off, exactly or from the highest
    # point), or a double of 2..6 (four moves of 2+). Misses: 1-1 (4 pips) and the non-doubles summing
    # to 5 or less, 1-2 1-3 1-4 2-3 both ways (8): 9 of 36. Every miss leaves it on the 1..3-point,
    # which any roll then bears off (a roll moves 3 pips or more).
    assert dist([0, 0, 0, 0, 0, 1])[1] == pytest.approx(27 / 36, abs=1e-15)
    assert dist([0, 0, 0, 0, 0, 1])[2] == pytest.approx(9 / 36, abs=1e-15)
    assert B.expected_rolls([0, 0, 0, 0, 0, 1], full) == pytest.approx(1.25, abs=1e-15)


def test_fifteen_on_the_one_point_leave_no_choice(full):
    # every non-double bears off two checkers and every double four: a plain recursion on the count
    @lru_cache(maxsize=None)
    def rolls(k: int) -> tuple:
        if k <= 0:
            return (1.0,) + (0.0,) * (B.SLOTS - 1)
        two, four = rolls(k - 2), rolls(k - 4)
        return (0.0,) + tuple(5 / 6 * two[n] + 1 / 6 * four[n] for n in range(B.SLOTS - 1))

    for k in range(16):
        i = B.position_index([k, 0, 0, 0, 0, 0])
        assert np.abs(full.dist[i] - np.array(rolls(k))).max() <= 1e-15
    i = B.position_index([15, 0, 0, 0, 0, 0])
    assert full.dist[i, 4] == pytest.approx(1 / 6 ** 4, abs=1e-15)   # four doubles in a row
    assert full.dist[i, 9:].sum() == 0.0                               # eight non-doubles do it


def test_every_distribution_is_a_distribution_within_bounds_from_the_rules(full):
    counts = B._all_positions(15, B._BINOM)
    checkers, pips = counts.sum(axis=1), counts @ np.arange(1, 7)
    assert (full.dist >= 0).all() and np.abs(full.dist.sum(axis=1) - 1).max() < 1e-12
    n = np.arange(B.SLOTS)
    assert np.abs((full.dist * n).sum(axis=1) - full.expected).max() < 1e-12
    used = full.dist > 0
    # a roll takes off at most 4 checkers, and removes at least 2 pips unless it finishes
    assert not (used & (n[None, :] < -(-checkers[:, None] // 4))).any()
    assert not (used & (n[None, :] > -(-pips[:, None] // 2))).any()
    # Wald: E[pips rolled per roll] = 7 + 7/6 (doubles count twice) = 49/6, and no roll removes more
    # pips than it shows, so E[rolls] * 49/6 >= pips
    assert (full.expected * 49 / 6 >= pips - 1e-9).all()
    # 32 slots are enough: the last one is never used; 15 on the 6-point can take 30 rolls (2-1 each time)
    assert not used[:, -1].any()
    assert np.flatnonzero(full.dist[B.position_index([0, 0, 0, 0, 0, 15])]).max() == 30
    assert np.flatnonzero(used.any(axis=0)).max() == 30


def test_another_checker_never_shortens_the_bearoff(full):
    counts = B._all_positions(15, B._BINOM)
    room = counts.sum(axis=1) < 15
    for q in range(6):
        more = counts[room].copy()
        more[:, q] += 1
        assert (full.expected[_indices(more)] >= full.expected[room] - 1e-12).all(), q


def test_the_classic_five_five_five_position(full):
    e = B.expected_rolls([0, 0, 0, 5, 5, 5], full)
    # computed: 10.0738 (not asserted); the bounds from the rules: Wald (75 pips / (49/6) = 9.18)
    # and at least 2 pips a roll (38 rolls at most)
    assert 75 * 6 / 49 < e < 38


# ---- the race ---------------------------------------------------------------------------------------
def test_p_win_race(full):
    for c in ([0, 0, 0, 5, 5, 5], [3, 2, 2, 0, 0, 1], [0, 0, 0, 0, 0, 1], [15, 0, 0, 0, 0, 0], [2, 2, 2, 2, 2, 2]):
        assert B.p_win_race(c, c, full) > 0.5                 # the side on roll is a roll ahead
        assert B.p_win_race([0] * 6, c, full) == 1.0          # already off
        assert B.p_win_race(c, [0] * 6, full) == 0.0          # the opponent is already off
    # one checker on each 6-point: me off at once (3/4), or in two rolls when the opponent misses too
    assert B.p_win_race([0, 0, 0, 0, 0, 1], [0, 0, 0, 0, 0, 1], full) == pytest.approx(0.75 + 0.25 * 0.25, abs=1e-15)
    assert B.p_win_race([1, 0, 0, 0, 0, 0], [0, 0, 0, 0, 0, 1], full) == 1.0
    # a sum over the two distributions: me and opp swapped is one minus the other side's, less the
    # chance both need the same number of rolls
    me, opp = [0, 0, 1, 3, 2, 1], [1, 1, 2, 2, 1, 0]
    dm, do = B.roll_distribution(me, full), B.roll_distribution(opp, full)
    assert B.p_win_race(me, opp, full) + B.p_win_race(opp, me, full) == pytest.approx(1 + float(dm @ do), abs=1e-12)


# ---- the file and the cached table ------------------------------------------------------------------
def test_save_and_load(full, tmp_path):
    exact = B.save_bearoff(str(tmp_path / "exact.bin"), full, np.float64)
    assert os.listdir(tmp_path) == ["exact.bin"]             # no ".npz" added to the name
    t = B.load_bearoff(exact)
    assert t.max_checkers == 15 and np.array_equal(t.dist, full.dist) and np.array_equal(t.expected, full.expected)
    small = B.load_bearoff(B.save_bearoff(str(tmp_path / "small.npz"), full))   # float32 by default
    assert np.array_equal(small.expected, full.expected)
    assert np.abs(small.dist - full.dist).max() < 1e-7 and (small.dist[full.dist == 0] == 0).all()
    assert os.path.getsize(tmp_path / "small.npz") < 3e6
    with np.load(exact) as f:
        fields = dict(f)
    np.savez_compressed(tmp_path / "old.npz", **dict(fields, version=np.int64(B.VERSION + 1)))
    with pytest.raises(ValueError, match="version"):
        B.load_bearoff(str(tmp_path / "old.npz"))


def test_bearoff_table_reads_the_shipped_file_or_builds_without_writing(full, tmp_path, monkeypatch):
    path = str(tmp_path / "data" / "bearoff_os15.npz")
    builds = []
    monkeypatch.setattr(B, "build_bearoff", lambda: builds.append(1) or full)    # (built above already)
    monkeypatch.setattr(B, "DATA_FILE", path)
    monkeypatch.setattr(B, "_CACHED", None)
    t = B.bearoff_table()
    assert builds == [1] and t is full and not os.path.exists(tmp_path / "data")
    assert B.bearoff_table() is t and builds == [1]           # once per process
    os.makedirs(tmp_path / "data")
    B.save_bearoff(path, full)
    monkeypatch.setattr(B, "_CACHED", None)
    loaded = B.bearoff_table()
    assert loaded is not t and np.abs(loaded.dist - full.dist).max() < 1e-7


# ---- the command ------------------------------------------------------------------------------------
def test_the_bearoff_command(full, capsys, monkeypatch, tmp_path):
    monkeypatch.setattr(B, "_CACHED", full)
    cmd = COMMANDS["bearoff"]
    assert cmd(["backgammon", "--position", "0,0,0,0,0,1"]) == 0
    out = capsys.readouterr().out
    assert "expected rolls 1.250000" in out and "1  0.750000000" in out and "2  0.250000000" in out
    assert cmd(["--position", "3,2,2,0,0,1"]) == 0
    assert f"{B.expected_rolls([3, 2, 2, 0, 0, 1], full):.6f}" in capsys.readouterr().out
    for bad in (["--position", "3,2"], ["--position", "9,9,0,0,0,0"], ["--position", "a,0,0,0,0,0"],
                ["--position", "-1,0,0,0,0,1"], [], ["--nope"], ["--build", str(tmp_path)]):
        assert cmd(["backgammon", *bad]) == 2, bad
        captured = capsys.readouterr()
        assert captured.err.startswith("error: ") and captured.err.count("\n") == 1, (bad, captured.err)
        assert "Traceback" not in captured.err


def test_the_bearoff_command_builds_a_file(full, capsys, tmp_path, monkeypatch):
    monkeypatch.setattr(B, "build_bearoff", lambda: full)                       # (built above already)
    path = tmp_path / "out" / "table.npz"
    assert COMMANDS["bearoff"](["backgammon", "--build", str(path), "--position", "15,0,0,0,0,0"]) == 0
    out = capsys.readouterr().out
    assert "built 54,264 positions" in out and path.exists() and "15 checker(s), 15 pips" in out
    assert np.array_equal(B.load_bearoff(str(path)).expected, full.expected)
