"""The endgame databases inside the checkers alpha-beta (games.checkers.search with
games.checkers.egdb.search_tables) and the ``alphabeta:...,egdb=`` option: the njit probe against
the Python probe, database values at interior nodes and at the root, won endings converted through
the game's own rules (eval.arena.play_game), and the search without a database unchanged.

Measured when written (the <= 5-piece database; both agents play from the database, the winner the
shortest mate, the loser the longest resistance, so every game lasts exactly the distance to mate):
2K v 1K, 2K+1M v 1K and 3K v 1K: 200 of 200 sampled wins each converted, the longest in 31, 27 and
23 plies; 3K v 2K (slow test): 200 of 200, the longest 59 plies, at most 44 plies without a capture
or man move. The longest wins anywhere in these classes are 33 (2K v 1K), 29 (3K v 1K), 41
(2K+1M v 1K) and 67 plies (3K v 2K), all under the 40-move rule's 80 plies from a fresh count.
"""
from __future__ import annotations

import os

import numpy as np
import pytest

from engine.game import TdplayError
from engine.search import Limits
from eval.arena import play_game
from games.checkers import egdb
from games.checkers.agents import AlphaBetaAgent, egdb_source, make_alphabeta_agent
from games.checkers.game import Checkers
from games.checkers.search import MATE, CheckersAlphaBeta

G = Checkers()


@pytest.fixture(scope="module")
def db4_dir(tmp_path_factory):
    """The <= 4-piece database, built where ``egdb=auto`` finds it under XDG_CACHE_HOME=<root>."""
    root = tmp_path_factory.mktemp("xdg")
    folder = os.path.join(str(root), "tdplay", "egdb", "checkers")
    egdb.build(4, out=folder)
    return folder


@pytest.fixture(scope="module")
def db4(db4_dir):
    return egdb.load(4, out=db4_dir)


def _random_position(rng, strong: str, weak: str):
    """A random position: ``strong``/``weak`` like "KKM" (kings, men) for two colours drawn at random,
    side to move at random; men never on their crowning row."""
    while True:
        kinds = list(strong) + list(weak)
        sq = rng.choice(32, len(kinds), replace=False)
        strong_black = bool(rng.integers(2))
        b = w = k = 0
        ok = True
        for i, (s, kind) in enumerate(zip(sq, kinds)):
            s = int(s)
            black = (i < len(strong)) == strong_black
            if kind == "M" and ((black and s >= 28) or (not black and s < 4)):
                ok = False
                break
            if black:
                b |= 1 << s
            else:
                w |= 1 << s
            if kind == "K":
                k |= 1 << s
        if ok:
            return G.make_state(b, w, k, int(rng.integers(2)))


def _wins(db, rng, strong, weak, n):
    """n distinct positions the database says are won for the side to move (not yet over)."""
    out, seen = [], set()
    while len(out) < n:
        s = _random_position(rng, strong, weak)
        p = egdb.probe(db, s)
        if p.result == 1 and G.outcome(s) is None and G.key(s) not in seen:
            seen.add(G.key(s))
            out.append((s, p.distance))
    return out


def _play_all(agents, positions):
    """Play each position to the end under the game's rules; (won, plies, distance, max quiet) rows."""
    rows = []
    for s, dist in positions:
        top = [0]

        def on_move(st, m, p):
            top[0] = max(top[0], st.quiet)
        r = play_game(G, agents, np.random.default_rng(0), [np.random.default_rng(1)] * 2,
                      record_moves=False, start=s, on_move=on_move)
        o = G.outcome(r.state)
        assert r.error is None and o is not None, r.error
        rows.append((o.winner == s.turn and o.reason == "no legal move", r.decisions, dist,
                     max(top[0], r.state.quiet)))
    return rows


