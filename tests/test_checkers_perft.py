"""Perft: the numba bulk counter against tests/data/checkers/perft.txt and the slow reference."""
from __future__ import annotations

from pathlib import Path

import pytest

from games.checkers import Checkers, reference
from games.checkers.kernels import perft

G = Checkers()
DATA = Path(__file__).parent / "data" / "checkers" / "perft.txt"


def _table():
    rows = []
    for line in DATA.read_text().splitlines():
        if line.strip() and not line.startswith("#"):
            fen, d, a, u = (x.strip() for x in line.split(";"))
            rows.append((fen, int(d), int(a), int(u)))
    return rows


def _state(fen):
    return G.new_initial_state() if fen == "start" else G.from_text(fen)


def _cases(lo, hi):
    return [r for r in _table() if lo <= r[1] <= hi and (r[0] == "start" or lo == 1)]


OEIS_A133046 = [7, 49, 302, 1469, 7361, 36768, 179740, 845931, 3963680, 18391564, 85242128]


def test_table_starts_with_oeis():
    start = {d: a for f, d, a, _ in _table() if f == "start"}
    assert [start[d] for d in range(1, 12)] == OEIS_A133046
    assert start[12] == 388623673


@pytest.mark.parametrize("fen,depth,all_paths,unique", _cases(1, 9))
def test_perft(fen, depth, all_paths, unique):
    s = _state(fen)
    assert perft(s.b, s.w, s.k, s.turn, depth, False) == all_paths
    assert perft(s.b, s.w, s.k, s.turn, depth, True) == unique


@pytest.mark.slow
@pytest.mark.parametrize("fen,depth,all_paths,unique", [r for r in _table() if 10 <= r[1] <= 11])
def test_perft_deep(fen, depth, all_paths, unique):
    s = _state(fen)
    assert perft(s.b, s.w, s.k, s.turn, depth, False) == all_paths
    assert perft(s.b, s.w, s.k, s.turn, depth, True) == unique


def _ref_perft(b, w, k, t, depth, unique):
    if depth == 0:
        return 1
    moves = reference.legal_moves(b, w, k, t)
    after = {a for _, a in moves} if unique else [a for _, a in moves]
    return sum(_ref_perft(*a, 1 - t, depth - 1, unique) for a in after)


@pytest.mark.parametrize("fen,depth,all_paths,unique", [r for r in _table() if r[1] <= 4])
def test_reference_perft(fen, depth, all_paths, unique):
    s = _state(fen)
    assert _ref_perft(s.b, s.w, s.k, s.turn, depth, False) == all_paths
    assert _ref_perft(s.b, s.w, s.k, s.turn, depth, True) == unique


def test_game_legal_moves_count_unique_afterstates():
    def walk(s, d):
        if d == 0:
            return 1
        return sum(walk(G.afterstate(s, m, check=False), d - 1) for m in G.legal_moves(s))

    for fen, depth, _, unique in _table():
        if depth == 3:
            assert walk(_state(fen), 3) == unique
