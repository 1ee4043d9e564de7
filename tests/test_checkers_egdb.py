"""Checkers endgame databases (games.checkers.egdb): a plain-Python retrograde reference from the
Game API's legal moves, the successor-consistency check, known facts and the command."""
from __future__ import annotations

import itertools
import os
from collections import Counter, deque

import numpy as np
import pytest

from games.checkers import egdb
from games.checkers import kernels as bb
from games.checkers.game import Checkers

G = Checkers()


@pytest.fixture(scope="module")
def db4(tmp_path_factory):
    return egdb.build(4, out=str(tmp_path_factory.mktemp("egdb4")))


# ---- a plain reference: breadth-first retrograde over the Game API's moves ---------------------
def _positions(n: int, kinds: str = "bBwW"):
    """Every position (b, w, k, turn) of exactly n pieces, each side at least one."""
    for squares in itertools.combinations(range(32), n):
        for types in itertools.product(kinds, repeat=n):
            if not (set(types) & set("bB")) or not (set(types) & set("wW")):
                continue
            b = w = k = 0
            ok = True
            for s, t in zip(squares, types):
                if (t == "b" and s >= 28) or (t == "w" and s < 4):
                    ok = False
                    break
                if t in "bB":
                    b |= 1 << s
                else:
                    w |= 1 << s
                if t in "BW":
                    k |= 1 << s
            if ok:
                yield (b, w, k, 0)
                yield (b, w, k, 1)


def reference(max_pieces: int, kinds: str = "bBwW") -> dict:
    """{(b, w, k, turn): (result, plies to mate)} from ``Checkers.legal_moves``/``afterstate``: a
    position with no move is lost at 0; BFS in distance order (a loss at d makes its predecessors
    wins at d + 1; a position whose last open move becomes a win at d is a loss at d + 1); the rest
    are draws. The set is closed under moves (kings-only stays kings-only)."""
    children, parents = {}, {}
    todo = [p for n in range(2, max_pieces + 1) for p in _positions(n, kinds)]
    while todo:
        key = todo.pop()
        if key in children:
            continue
        s = G.make_state(*key)
        kids = [G.key(G.afterstate(s, m, check=False)) for m in G.legal_moves(s)]
        children[key] = kids
        for c in kids:
            parents.setdefault(c, []).append(key)
            if c not in children:
                todo.append(c)
    value, left, queue = {}, {key: len(kids) for key, kids in children.items()}, deque()
    for key, kids in children.items():
        if not kids:
            value[key] = (-1, 0)
            queue.append(key)
    while queue:
        key = queue.popleft()
        r, d = value[key]
        for p in parents.get(key, ()):
            if p in value:
                continue
            if r == -1:
                value[p] = (1, d + 1)
                queue.append(p)
            else:
                left[p] -= 1
                if left[p] == 0:
                    value[p] = (-1, d + 1)
                    queue.append(p)
    return {key: value.get(key, (0, 0)) for key in children}


def _check_against_reference(db, ref):
    bad = [(key, v, egdb.probe(db, G.make_state(*key))) for key, v in ref.items()
           if tuple(egdb.probe(db, G.make_state(*key))) != v]
    assert not bad, bad[:5]
    return Counter(v[0] for v in ref.values())


def test_reference_two_pieces_and_three_kings(db4):
    ref = reference(2)
    assert len([k for k in ref if k[0] and k[1]]) == 2 * 3488
    _check_against_reference(db4, ref)
    ref = reference(3, kinds="BW")          # kings only: closed under moves
    counts = _check_against_reference(db4, ref)
    assert sum(counts.values()) > 60000


@pytest.mark.slow
def test_reference_all_three_pieces(db4):
    ref = reference(3)
    _check_against_reference(db4, ref)
    assert len([k for k in ref if k[0] and k[1]]) == 2 * (3488 + 196032)


# ---- consistency -------------------------------------------------------------------------------
def test_verify_four_pieces(db4):
    rep = egdb.verify(db4)
    assert rep.ok, rep
    assert rep.positions == 3488 + 196032 + 6209316 == rep.wins + rep.losses + rep.draws


def test_verify_catches_a_wrong_value(db4):
    lo, hi = db4.slice_range((0, 2, 0, 1))
    bad = egdb.CheckersEGDB(db4.pieces, None, db4.slices, db4.val.copy(), db4.dist.copy(), db4.sig_off)
    i = next(i for i in range(lo, hi) if bad.val[i] == egdb.WIN and bad.dist[i] > 5)
    bad.dist[i] += 2
    assert egdb.verify(bad, sigs=[(1, 0, 1, 0)]).ok          # a group that never reaches it
    rep = egdb.verify(bad, sigs=[(0, 2, 0, 1)])
    assert rep.errors >= 1 and rep.first_error is not None


def test_index_round_trip_and_sizes():
    for sig in egdb.slices_for(3):
        for gi in range(egdb.slice_size(sig)):
            ok, b, w, k = egdb._unrank(gi, *sig, egdb._BINOM)
            if ok:
                assert not (b & ~k & bb.BLACK_CROWN) and not (w & ~k & bb.WHITE_CROWN)
                assert bin(b).count("1") + bin(w).count("1") == sum(sig)
    assert egdb.groups_for(2) == [((0, 1, 0, 1),), ((0, 1, 1, 0), (1, 0, 0, 1)), ((1, 0, 1, 0),)]