# ---- the probe ---------------------------------------------------------------------------------
def test_njit_probe_matches_python_probe(db4, db4_dir):
    t = egdb.search_tables(4, db4_dir)
    assert t.code.dtype == np.uint8 and t.pieces == 4
    assert egdb.search_tables(4, db4_dir) is t                       # loaded once per process
    rng = np.random.default_rng(7)
    for strong, weak in (("KK", "K"), ("KM", "K"), ("KKM", "K"), ("KK", "KK"), ("MM", "KM"), ("M", "M")):
        for _ in range(300):
            s = _random_position(rng, strong, weak)
            p = egdb.probe(db4, s)
            c = int(egdb.probe_code(s.b, s.w, s.k, s.turn, t.code, t.sig_off, t.binom))
            if p.result == 0:
                assert c == egdb.CODE_DRAW
            else:
                d = c - egdb.CODE_BASE
                assert d == p.distance and (d % 2 == 1) == (p.result == 1)
    s = _random_position(rng, "KKK", "KK")                           # 5 pieces: not in the table
    assert egdb.probe_code(s.b, s.w, s.k, s.turn, t.code, t.sig_off, t.binom) == egdb.CODE_NONE
    assert np.array_equal(egdb.tables_of(db4).code, t.code)


def test_interior_nodes_take_the_database_value(db4, db4_dir):
    """A 5-piece root whose every move captures (to <= 4 pieces): the depth-1 search's value is the
    best of its successors' database values, a win in d being MATE - (1 + d)."""
    t = egdb.search_tables(4, db4_dir)
    rng = np.random.default_rng(3)
    done = 0
    while done < 40:
        s = _random_position(rng, "KKM", "KM")
        moves = G.legal_moves(s)
        if not moves or not all(bin(a.b | a.w).count("1") < 5 for a in (G.afterstate(s, m) for m in moves)):
            continue
        best = -10**9
        for m in moves:
            a = G.afterstate(s, m)
            p = egdb.probe(db4, a)
            v = 0 if p.result == 0 else -p.result * (MATE - (1 + p.distance))
            best = max(best, v)
        r = CheckersAlphaBeta(None, Limits(depth=1), tt_bits=10, game=G, egdb=t).search(s)
        assert r.value == best and r.depth == 1
        done += 1


def test_root_in_the_database_is_played_from_it(db4, db4_dir):
    t = egdb.search_tables(4, db4_dir)
    rng = np.random.default_rng(5)
    for s, dist in _wins(db4, rng, "KK", "K", 30):
        r = CheckersAlphaBeta(None, Limits(time=0.1), tt_bits=10, game=G, egdb=t).search(s)
        assert r.info.get("egdb") and r.depth == 0 and r.value == MATE - dist
        p = egdb.probe(db4, G.afterstate(s, r.move))
        assert (p.result, p.distance) == (-1, dist - 1)
    s = G.from_text("W:WK30:BK1,K2")                                  # lost: the longest resistance
    p = egdb.probe(db4, s)
    r = CheckersAlphaBeta(None, Limits(depth=4), tt_bits=10, game=G, egdb=t).search(s)
    assert p.result == -1 and r.value == -(MATE - p.distance)
    assert egdb.probe(db4, G.afterstate(s, r.move)) == (1, p.distance - 1)


# ---- won endings, played out -----------------------------------------------------------------
@pytest.mark.parametrize("strong, weak", [("KK", "K"), ("KKM", "K"), ("KKK", "K")])
def test_won_endings_are_won(db4, db4_dir, strong, weak):
    """200 sampled database wins of each class, both sides ``alphabeta:time=0.1,egdb=<db>`` (every
    move comes from the database, so the time limit is never used): each is won by the side to
    move, in exactly the distance to mate, within the 40-move rule."""
    rng = np.random.default_rng({"KK": 11, "KKM": 12, "KKK": 13}[strong])
    agents = [make_alphabeta_agent(G, time=0.1, egdb=db4_dir) for _ in range(2)]
    rows = _play_all(agents, _wins(db4, rng, strong, weak, 200))
    assert all(won for won, *_ in rows)
    assert all(plies == dist for _, plies, dist, _ in rows)
    assert max(q for *_, q in rows) < G.quiet_limit
    assert all(a.last.info.get("egdb") for a in agents)


def test_search_converts_through_the_database(db4, db4_dir):
    """2K v 2K wins 13 plies or more from mate, which need a capture first, played at depth 8 with
    only the <= 3-piece tables: the search finds the capture into a won 2K v 1K through its interior
    probes and the database plays it out. (Measured: 40 of 40 won, in 0.5 s; with egdb=off 11 of
    40, the rest drawn by the 40-move rule, in 3.4 s.)"""
    t3 = egdb.search_tables(3, db4_dir)
    rng = np.random.default_rng(17)
    pos = [(s, d) for s, d in _wins(db4, rng, "KK", "KK", 400) if d >= 13][:40]
    agents = [make_alphabeta_agent(G, depth=8, egdb="off") for _ in range(2)]
    for a in agents:
        a.searcher.egdb = t3
    rows = _play_all(agents, pos)
    assert len(rows) == 40 and all(won for won, *_ in rows)
    assert max(q for *_, q in rows) < G.quiet_limit


