"""Jellyfish / GNU Backgammon .mat import (games/backgammon/matimport.py): real files written by
``tdplay arena`` replayed against their results.jsonl, a hand-written money game with a double, a
take, a redouble and a drop, a file laid out as GNU Backgammon writes it, and one test per
malformed input with its exact one-line message."""
from __future__ import annotations

import json
import os
import re
import subprocess
import sys

import pytest

from engine.game import TdplayError
from games.backgammon.cubeful import DOUBLE, PASS, ROLL, TAKE
from games.backgammon.matimport import jf_to_gnubg, parse_mat, replay_mat
from games.backgammon.records import _mat_name

TDPLAY = os.path.join(os.path.dirname(sys.executable), "tdplay")
MODEL = "models/backgammon/model.pt"
ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def _arena(out, game):
    if not os.path.exists(os.path.join(ROOT, MODEL)):
        pytest.skip(f"{MODEL} is not there")
    subprocess.run([TDPLAY, "arena", game, "--agents", f"td:model={MODEL},ply=1", "pubeval",
                    "--games", "6", "--seed", "3", "--out", str(out)], check=True, cwd=ROOT,
                   stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    text = open(os.path.join(out, "pair0.mat")).read()
    recs = [json.loads(l) for l in open(os.path.join(out, "results.jsonl"))]
    return text, [r for r in recs if r.get("type") == "game"]


@pytest.fixture(scope="module")
def cube_run(tmp_path_factory):
    return _arena(tmp_path_factory.mktemp("cube"), "backgammon:cube=money")


@pytest.fixture(scope="module")
def plain_run(tmp_path_factory):
    return _arena(tmp_path_factory.mktemp("plain"), "backgammon")


def _columns(rec, left):
    return [0 if rec["seats"][seat] == left else 1 for seat in (0, 1)]


@pytest.mark.parametrize("run", ["cube_run", "plain_run"])
def test_arena_files_replay_to_their_records(run, request):
    text, recs = request.getfixturevalue(run)
    mat = parse_mat(text)
    assert mat.match_length == 0 and len(mat.games) == len(recs) == 6
    left, right = recs[0]["seats"]
    score = {left: 0, right: 0}
    for g, rec in zip(mat.games, recs):
        col = _columns(rec, left)
        # export -> parse: players, scores, result
        assert g.players == (_mat_name(left), _mat_name(right))
        assert g.scores == (score[left], score[right])
        score[rec["seats"][rec["winner"]]] += int(abs(rec["returns"][rec["winner"]]))
        assert g.winner == col[rec["winner"]] and g.points == abs(rec["returns"][rec["winner"]])
        rp = replay_mat(mat, g.number)
        want = [0.0, 0.0]
        for seat in (0, 1):
            want[col[seat]] = rec["returns"][seat]
        assert list(rp.outcome.returns) == want
        assert rp.outcome.winner == col[rec["winner"]]
        # the decisions the file names are the record's moves, in its notation
        named = [t for t, i in zip(rp.texts, rp.actions) if i >= 0]
        if run == "cube_run":
            assert rp.texts == rec["moves"]              # "roll" decisions included
        else:
            assert named == rec["moves"]
            assert set(t for t, i in zip(rp.texts, rp.actions) if i < 0) <= {"roll"}
        # checker plays: the record's, and the file's cells
        rec_plays = sum(1 for st in _record_decisions(rec) if st)
        assert rp.checker_plays == rec_plays == sum(a.kind == "move" for a in g.actions)
        # cube actions round trip
        cube_moves = [t for t in rec["moves"] if t in ("double", "take")]
        cube_cells = [a.kind for a in g.actions if a.kind in ("double", "take", "drop")]
        assert [{"double": "double", "take": "take", "drop": "pass"}[k] for k in cube_cells][:len(cube_moves)] \
            == cube_moves
        if run == "plain_run":
            assert not cube_cells and rp.jacoby in (None, False)
            if rec["reason"] != "single":
                assert rp.jacoby is False        # a cubeless gammon counts 2: no Jacoby rule
        assert rp.final is rp.states[-1]


def _record_decisions(rec):
    """True per checker play of a record (cube words and the 'pass' answering a double are not)."""
    out, prev = [], None
    for t in rec["moves"]:
        out.append(not (t in ("roll", "double", "take") or (t == "pass" and prev == "double")))
        prev = t
    return out


def test_arena_file_tamper_result_is_refused(plain_run):
    text, recs = plain_run
    mat = parse_mat(text)
    g = mat.games[0]
    side = ("left", "right")
    assert g.points == 1 and recs[0]["reason"] == "single"
    k = g.result_line - 1
    lines = text.splitlines()[:k + 1]            # game 1 alone: game 2's scores would not follow
    lines[k] = lines[k].replace("Wins 1 point", "Wins 2 points")
    bad = parse_mat("\n".join(lines))
    with pytest.raises(TdplayError) as e:
        replay_mat(bad, 1)
    assert str(e.value) == (f"game 1, line {g.result_line}: 'Wins 2 points' differs from the replay: the "
                            f"{side[g.winner]} column wins a single with the cube at 1, 1 point(s)")
    lines = text.splitlines()[:k + 1]
    lines[k] = (" " * 34 if g.winner == 0 else "     ") + "Wins 1 point"
    with pytest.raises(TdplayError) as e:
        replay_mat(parse_mat("\n".join(lines)), 1)
    assert str(e.value) == (f"game 1, line {g.result_line}: 'Wins 1 point' stands in the "
                            f"{side[1 - g.winner]} column, but the {side[g.winner]} column won")


MONEY = """\
; [Site "hand-written"]
; [EventDate "2024.05.01"]

 0 point match

 Game 1
 Alice : 0                      Bob : 0
  1) 31: 8/5 6/5                64: 24/18 18/14
  2) Doubles => 2               Takes
  3) 52: 13/8 13/11*            Doubles => 4
  4) Takes                      43: 25/22 13/9
  5) Doubles => 8               Drops
     Wins 4 points
"""


def test_hand_written_money_game():
    mat = parse_mat(MONEY)
    g, = mat.games
    assert (mat.match_length, g.players, g.scores, g.winner, g.points) == (0, ("Alice", "Bob"), (0, 0), 0, 4)
    assert [(a.player, a.kind, a.dice, a.line) for a in g.actions] == [
        (0, "move", (3, 1), 8), (1, "move", (6, 4), 8), (0, "double", None, 9), (1, "take", None, 9),
        (0, "move", (5, 2), 10), (1, "double", None, 10), (0, "take", None, 11), (1, "move", (4, 3), 11),
        (0, "double", None, 12), (1, "drop", None, 12)]
    assert [a.value for a in g.actions if a.kind == "double"] == [2, 4, 8]
    rp = replay_mat(mat, 1)
    assert rp.texts == ["8/5 6/5", "roll", "24/14", "double", "take", "13/11* 13/8", "double", "take",
                        "bar/22 13/9", "double", "pass"]
    assert rp.moves[1] == ROLL and rp.moves[3] == DOUBLE and rp.moves[4] == TAKE and rp.moves[-1] == PASS
    assert rp.actions == [0, -1, 1, 2, 3, 4, 5, 6, 7, 8, 9]
    assert rp.outcome.returns == (4.0, -4.0) and rp.outcome.reason == "dropped" and rp.jacoby is None
    assert rp.checker_plays == 4
    s = rp.final
    assert (s.cube, s.owner, s.dropped) == (4, 0, 1)


def _gnubg_game(out, number, names, scores, cells):
    """Rows as GNU Backgammon's ExportGameJF prints them (export.c in gnubg, e.g.
    github.com/mormegil-cz/gnubg): `` %-31s%s : %d`` for the players, ``%3d) %-27s `` for a left
    cell, a right cell as is; ``" Doubles => %d"``, ``" Takes"``, a left ``" Drops"`` followed by 23
    spaces and ``Wins``, a right one by a new line and 6 spaces; an opening by the right column
    starts ``"  1)"`` and 29 spaces."""
    out.append(" Game %d" % number)
    out.append(" %-31s%s : %d" % ("%s : %d" % (names[0], scores[0]), names[1], scores[1]))
    row, i, line = 1, 0, ""
    for who, cell in cells:
        if i == 0 and who == 1:
            line, i = "  1)                             ", 1
        if i % 2 == 0:
            line = "%3d) %-27s " % (i // 2 + 1, cell)
        else:
            out.extend((line + cell).split("\n"))
            line = ""
        i += 1
    if line:
        out.append(line)
    out.append("")


def test_gnubg_style_file():
    # No verbatim GNU Backgammon .mat export was found in the search corpus (the samples there are
    # elided with "..." or written by other programs), so this file is laid out by gnubg's own
    # printf formats (ExportMatchMat / ExportGameJF, export.c, mormegil-cz/gnubg on GitHub).
    out = ['; [Site "tdplay tests"]', '; [EventDate "2024.05.01"]', "", " 0 point match", ""]
    _gnubg_game(out, 1, ("alice", "bob"), (0, 0), [
        (1, "31: 8/5 6/5 "), (0, "64: 24/18 18/14 "), (1, " Doubles => 2"),
        (0, " Drops" + " " * 23 + "Wins 1 point")])
    _gnubg_game(out, 2, ("alice", "bob"), (0, 1), [
        (0, "31: 8/5 6/5 "), (1, "64: 24/18 18/14 "), (0, " Doubles => 2"),
        (1, " Drops\n      Wins 1 point\n")])
    text = "\n".join(out) + "\n"
    assert "  1)                             31: 8/5 6/5 " in text
    assert re.search(r"^  3\)  Drops {23}Wins 1 point $", text, re.M)
    assert re.search(r"^  2\)  Doubles => 2 +Drops\n      Wins 1 point\n", text, re.M)
    mat = parse_mat(text)
    g1, g2 = mat.games
    assert (g1.players, g1.scores, g1.winner, g1.points) == (("alice", "bob"), (0, 0), 1, 1)
    assert (g2.scores, g2.winner, g2.points) == ((0, 1), 0, 1)
    assert [(a.player, a.kind) for a in g1.actions] == [(1, "move"), (0, "move"), (1, "double"), (0, "drop")]
    assert [(a.player, a.kind) for a in g2.actions] == [(0, "move"), (1, "move"), (0, "double"), (1, "drop")]
    r1, r2 = replay_mat(mat, 1), replay_mat(mat, 2)
    assert r1.texts == ["8/5 6/5", "roll", "24/14", "double", "pass"]
    assert r1.outcome.returns == (-1.0, 1.0) and r2.outcome.returns == (1.0, -1.0)
    with pytest.raises(TdplayError, match=r"^game 3: the file has 2 game\(s\)$"):
        replay_mat(mat, 3)


def test_jellyfish_steps_to_gnubg():
    assert jf_to_gnubg("25/22 6/0 13/7*") == "bar/22 6/off 13/7*"
    assert jf_to_gnubg("") == "pass"
    assert jf_to_gnubg("8/4(2)") == "8/4(2)"


HEAD = " 0 point match\n\n Game 1\n Alice : 0                      Bob : 0\n"


def _msg(text):
    with pytest.raises(TdplayError) as e:
        mat = parse_mat(text)
        for g in mat.games:
            replay_mat(mat, g.number)
    msg = str(e.value)
    assert "\n" not in msg
    return msg


@pytest.mark.parametrize("text, message", [
    ("", "line 1: no ' N point match' header: the file has no match"),
    ("; [Site \"x\"]\n\n", "line 1: no ' N point match' header: the file has no match"),
    (" Game 1\n Alice : 0   Bob : 0\n  1) 31: 8/5 6/5\n",
     "line 1: 'Game 1' is not the ' N point match' header"),
    (" 0 point match\n", "line 1: the match has no ' Game 1'"),
    (" 0 point match\n\n Game 2\n", "line 3: 'Game 2' is out of order: expected ' Game 1'"),
    (" 0 point match\n\n Gamma 1\n", "line 3: expected ' Game 1', got 'Gamma 1'"),
    (" 0 point match\n\n Game 1\n", "game 1, line 3: the game has no players line 'name : score   name : score'"),
    (" 0 point match\n\n Game 1\n Alice 0 Bob 0\n",
     "game 1, line 4: 'Alice 0 Bob 0' is not the players line 'name : score   name : score'"),
    (HEAD, "game 1, line 3: the game has no moves"),
    (HEAD + "  1) 7x: 13/7\n", "game 1, line 5: '7x: 13/7' is not a roll"),
    (HEAD + "  1) 70: 13/7\n", "game 1, line 5: '70: 13/7' is not a roll"),
    (HEAD + "  2) 31: 8/5 6/5\n", "game 1, line 5: row 2) is out of order: expected 1)"),
    (HEAD + "  1) 31: 8/5 6/5      42: 8/4 6/4\n  3) 31: 8/5 6/5\n",
     "game 1, line 6: row 3) is out of order: expected 2)"),
    (HEAD + "  1) 31: 8/5 6/5      42: 8/4 6/4\n  2) Resigns\n",
     "game 1, line 6: 'Resigns' is not a cell (expected a roll 'DD: play', 'Doubles => N', 'Takes', "
     "'Drops' or 'Wins N points')"),
    (HEAD + "  1) 31: 8/5 6/5      42: 8/4 6/4\n  2)\n", "game 1, line 6: row 2) is empty"),
    (HEAD + "  1) 31: 8/5 6/27\n",
     "game 1, line 5: '6/27' in '31: 8/5 6/27' is not a checker step (such as 13/7, 25/22 or 6/0)"),
    (HEAD + "  1) 31: 8/5 six\n",
     "game 1, line 5: 'six' in '31: 8/5 six' is not a checker step (such as 13/7, 25/22 or 6/0)"),
    (HEAD + "  1) 31: 8/5 6/5      42: 8/4 6/4    51: 13/8 6/5\n",
     "game 1, line 5: row 1) has 3 cells; a row has at most two"),
    (HEAD + "  1) 33: 8/5 8/5 6/3 6/3\n",
     "game 1, line 5: '33: 8/5 8/5 6/3 6/3': the opening roll is never a double (ties are rolled again)"),
    (HEAD + "  1) Doubles => 2\n",
     "game 1, line 5: 'Doubles => 2': a game opens with the opening roll, not a cube action"),
    (HEAD + "  1) 31: 8/5 6/5                Doubles => 2\n  2) Beavers => 4\n",
     "game 1, line 6: 'Beavers => 4': beavers are not played here (the game has no beavers)"),
    (HEAD + "  1) 31: 8/5 6/5                Doubles => 3\n",
     "game 1, line 5: 'Doubles => 3' disagrees with the cube at 1: expected 'Doubles => 2'"),
    (HEAD + "  1) 31: 8/5 6/5                Doubles 2\n", "game 1, line 5: 'Doubles 2' is not 'Doubles => N'"),
    (HEAD + "  1) 31: 8/5 6/5                Takes\n", "game 1, line 5: 'Takes' answers no double"),
    (HEAD + "  1) 31: 8/5 6/5                Doubles => 2\n  2) 42: 8/4 6/4\n",
     "game 1, line 6: '42: 8/4 6/4': the double on line 5 needs 'Takes' or 'Drops' first"),
    (HEAD + "  1) 31: 8/5 6/5                Doubles => 2\n  2) Drops\n     Wins 1 point\n",
     "game 1, line 7: 'Wins 1 point' stands in the column of the player who dropped"),
    (HEAD + "  1) 31: 8/5 6/5                Doubles => 2\n  2) Drops\n",
     "game 1, line 6: a dropped double needs the doubler's 'Wins' line"),
    (HEAD + "  1) 31: 8/5 6/5                Doubles => 2\n  2) Drops                    Wins 2 points\n",
     "game 1, line 6: 'Wins 2 points' disagrees with the cube: a dropped double to 2 wins 1 point"),
    (HEAD + "  1) 31: 8/5 6/5                Doubles => 2\n  2) Takes                    Wins 3 points\n",
     "game 1, line 6: 'Wins 3 points' disagrees with the cube at 2: a game wins 2, 4 or 6 points"),
    (HEAD + "  1) 31: 8/5 6/5                Doubles => 2\n  2) Drops                    Wins 1 point\n"
            "  3) 42: 8/4 6/4\n", "game 1, line 7: '42: 8/4 6/4' follows the game's result (line 6)"),
    (HEAD + "  1) 31: 8/5 6/5                Doubles => 2\n  2) Drops                    Win 1 point\n",
     "game 1, line 6: 'Win 1 point' is not 'Wins N point(s)'"),
    (HEAD + "  1) 31: 8/5 6/5      42: 8/4 6/4\n  2)                            51: 13/8 6/5\n",
     "game 1, line 6: '51: 13/8 6/5': the right column acts twice in a row (line 5 was also its)"),
    (HEAD + "  1) 31: 8/5 6/5      42: 8/4 6/4\n  hello\n",
     "game 1, line 6: 'hello' is neither a numbered row 'n) ...' nor a 'Wins' line"),
    (HEAD + "  1) 31: 8/5 6/5      42: 8/4 6/4\n\n Game 2\n Alice : 0   Bob : 0\n  1) 31: 8/5 6/5\n",
     "game 2, line 8: game 1 has no result, yet game 2 follows it"),
    (HEAD + "  1) 31: 8/5 6/5      Doubles => 2\n  2) Drops                    Wins 1 point\n\n"
            " Game 2\n Alice : 0   Bob : 0\n  1) 31: 8/5 6/5\n",
     "game 2, line 9: scores 0-0 do not follow game 1 (0-0, then 1 to 'Bob'): expected 0-1"),
    (HEAD + "  1) 31: 8/5 6/5      Doubles => 2\n  2) Drops                    Wins 1 point\n\n"
            " Game 2\n Bob : 0   Alice : 1\n  1) 31: 8/5 6/5\n",
     "game 2, line 9: players 'Bob' and 'Alice' are not game 1's ('Alice' and 'Bob')"),
    (HEAD + "  1)                      31: 8/5 6/5    42: 8/4 6/4\n",
     "game 1, line 5: '31: 8/5 6/5' stands in the right column, yet '42: 8/4 6/4' follows it"),
    # replay: the rules
    (HEAD + "  1) 31: 8/5 6/5      64: 24/18 18/14\n  2) Doubles => 2               Takes\n"
            "  3) 52: 13/8 13/11*            Doubles => 4\n  4) Takes                      43: 25/22 13/9\n"
            "  5) 21: 6/4 5/4                Doubles => 8\n",
     "game 1, line 9: 'Doubles => 8': the right column may not double (the cube is the opponent's)"),
    (HEAD + "  1) 31: 8/5 6/5      64: 24/18 18/14\n  2) 52: 13/8 13/11\n     Wins 4 points\n",
     "game 1, line 7: 'Wins 4 points' disagrees with the cube at 1: a game wins 1, 2 or 3 points"),
])
def test_malformed(text, message):
    assert _msg(text) == message


def test_illegal_play_is_one_line():
    msg = _msg(HEAD + "  1) 31: 8/4 6/5\n")
    assert re.match(r"^game 1, line 5: '31: 8/4 6/5' is not a legal play: .*legal moves: .*8/5 6/5", msg)
    # 13/11 without its '*' is read as the hit it is; then a dance with 63 is illegal (bar/22 enters)
    msg = _msg(HEAD + "  1) 31: 8/5 6/5      64: 24/18 18/14\n  2) 52: 13/8 13/11    63:\n")
    assert msg.startswith("game 1, line 6: '63:' is not a legal play: cannot pass in this position")


# ------------------------------------------------------------------------------------------------
# GNU Backgammon's own exports (tests/data/backgammon, README.md there): matches and a money session
# ------------------------------------------------------------------------------------------------
DATA = os.path.join(ROOT, "tests", "data", "backgammon")
FIXTURES = sorted(f for f in os.listdir(DATA) if f.endswith(".mat"))


def _fixture(name):
    with open(os.path.join(DATA, name)) as f:
        return f.read()


def test_fixtures_are_there():
    assert {"match3_seed11.mat", "match5_seed12.mat", "match5_seed15.mat", "match7_seed13.mat",
            "money_seed7.mat"} <= set(FIXTURES)
    assert sum(os.path.getsize(os.path.join(DATA, f)) for f in FIXTURES) < 60_000


@pytest.mark.parametrize("name", FIXTURES)
def test_gnubg_file_replays(name):
    """Every game of a gnubg export replays on its rules (money, or match=L from the game's score):
    the results are the file's, the scores chain through the match game's own next opening, the
    Crawford game has no cube action and the games after it are post-Crawford."""
    from engine.game import TERMINAL
    from engine.registry import load_game
    mat = parse_mat(_fixture(name))
    L = mat.match_length
    G = load_game("backgammon", match=L) if L else load_game("backgammon", cube="money")
    seen_crawford = False
    for g in mat.games:
        rp = replay_mat(mat, g.number, G)
        assert rp.outcome is not None and rp.outcome.winner == g.winner
        assert abs(rp.outcome.returns[g.winner]) == g.points and sum(rp.outcome.returns) == 0
        assert (rp.match_length, rp.score) == (L, g.scores)
        assert rp.checker_plays == sum(a.kind == "move" for a in g.actions)
        assert len(rp.decisions) == len(rp.moves) == len(rp.texts) == len(rp.actions)
        for s, m in zip(rp.decisions, rp.moves):     # the analysis module's view: each move is legal there
            G.check_move(s, m)
            assert s.score == (g.scores if L else (0, 0)) and s.crawford == rp.crawford
        assert rp.end is not None
        if rp.resigned:
            assert rp.outcome.reason == "resigned" and G.current_player(rp.final) != TERMINAL
            assert rp.final is rp.end and rp.final.pos.turn >= 0         # the unfinished position
        else:
            assert rp.outcome.reason in ("single", "gammon", "backgammon", "dropped")
            assert G.base.outcome(rp.end.pos) is not None or rp.end.dropped >= 0
        if L:
            assert rp.crawford == (L - 1 in g.scores and not seen_crawford)
            assert rp.post_crawford == (L - 1 in g.scores and seen_crawford)
            seen_crawford = seen_crawford or rp.crawford
            if rp.crawford:
                assert not any(a.kind != "move" for a in g.actions)
            after = list(g.scores)
            after[g.winner] += g.points
            if g.number < len(mat.games):
                assert mat.games[g.number].scores == tuple(after)
                if not rp.resigned:                      # the game itself moved on to the next game
                    assert rp.final.pos.turn < 0 and rp.final.score == tuple(after)
                    assert rp.final.crawford == (L - 1 in after and L - 1 not in g.scores)
            else:
                assert max(after) >= L                   # the file's last game wins the match
                if not rp.resigned:
                    assert G.current_player(rp.final) == TERMINAL
        else:
            assert not rp.crawford and not rp.post_crawford
            assert G.current_player(rp.final) == TERMINAL or rp.resigned
    if L:
        assert seen_crawford


def test_gnubg_fixture_details():
    """What the files hold, as replayed: resignations, the Crawford and post-Crawford games, and a
    post-Crawford double (the cube is back)."""
    mat = parse_mat(_fixture("match3_seed11.mat"))
    r1, r2, r3 = (replay_mat(mat, n) for n in (1, 2, 3))
    assert r1.resigned and r1.outcome.reason == "resigned" and r1.outcome.returns == (-2.0, 2.0)
    assert r1.final.cube == 2 and not r1.crawford
    assert r2.crawford and not r2.post_crawford and r2.score == (0, 2) and not r2.resigned
    assert r2.outcome.reason == "single" and r2.outcome.returns == (1.0, -1.0)
    assert r3.post_crawford and r3.score == (1, 2) and r3.resigned and r3.outcome.returns == (4.0, -4.0)
    assert "double" in r3.texts and r3.final.cube == 2
    m5 = parse_mat(_fixture("match5_seed12.mat"))
    assert [replay_mat(m5, n).outcome.reason for n in (1, 2, 3, 4)] == ["gammon", "gammon", "single", "resigned"]
    assert [(replay_mat(m5, n).crawford, replay_mat(m5, n).post_crawford) for n in (1, 2, 3, 4)] == [
        (False, False), (True, False), (False, True), (False, True)]
    money = parse_mat(_fixture("money_seed7.mat"))
    assert money.match_length == 0
    rps = [replay_mat(money, g.number) for g in money.games]
    assert [r.resigned for r in rps] == [g.winner is not None and r.outcome.reason == "resigned"
                                         for g, r in zip(money.games, rps)]
    assert any(r.resigned for r in rps) and rps[0].outcome.reason == "dropped"


def _crawford_double(text):
    """match3_seed11.mat with game 2 (the Crawford game) cut after its first row, where the left
    column doubles and the right drops."""
    lines = text.splitlines()
    g2 = lines.index(" Game 2")
    g3 = lines.index(" Game 3")
    body = lines[:g2 + 3] + ["  2)  Doubles => 2                Drops", "      Wins 1 point", ""]
    return "\n".join(body + lines[g3:]) + "\n", g2 + 4


def test_double_in_the_crawford_game_is_refused():
    text, line = _crawford_double(_fixture("match3_seed11.mat"))
    mat = parse_mat(text)                               # the file itself reads: the scores still chain
    with pytest.raises(TdplayError) as e:
        replay_mat(mat, 2)
    assert str(e.value) == (f"game 2, line {line}: 'Doubles => 2': no doubling in the Crawford game "
                            "(score 0-2 of a 3 point match, a side 1-away for the first time in the file)")
    replay_mat(mat, 3)                                  # the post-Crawford game keeps its double


def test_tampered_result_of_a_match_game_is_refused():
    text = _fixture("match5_seed12.mat")
    mat = parse_mat(text)
    g3 = mat.games[2]                                   # 4-2, the right column wins a single at cube 2
    lines = text.splitlines()
    k = g3.result_line - 1
    assert lines[k].strip() == "Wins 2 points"
    lines[k] = lines[k].replace("Wins 2 points", "Wins 4 points")
    with pytest.raises(TdplayError) as e:               # the next game's score no longer follows
        parse_mat("\n".join(lines))
    assert str(e.value) == ("game 4, line 127: scores 4-4 do not follow game 3 (4-2, then 4 to 'root'): "
                            "expected 4-6")
    cut = parse_mat("\n".join(lines[:k + 1]))           # game 3 the file's last: the replay checks it
    with pytest.raises(TdplayError) as e:
        replay_mat(cut, 3)
    assert str(e.value) == (f"game 3, line {g3.result_line}: 'Wins 4 points' differs from the replay: "
                            "the right column wins a single with the cube at 2, 2 point(s)")
    lines[k] = lines[k].replace("Wins 4 points", "Wins 5 points")
    with pytest.raises(TdplayError) as e:
        parse_mat("\n".join(lines[:k + 1]))
    assert str(e.value) == (f"game 3, line {g3.result_line}: 'Wins 5 points' disagrees with the cube at 2: "
                            "a game wins 2, 4 or 6 points")


def test_a_resignation_is_checked_against_the_cube_and_the_score():
    text = _fixture("match3_seed11.mat")
    mat = parse_mat(text)
    g1 = mat.games[0]                                   # resigned at cube 2 for 2 points
    lines = text.splitlines()
    k = g1.result_line - 1
    lines[k] = lines[k].replace("Wins 2 points", "Wins 4 points")     # a gammon resigned: accepted
    rp = replay_mat(parse_mat("\n".join(lines[:k + 1])), 1)
    assert rp.resigned and rp.outcome.returns == (-4.0, 4.0)
    # a game after the one that won the match: refused at that game and at the winning one
    extra = text.rstrip("\n").splitlines()
    g3 = extra.index(" Game 3")
    extra += [""] + [" Game 4", " gnubg : 5                      root : 2"] + extra[g3 + 2:]
    bad = parse_mat("\n".join(extra) + "\n")
    with pytest.raises(TdplayError) as e:
        replay_mat(bad, 3)
    assert str(e.value) == (f"game 4, line {bad.games[3].line}: the match to 3 is over after game 3 (5-2), "
                            "yet game 4 follows")
    with pytest.raises(TdplayError) as e:
        replay_mat(bad, 4)
    assert str(e.value) == (f"game 4, line {bad.games[3].players_line}: the score 5-2 has already won the "
                            "3 point match")


def test_crawford_is_inferred_from_the_scores():
    from games.backgammon.matimport import crawford_game
    game = "  1) 31: 8/5 6/5      64: 24/18 18/14\n  2) 52: 13/8 13/11\n     Wins 1 point\n"

    def mat(L, *scores):
        out = [f" {L} point match", ""]
        for n, (a, b) in enumerate(scores, 1):
            out += [f" Game {n}", f" A : {a}                      B : {b}", game]
        return parse_mat("\n".join(out))
    m = mat(5, (2, 3), (3, 3), (4, 3))         # the left column resigns no game: it wins a point each
    assert [crawford_game(m, n) for n in (1, 2, 3)] == [False, False, True]
    assert [replay_mat(m, n).crawford for n in (1, 2, 3)] == [False, False, True]
    m = mat(5, (4, 2))                         # the file starts at 1-away: taken for the Crawford game
    assert crawford_game(m, 1) and replay_mat(m, 1).crawford
    m = mat(5, (3, 4), (4, 4))
    assert crawford_game(m, 1) and not crawford_game(m, 2) and replay_mat(m, 2).post_crawford
    m = mat(5, (4, 4))                         # both 1-away: post-Crawford
    assert not crawford_game(m, 1) and replay_mat(m, 1).post_crawford
    m = mat(1, (0, 0))                         # a 1-point match: no Crawford game, both sides 1-away
    assert not crawford_game(m, 1) and replay_mat(m, 1).post_crawford      # as the game's post_crawford
    assert not crawford_game(mat(0, (0, 0)), 1)


def test_match_rules_are_the_files():
    from engine.registry import load_game
    text = " 30 point match\n\n Game 1\n A : 0                      B : 0\n" \
           "  1) 31: 8/5 6/5      64: 24/18 18/14\n"
    with pytest.raises(TdplayError) as e:
        replay_mat(parse_mat(text), 1)
    assert str(e.value) == ("game 1, line 3: a 30 point match: this project plays matches of 1 to 25 points "
                            "(backgammon:match=1..25)")
    mat = parse_mat(_fixture("match3_seed11.mat"))
    with pytest.raises(TdplayError) as e:
        replay_mat(mat, 1, load_game("backgammon", cube="money"))
    assert str(e.value) == ("game 1, line 5: the file is a 3 point match, played on backgammon:match=3, "
                            "not on backgammon:cube=money")
    with pytest.raises(TdplayError) as e:
        replay_mat(parse_mat(MONEY), 1, load_game("backgammon", match=3))
    assert str(e.value) == ("game 1, line 6: the file is a money session, played on backgammon:cube=money, "
                            "not on backgammon:match=3")


# ------------------------------------------------------------------------------------------------
# this project's .mat files read by the real GNU Backgammon (import mat, export match mat)
# ------------------------------------------------------------------------------------------------
from backgammon_helpers import GNUBG  # noqa: E402


def _cells(g):
    """A game's actions as (column, kind, dice, play's steps sorted | cube value) for comparison."""
    return [(a.player, a.kind, a.dice, tuple(sorted(a.text.split(":", 1)[1].split())) if a.kind == "move"
             else a.value) for a in g.actions]


@pytest.mark.slow
@pytest.mark.skipif(GNUBG is None, reason="GNU Backgammon (gnubg) is not installed")
@pytest.mark.parametrize("game, agents, games, seed", [
    ("backgammon:match=5", ["pubeval", "random"], 2, 5),
    ("backgammon:match=3", ["random", "pubeval"], 4, 5),
    ("backgammon:match=3", ["random", "random"], 4, 9),       # left drops; the cube at most 4
    ("backgammon:cube=money", ["random", "random"], 10, 5),   # long left rolls before a double
])
def test_gnubg_reads_our_files(tmp_path, game, agents, games, seed):
    """Our arena's .mat files, imported by gnubg and exported again, are the same games: the moves,
    the cube actions, the scores and the winners, and gnubg says nothing about them (it once misread
    a long left roll followed by 'Doubles => N' one space after it, and a left 'Drops' row with the
    'Wins' line below it, losing the next game). The matches keep the cube small (random redoubling
    to 256 in a 5-point match crashes gnubg 1.07's import): pubeval never doubles, and the seed of
    the random pair's match gives cubes of at most 4."""
    out = tmp_path / "arena"
    subprocess.run([TDPLAY, "arena", game, "--agents", *agents, "--games", str(games), "--seed", str(seed),
                    "--out", str(out)], check=True, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    files = sorted(out.glob("*.mat"))
    assert files
    compared = 0
    for f in files:
        back = tmp_path / ("back_" + f.name)
        r = subprocess.run([GNUBG, "-t", "-q"], input=f"import mat {f}\nexport match mat {back}\n",
                           capture_output=True, text=True, timeout=120)
        assert r.returncode == 0, r.stderr[-2000:]
        said = [l for l in (r.stdout + r.stderr).splitlines()
                if re.search(r"unrecognised|warning|invalid|illegal|found but|error", l, re.I)]
        assert not said, f"{f.name}: {said}"
        ours, theirs = parse_mat(f.read_text()), parse_mat(back.read_text())
        assert ours.match_length == theirs.match_length and len(ours.games) == len(theirs.games)
        for a, b in zip(ours.games, theirs.games):
            assert (a.players, a.scores, a.winner, a.points) == (b.players, b.scores, b.winner, b.points)
            assert _cells(a) == _cells(b), (f.name, a.number)
            ra, rb = replay_mat(ours, a.number), replay_mat(theirs, b.number)
            assert ra.texts == rb.texts and ra.outcome == rb.outcome
            compared += 1
    assert compared >= len(files)