# ---- known facts -------------------------------------------------------------------------------
def _slice(db, sig):
    lo, hi = db.slice_range(sig)
    for gi in range(lo, hi):
        p = egdb.position_of(db, gi)
        if p is not None:
            yield p, int(db.val[gi]), int(db.dist[gi])


def _kids(b, w, k):
    s = G.make_state(b, w, k, 0)
    return [G.afterstate(s, m) for m in G.legal_moves(s)]


def test_two_kings_beat_one(db4):
    # 2 kings to move: 14,846 wins of 14,880; the 34 others are draws, 26 of them because every move
    # lets the lone king capture at once
    res = Counter()
    for (b, w, k), v, d in _slice(db4, (0, 2, 0, 1)):
        if v == egdb.WIN:
            res["win"] += 1
            continue
        assert v == egdb.DRAW
        res["all moves allow a capture" if all(bb.has_capture(c.b, c.w, c.k, 1) for c in _kids(b, w, k))
            else "other draw"] += 1
    assert res == {"win": 14846, "all moves allow a capture": 26, "other draw": 8}
    # the lone king to move: 13,018 losses of 14,880; of the 1,862 others 1,796 capture at once
    res = Counter()
    for (b, w, k), v, d in _slice(db4, (0, 1, 0, 2)):
        if v == egdb.LOSS:
            res["loss"] += 1
        else:
            res["capture" if bb.has_capture(b, w, k, 0) else "no capture"] += 1
    assert res == {"loss": 13018, "capture": 1796, "no capture": 66}
    assert res["loss"] / sum(res.values()) > 0.87
    assert db4.counts((0, 1, 0, 2))["max_distance"] == 34 and db4.counts((0, 2, 0, 1))["max_distance"] == 33


def test_king_against_king(db4):
    # 992 positions (Black to move): 654 draws; the decisive ones all end in a capture within 11 plies
    c = db4.counts((0, 1, 0, 1))
    assert c == {"win": 230, "loss": 108, "draw": 654, "max_distance": 11}
    for (b, w, k), v, d in _slice(db4, (0, 1, 0, 1)):
        if bb.has_capture(b, w, k, 0):
            assert v == egdb.WIN and d == 1


def test_man_against_king(db4):
    assert db4.counts((1, 0, 0, 1)) == {"win": 53, "loss": 241, "draw": 574, "max_distance": 12}
    assert db4.counts((0, 1, 1, 0)) == {"win": 331, "loss": 6, "draw": 531, "max_distance": 11}


def test_probe(db4):
    assert egdb.probe(db4, G.from_text("W:WK30:BK1,K2,K3,K4")) is None       # 5 pieces
    p = egdb.probe(db4, G.from_text("B:WK30:BK1,K2"))
    assert p.result == 1 and p.distance % 2 == 1
    # colours swapped and the board turned: the same value
    q = egdb.probe(db4, G.from_text("W:WK31,K32:BK3"))
    assert q == p
    assert egdb.probe(db4, G.from_text("B:W18:B14")) == (1, 1)          # 14x23 takes the last piece


# ---- storage and the command ---------------------------------------------------------------------
def test_files_resume_and_load(tmp_path):
    out = str(tmp_path / "db")
    a = egdb.build(3, out=out)
    files = sorted(os.listdir(out))
    assert files == sorted(egdb.slice_name(s) for s in egdb.slices_for(3))
    b = egdb.build(3, out=out)                     # everything on disk: nothing built
    assert not any(st["built"] for st in b.stats.values())
    assert np.array_equal(a.val, b.val) and np.array_equal(a.dist, b.dist)
    c = egdb.load(2, out=out)
    assert np.array_equal(c.val, a.val[:c.positions])
    with pytest.raises(FileNotFoundError):
        egdb.load(4, out=out)


def test_command(tmp_path, capsys):
    from scripts.cli import game_commands
    cmd = game_commands("checkers")["egdb"]
    out = str(tmp_path / "egdb")
    assert cmd(["checkers", "build", "--pieces", "3", "--out", out]) == 0
    text = capsys.readouterr().out
    assert "3 pieces: 196,032 positions" in text
    assert cmd(["verify", "--pieces", "3", "--out", out]) == 0
    assert "0 errors" in capsys.readouterr().out
    assert cmd(["probe", "--position", "B:WK30:BK1,K2", "--out", out]) == 0
    assert "Black to move wins in" in capsys.readouterr().out
    for argv, words in ([["probe", "--position", "B:W9:B33", "--out", out], "outside 1-32"],
                        [["build", "--pieces", "9", "--out", out], "--pieces"],
                        [["verify", "--pieces", "4", "--out", out], "missing"],
                        [["frobnicate"], "invalid choice"]):
        assert cmd(argv) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and words in err and "Traceback" not in err, err
    assert cmd(["--help"]) == 0
    assert "build" in capsys.readouterr().out
