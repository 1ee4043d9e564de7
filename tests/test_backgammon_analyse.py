"""``tdplay analyse backgammon`` (games/backgammon/analyse.py): a game played by the analyst itself has
no error; pubeval's mistakes are real and each listed loss is the analyst's difference between the
best play and the played one, recomputed here; cube errors on a hand-made money game are Janowski's
ND / DT / DP differences recomputed from the net's chances; a .mat export gives the record's plays
and, where its colours are the record's, the same errors; bad input is one line and exit code 2."""
from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np
import pytest

from games.backgammon.analyse import Analyst, analyse_file, rating, stats_of

TDPLAY = os.path.join(os.path.dirname(sys.executable), "tdplay")
MODEL = "models/backgammon/model.pt"
ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
TD1 = f"td:model={MODEL},ply=1"


def _arena(out, game, agents, games, seed):
    if not os.path.exists(os.path.join(ROOT, MODEL)):
        pytest.skip(f"{MODEL} is not there")
    subprocess.run([TDPLAY, "arena", game, "--agents", *agents, "--games", str(games), "--seed", str(seed),
                    "--out", str(out), "--bootstrap", "0"], check=True, cwd=ROOT,
                   stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    return str(out)


@pytest.fixture(scope="module")
def analyst():
    if not os.path.exists(os.path.join(ROOT, MODEL)):
        pytest.skip(f"{MODEL} is not there")
    return Analyst(os.path.join(ROOT, MODEL), 1)


@pytest.fixture(scope="module")
def self_run(tmp_path_factory):
    """Two copies of the analyst (td, 1-ply) in the cubeless game."""
    return _arena(tmp_path_factory.mktemp("self"), "backgammon", [TD1, TD1], 2, 5)


@pytest.fixture(scope="module")
def cube_run(tmp_path_factory):
    return _arena(tmp_path_factory.mktemp("cube"), "backgammon:cube=money", [TD1, "pubeval"], 6, 3)


def _analyse(argv, capsys):
    from scripts.cli import game_commands
    rc = game_commands("backgammon")["analyse"](list(argv))
    out, err = capsys.readouterr()
    return rc, out, err


def test_the_analysts_own_games_have_no_error(self_run, analyst, capsys):
    games, what = analyse_file(os.path.join(self_run, "results.jsonl"), analyst)
    assert len(games) == 2 and not what["cubeful"]
    for ga in games:
        checker = [d for d in ga.decisions if d.kind == "checker"]
        assert checker and not [d for d in ga.decisions if d.kind == "cube"]      # cubeless: no cube decisions
        assert all(d.loss == 0.0 and d.played == d.best for d in checker)
        for p in (0, 1):
            st = stats_of(ga.decisions, p)
            assert st.checker > 10 and st.mpp == 0.0 and rating(st.mpp) == "Supernatural"
        assert len(ga.equity) == len(checker)
    rc, out, err = _analyse([os.path.join(self_run, "results.jsonl"), "--ply", "1",
                             "--model", os.path.join(ROOT, MODEL)], capsys)
    assert rc == 0 and not err
    assert "none: every decision was the analyst's own" in out
    rows = [ln for ln in out.splitlines() if ln.startswith("| td:model=")]
    assert len(rows) == 2 * 2 + 2 and all("| 0.0 | 0.0 | Supernatural |" in r for r in rows)
    # the cubeless arena's .mat export has no double: read as cubeless, no cube decision invented
    mgames, mwhat = analyse_file(os.path.join(self_run, "pair0.mat"), analyst)
    assert not mwhat["cubeful"] and not [d for ga in mgames for d in ga.decisions if d.kind == "cube"]


def test_the_analysts_own_cubeful_game_at_two_ply_has_no_error(tmp_path):
    td2 = f"td:model={MODEL},ply=2"
    run = _arena(tmp_path / "two", "backgammon:cube=money", [td2, td2], 1, 7)
    games, what = analyse_file(os.path.join(run, "results.jsonl"), Analyst(os.path.join(ROOT, MODEL), 2))
    ds = games[0].decisions
    assert what["cubeful"] and [d for d in ds if d.kind == "cube"]
    assert all(d.loss == 0.0 for d in ds)                # checker plays and cube decisions alike
    assert stats_of(ds, 0).mpp == 0.0 and stats_of(ds, 1).mpp == 0.0


def test_pubeval_errs_and_each_listed_loss_is_recomputed(cube_run, analyst, capsys, tmp_path):
    from engine.registry import load_agent, load_game
    games, what = analyse_file(os.path.join(cube_run, "results.jsonl"), analyst)
    assert what["cubeful"]
    everything = [d for ga in games for d in ga.decisions]
    pub = [ga.names.index("pubeval") for ga in games]
    tot = [stats_of(ga.decisions, p) for ga, p in zip(games, pub)]
    assert sum(s.total for s in tot) > 0 and all(s.mpp is not None for s in tot)
    assert sum(s.checker_loss for s in tot) / sum(s.checker for s in tot) > 0.001   # > 1 mpp on checker plays
    # the td side played the analyst's own plays
    assert all(d.loss == 0.0 for ga, p in zip(games, pub) for d in ga.decisions if d.player != p)
    # the report's worst mistakes: the K largest losses, each recomputed with a fresh search
    k = 8
    out_dir = tmp_path / "report"
    rc, out, err = _analyse([cube_run, "--ply", "1", "--model", os.path.join(ROOT, MODEL), "--top", str(k),
                             "--out", str(out_dir)], capsys)
    assert rc == 0 and not err
    table = out.partition("worst mistake(s)")[2].splitlines()
    rows = [ln.split(" | ") for ln in table if ln.startswith("| ") and ln[2].isdigit()]
    assert len(rows) == k
    worst = sorted((d for d in everything if d.loss > 0), key=lambda d: (-d.loss, d.game, d.number))[:k]
    assert [(int(r[0][2:]), int(r[1])) for r in rows] == [(d.game, d.number) for d in worst]
    assert [float(r[-1].rstrip(" |")) for r in rows] == [round(d.loss, 3) for d in worst]
    g = load_game("backgammon", cube="money")
    search = load_agent(load_game("backgammon"), f"td:model={os.path.join(ROOT, MODEL)},ply=1").search
    checked = 0
    for d, r in zip(worst, rows):
        assert r[3] == f"`{d.position}`"
        if d.kind != "checker":
            continue
        s = g.from_text(d.position).pos
        assert f"{s.dice[0]}{s.dice[1]}" == d.dice == r[4]
        best, played = g.base.parse_move(s, d.best), g.base.parse_move(s, d.played)
        vb, vp = search.evaluate_moves(s, [best, played], 1)
        assert vb >= vp and abs((vb - vp) - d.loss) < 1e-9
        assert abs(vb - d.best_eq) < 1e-9 and abs(vp - d.played_eq) < 1e-9
        checked += 1
    assert checked >= 3
    assert (out_dir / "analysis.md").read_text() == out.rpartition("wrote ")[0]
    assert (out_dir / "equity.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


HAND = """\
 0 point match

 Game 1
 Alice : 0                      Bob : 0
  1) 31: 8/5 6/5                64: 24/18 18/14
  2) Doubles => 2               Takes
  3) 52: 13/8 13/11*            Doubles => 4
  4) Drops                      Wins 2 points
"""


def test_cube_errors_of_a_hand_made_money_game(tmp_path, analyst):
    from games.backgammon.cube import CENTRED, OWNED, cube_decision, cube_efficiency, on_roll_heads
    from games.backgammon.game import rows_of
    from games.backgammon.matimport import parse_mat, replay_mat
    from games.backgammon.search import one_ply_heads
    path = tmp_path / "hand.mat"
    path.write_text(HAND)
    (ga,), what = analyse_file(str(path), analyst)
    assert what["cubeful"] and ga.names == ("Alice", "Bob")
    cube = [d for d in ga.decisions if d.kind == "cube"]
    assert [(d.player, d.played) for d in cube] == [(1, "roll"), (0, "double"), (1, "take"),
                                                     (1, "double"), (0, "pass")]
    rp = replay_mat(parse_mat(HAND), 1)
    states = {k: s for k, s in enumerate(rp.decisions, 1)}
    W = (analyst.search.W1, analyst.search.b1, analyst.search.W2, analyst.search.b2)

    def janowski(s, owner):       # the decision recomputed from the net's chances, not the agent's
        rows = rows_of(s.pos.board)
        heads0 = one_ply_heads(W, np.array(rows, np.int8).reshape(1, 2, 25), np.array([1 - s.pos.turn]))[0]
        return cube_decision(on_roll_heads(heads0, s.pos.turn), x=cube_efficiency(rows, s.pos.turn),
                             owner=owner, cube=s.cube)

    dbl, take = cube[1], cube[2]
    d = janowski(states[dbl.number], CENTRED)
    assert not d.double                                   # the analyst would not double the opening here
    assert abs(dbl.loss - (d.nd - min(d.dt, d.dp))) < 1e-12 and dbl.loss > 0
    assert abs(take.loss - (max(-d.dt, -d.dp) - -d.dt)) < 1e-12
    redouble, drop = cube[3], cube[4]
    d2 = janowski(states[redouble.number], OWNED)
    assert states[redouble.number].cube == 2 and redouble.cube == 2
    assert abs(redouble.loss - max(0.0, d2.equity - min(d2.dt, d2.dp))) < 1e-12
    assert abs(drop.loss - (max(-d2.dt, -d2.dp) - -d2.dp)) < 1e-12 and drop.loss > 0   # a cheap double: a take
    st = stats_of(ga.decisions, 0)
    mine = [x for x in ga.decisions if x.player == 0 and (x.kind == "cube" or not x.forced)]
    assert st.cube == 2 and abs(st.unnormalised - sum(x.loss * x.cube for x in mine)) < 1e-12
    assert abs(st.mpp - 1000 * sum(x.loss for x in mine) / len(mine)) < 1e-9


def test_the_mat_export_gives_the_records_errors(cube_run, analyst):
    recs = [json.loads(ln) for ln in open(os.path.join(cube_run, "results.jsonl"))][1:]
    jg, _ = analyse_file(os.path.join(cube_run, "results.jsonl"), analyst)
    mg, _ = analyse_file(os.path.join(cube_run, "pair0.mat"), analyst)
    assert len(jg) == len(mg) == 6
    left = recs[0]["seats"][0]
    same = 0
    for a, b, rec in zip(jg, mg, recs):
        ca = [d for d in a.decisions if d.kind == "checker"]
        cb = [d for d in b.decisions if d.kind == "checker"]
        assert [(d.dice, d.played, d.forced) for d in ca] == [(d.dice, d.played, d.forced) for d in cb]
        if rec["seats"][0] == left:   # the .mat's colours are the record's: the very same analysis
            assert [(d.best, d.loss) for d in ca] == [(d.best, d.loss) for d in cb]
            same += 1
        # (a game with the seats swapped is replayed from the .mat with the colours swapped; the net
        # is not colour-symmetric, so its values differ a little there)
    assert same == 3


@pytest.mark.parametrize("argv, message", [
    (["{tmp}/none.jsonl"], "none.jsonl: no such file"),
    (["{tmp}/bad.mat"], "is not the ' N point match' header"),
    (["{tmp}/checkers.jsonl"], "a results file of 'checkers', not backgammon"),
    (["{cube}", "--game", "7"], "--game 7: the file has 6 game(s)"),
    (["{cube}", "--ply", "4"], "--ply 4: the analysis ply is 1, 2 or 3"),
    (["{cube}", "--ply", "two"], "argument --ply: invalid int value"),
    (["{cube}", "--model", "{tmp}/no.pt"], "no.pt: no such file"),
])
def test_bad_input_is_one_line(argv, message, tmp_path, cube_run, capsys):
    (tmp_path / "bad.mat").write_text("hello\nworld\n")
    (tmp_path / "checkers.jsonl").write_text(json.dumps({"type": "header", "game": "checkers", "game_params": {}})
                                             + "\n" + json.dumps({"type": "game", "id": 0}) + "\n")
    words = [w.format(tmp=tmp_path, cube=cube_run) for w in argv]
    rc, out, err = _analyse(words + ["--ply", "1"] if "--ply" not in words else words, capsys)
    assert rc == 2 and not out
    assert len(err.strip().splitlines()) == 1 and err.startswith("error: ") and message in err, err


def test_the_command_line_refuses_in_one_line(tmp_path):
    r = subprocess.run([TDPLAY, "analyse", "backgammon", str(tmp_path / "missing.mat")], cwd=ROOT,
                       capture_output=True, text=True)
    assert r.returncode == 2 and not r.stdout and "Traceback" not in r.stderr
    assert r.stderr.strip() == f"error: {tmp_path / 'missing.mat'}: no such file"


@pytest.fixture(scope="module")
def match_run(tmp_path_factory):
    """Five-point matches: the analyst (score-aware) against the same net playing money checker plays."""
    return _arena(tmp_path_factory.mktemp("match"), "backgammon:match=5",
                  [TD1, TD1 + ",score_aware=false"], 4, 5)


def test_match_analysis_prices_plays_by_the_score(match_run, analyst, capsys):
    from engine.registry import load_game
    from engine.search import Limits
    from games.backgammon.match import equity_weights, match_score_after, mwc_to_emg
    from games.backgammon.search import BackgammonSearch
    games, what = analyse_file(os.path.join(match_run, "results.jsonl"), analyst)
    assert what["match"] == 5 and what["cubeful"] and len(games) == 4
    money_seat = [ga.names.index(TD1 + ",score_aware=false") for ga in games]
    # the score-aware side is the analyst itself: no error at all; the money player errs
    assert all(d.loss == 0.0 for ga, p in zip(games, money_seat) for d in ga.decisions if d.player != p)
    money = [d for ga, p in zip(games, money_seat) for d in ga.decisions if d.player == p]
    assert sum(d.loss for d in money if d.kind == "checker") > 0.02
    # each checker loss recomputed: a search valued by the weights of the position's score and cube
    g = load_game("backgammon", match=5)
    W = (analyst.search.W1, analyst.search.b1, analyst.search.W2, analyst.search.b2)
    checked = 0
    for d in sorted((d for d in money if d.kind == "checker" and d.loss > 0), key=lambda d: -d.loss)[:4]:
        s = g.from_text(d.position)
        search = BackgammonSearch(W, Limits(depth=1))
        search.set_equity_weights(equity_weights(5 - s.score[0], 5 - s.score[1], s.cube, s.crawford))
        best, played = g.base.parse_move(s.pos, d.best), g.base.parse_move(s.pos, d.played)
        vb, vp = search.evaluate_moves(s.pos, [best, played], 1)
        assert abs((vb - vp) - d.loss) < 1e-9
        # the MWC per normalised unit is half the swing between winning and losing a single game
        me = s.pos.turn
        a, b = 5 - s.score[me], 5 - s.score[1 - me]
        swing = match_score_after(a, b, s.cube, s.crawford).mwc() - match_score_after(a, b, -s.cube, s.crawford).mwc()
        assert abs(d.mwc_per_unit - swing / 2) < 1e-12
        assert abs(mwc_to_emg(0.5 * swing + match_score_after(a, b, -s.cube, s.crawford).mwc(), a, b, s.cube,
                              s.crawford)) < 1e-12
        checked += 1
    assert checked >= 2
    st = stats_of([d for ga in games for d in ga.decisions], None)
    assert abs(st.unnormalised - sum(d.loss * d.mwc_per_unit for ga in games for d in ga.decisions
                                     if d.kind == "cube" or not d.forced)) < 1e-12
    rc, out, err = _analyse([match_run, "--ply", "1", "--model", os.path.join(ROOT, MODEL)], capsys)
    assert rc == 0 and not err
    assert "normalised** units (EMG" in out and "total error (MWC lost)" in out and "%) |" in out


def test_match_cube_decisions_are_the_match_equity_tables(match_run, analyst):
    from engine.registry import load_agent, load_game
    from games.backgammon.cubeful import DECIDE, OFFERED
    from games.backgammon.match import mwc_to_emg
    games, _ = analyse_file(os.path.join(match_run, "results.jsonl"), analyst)
    g = load_game("backgammon", match=5)
    agent = load_agent(g, f"td:model={os.path.join(ROOT, MODEL)},ply=1")
    seen = {DECIDE: 0, OFFERED: 0}
    for d in (d for ga in games for d in ga.decisions if d.kind == "cube"):
        s = g.from_text(d.position)
        m = agent.decision(s)
        roller = s.pos.turn
        norm = lambda v: mwc_to_emg(v, 5 - s.score[roller], 5 - s.score[1 - roller], s.cube, s.crawford)  # noqa
        if s.phase == DECIDE:
            best = max(norm(m.nd), norm(min(m.dt, m.dp))) if m.can_double else norm(m.nd)
            mine = norm(min(m.dt, m.dp)) if d.played == "double" else norm(m.nd)
        else:
            best, mine = max(-norm(m.dt), -norm(m.dp)), -norm(m.dt) if d.played == "take" else -norm(m.dp)
        assert abs(d.best_eq - best) < 1e-9 and abs(d.played_eq - mine) < 1e-9
        seen[s.phase] += 1
    assert seen[DECIDE] > 20


def test_a_match_mat_file_gives_the_records_analysis(match_run, analyst):
    recs = [json.loads(ln) for ln in open(os.path.join(match_run, "results.jsonl"))][1:]
    jg, _ = analyse_file(os.path.join(match_run, "results.jsonl"), analyst)
    compared = 0
    for n, rec in enumerate(recs):
        mg, what = analyse_file(os.path.join(match_run, f"game{rec['id']}.mat"), analyst)
        assert what["match"] == 5 and what["kind"] == ".mat 5-point match"
        assert all(ga.label.startswith("score ") for ga in mg) and mg[0].label.startswith("score 0-0")
        ours = [(d.dice, d.played, d.forced, round(d.loss, 12)) for d in jg[n].decisions if d.kind == "checker"]
        theirs = [(d.dice, d.played, d.forced, round(d.loss, 12)) for ga in mg for d in ga.decisions
                  if d.kind == "checker"]
        assert ours == theirs          # the per-match file: seat 0 in the left column, every game in order
        assert [d.played for d in jg[n].decisions if d.kind == "cube"] == \
            [d.played for ga in mg for d in ga.decisions if d.kind == "cube"]
        compared += len(ours)
    assert compared > 200