# ---- the option and the search without a database -------------------------------------------
def test_egdb_option(db4_dir, tmp_path, monkeypatch):
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "empty"))
    assert egdb_source("auto") is None and egdb_source(None) is None
    assert make_alphabeta_agent(G, depth=2).egdb_source is None
    monkeypatch.setenv("XDG_CACHE_HOME", db4_dir.split(os.sep + "tdplay" + os.sep)[0])
    assert egdb_source("auto") == (db4_dir, 4)
    a = make_alphabeta_agent(G, depth=2)
    assert a.egdb_source == (db4_dir, 4) and a.name == "alphabeta:depth=2"
    assert egdb_source("off") is None
    assert make_alphabeta_agent(G, depth=2, egdb="off").name == "alphabeta:depth=2,egdb=off"
    with pytest.raises(TdplayError, match="no checkers endgame database"):
        make_alphabeta_agent(G, depth=2, egdb=str(tmp_path / "nothing"))
    # read lazily: not at the opening, at the first position of <= 4 + 6 pieces
    a = make_alphabeta_agent(G, depth=1, egdb=db4_dir)
    a.reset(G, 0, None)
    a.act(G.new_initial_state())
    assert a.searcher.egdb is None
    a.act(G.from_text("B:W30,K19:BK6,K22"))
    assert a.searcher.egdb is egdb.search_tables(4, db4_dir)


# computed by the search before the database was wired in: (fen, nodes, move, value), depth 10
BEFORE = [
    ("B:W12,20,22,26,27,31,32,K8:B3,4,5,17,21", 9476, "4x11", -293),
    ("W:W18,22,23,25,26,27,29,30:B5,6,9,10,11,13,K32", 11261, "18-15", 260),
    ("B:WK20,K27:BK5,K14", 7110, "14-18", 0),
    ("W:WK10,K19:BK1,K2,K3", 21490, "10-14", -150),
    ("B:W30,K19:BK6,K22", 13326, "22-18", 52),
]


@pytest.mark.parametrize("fen, nodes, move, value", BEFORE)
def test_without_a_database_the_search_is_unchanged(fen, nodes, move, value):
    r = CheckersAlphaBeta(None, Limits(depth=10), tt_bits=16, game=G).search(G.from_text(fen))
    assert (r.nodes, str(r.move), r.value) == (nodes, move, value)
    a = AlphaBetaAgent(depth=10, egdb="off")
    a.searcher.tt_bits = 16
    a.reset(G, 0, None)
    a.act(G.from_text(fen))
    assert (a.last.nodes, str(a.last.move), a.last.value) == (nodes, move, value)


# ---- 3 kings v 2 kings: the 5-piece database ---------------------------------------------------
@pytest.mark.slow
def test_three_kings_beat_two(tmp_path_factory):
    """200 sampled 3K v 2K database wins at ``alphabeta:time=0.1,egdb=<<= 5 pieces>``: all won, in
    exactly the distance to mate, within the 40-move rule. Reuses the default folder's <= 5-piece
    database if it is built (else builds one, about 3.5 minutes)."""
    folder = egdb.default_dir()
    if egdb.complete_pieces(folder) < 5:
        folder = str(tmp_path_factory.mktemp("egdb5"))
        egdb.build(5, out=folder)
    db = egdb.load(5, out=folder, sigs=[(0, 3, 0, 2), (0, 2, 0, 3)])
    rng = np.random.default_rng(23)
    agents = [make_alphabeta_agent(G, time=0.1, egdb=folder) for _ in range(2)]
    rows = _play_all(agents, _wins(db, rng, "KKK", "KK", 200))
    assert all(won for won, *_ in rows)
    assert all(plies == dist for _, plies, dist, _ in rows)
    assert max(q for *_, q in rows) < G.quiet_limit
