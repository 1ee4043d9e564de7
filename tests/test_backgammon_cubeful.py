"""Money backgammon with the doubling cube (``backgammon:cube=money``): the cube's rules (who may
double, take doubles and hands over the cube, a pass ends the game for the cube's value, the opening
has no cube decision, the Jacoby rule), ``POSITIONID:MATCHID`` text on every state of random games,
the cubeful agents' decisions equal to Janowski's formulas on the agent's own chances, and the arena's
records replayed and exported to .mat with the cube's actions."""
from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np
import pytest

from engine.game import CHANCE, TERMINAL, IllegalMoveError, InvalidPositionError, TdplayError
from engine.registry import load_agent, load_game
from eval.arena import play_game
from games.backgammon.cube import CENTRED as C, OWNED, cube_decision, cube_efficiency, on_roll_heads
from games.backgammon.cubeful import (CENTRED, DECIDE, DOUBLE, OFFERED, PASS, PLAY, ROLL, TAKE, CubefulBackgammon,
                                      CubeState)
from games.backgammon.game import Backgammon, State, rows_of

MODEL = "models/backgammon/model.pt"


@pytest.fixture(scope="module")
def g() -> CubefulBackgammon:
    return load_game("backgammon", cube="money")


def _first_decision(g, seed=0):
    """The first cube decision of a game: the opening roll played, the other side to decide."""
    s = g.apply_chance(g.new_initial_state(), (3, 1))
    assert g.current_player(s) == 0 and s.phase == PLAY        # the opening roll is played at once
    s = g.afterstate(s, g.legal_moves(s)[0])
    return s


def test_the_game_spec_picks_the_variant_and_refuses_bad_parameters():
    assert type(load_game("backgammon")) is Backgammon
    assert load_game("backgammon", cube="money").jacoby is True
    assert load_game("backgammon", cube="money", jacoby=False).jacoby is False
    with pytest.raises(TdplayError, match="cube="):
        load_game("backgammon", cube="match")
    with pytest.raises(TdplayError, match="cube=money"):
        load_game("backgammon", jacoby=False)


def test_double_take_pass_and_who_may_double(g):
    s = _first_decision(g)
    assert s.phase == DECIDE and g.current_player(s) == 1 and g.legal_moves(s) == [ROLL, DOUBLE]
    rolled = g.afterstate(s, ROLL)
    assert g.current_player(rolled) == CHANCE and rolled.cube == 1
    offered = g.afterstate(s, DOUBLE)
    assert g.current_player(offered) == 0 and g.legal_moves(offered) == [TAKE, PASS]
    taken = g.afterstate(offered, TAKE)
    assert (taken.cube, taken.owner, g.current_player(taken)) == (2, 0, CHANCE)
    dropped = g.afterstate(offered, PASS)
    assert g.current_player(dropped) == TERMINAL
    o = g.outcome(dropped)
    assert o.winner == 1 and o.returns == (-1.0, 1.0) and o.reason == "dropped"
    # player 1 rolls and plays; player 0 owns the cube and may redouble, player 1 may not
    s = g.apply_chance(taken, (6, 5))
    s = g.afterstate(s, g.legal_moves(s)[0])
    assert s.phase == DECIDE and g.current_player(s) == 0
    s = g.afterstate(g.afterstate(s, DOUBLE), TAKE)
    assert (s.cube, s.owner) == (4, 1)
    dropped = g.afterstate(g.afterstate(g.afterstate(g.apply_chance(s, (2, 1)),
                                                     g.legal_moves(g.apply_chance(s, (2, 1)))[0]), DOUBLE), PASS)
    assert g.outcome(dropped).returns == (-4.0, 4.0)     # player 1 redoubled to 8; player 0 passed 4
    s = g.apply_chance(taken, (6, 5))
    s = g.afterstate(s, g.legal_moves(s)[0])
    t = g.apply_chance(g.afterstate(s, ROLL), (4, 2))
    t = g.afterstate(t, g.legal_moves(t)[0])
    assert g.current_player(t) == CHANCE and t.phase == PLAY   # player 1 does not own the cube
    with pytest.raises(IllegalMoveError, match="not a decision"):
        g.afterstate(offered, DOUBLE)
    with pytest.raises(IllegalMoveError, match="not a checker play"):
        g.afterstate(g.apply_chance(rolled, (2, 1)), DOUBLE)


def test_results_are_the_cube_times_the_points_with_the_jacoby_rule(g):
    # player 0 bears off its last checker while player 1 has borne off none: a gammon
    rows = np.zeros((2, 25), np.int8)
    rows[0, 0] = 1
    rows[1, 10] = 15
    pos = Backgammon().state_from_rows(rows, 0, (2, 1))
    nj = load_game("backgammon", cube="money", jacoby=False)
    for game, cube, owner, pts in ((g, 1, CENTRED, 1.0), (nj, 1, CENTRED, 2.0), (g, 2, 1, 4.0), (nj, 4, 1, 8.0)):
        s = CubeState(pos, cube, owner, PLAY)
        end = game.afterstate(s, game.legal_moves(s)[0])
        o = game.outcome(end)
        assert o.reason == "gammon" and o.returns == (pts, -pts), (cube, owner, game.jacoby)


def _random_states(g, n_games, seed):
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n_games):
        s = g.new_initial_state()
        while g.current_player(s) != TERMINAL:
            out.append(s)
            if g.current_player(s) == CHANCE:
                s = g.sample_chance(s, rng)
                continue
            moves = g.legal_moves(s)
            # double now and then, take most doubles: long games with big cubes and drops
            if s.phase == DECIDE:
                m = DOUBLE if rng.random() < 0.15 else ROLL
            elif s.phase == OFFERED:
                m = TAKE if rng.random() < 0.8 else PASS
            else:
                m = moves[int(rng.integers(len(moves)))]
            assert g.parse_move(s, g.format_move(s, m)) == m
            s = g.afterstate(s, m)
        out.append(s)
    return out


def test_position_and_match_id_round_trip_on_every_state_of_random_games(g):
    states = _random_states(g, 40, 1)
    phases = {(s.phase, s.dropped >= 0, s.pos.dice is None) for s in states}
    assert {(DECIDE, False, True), (OFFERED, False, True), (OFFERED, True, True), (PLAY, False, False),
            (PLAY, False, True)} <= phases
    assert max(s.cube for s in states) >= 8
    for s in states:
        text = g.to_text(s)
        assert g.from_text(text) == s, text
    # the match ID carries the cube: gnubg's own start-of-game pattern, player 0 to decide
    s = CubeState(Backgammon().state_from_rows(rows_of(Backgammon().new_initial_state().board), 0), 1, CENTRED, DECIDE)
    assert g.to_text(s) == "4HPwATDgc/ABMA:MAEAAAAAAAAA"
    # a cubeless position text is read with the cube centred at 1
    assert g.from_text("4HPwATDgc/ABMA:31") == CubeState(Backgammon().from_text("4HPwATDgc/ABMA:31"))
    assert g.from_text("4HPwATDgc/ABMA").phase == DECIDE


@pytest.mark.parametrize("bad, why", [
    ("4HPwATDgc/ABMA:QYkqASAAIAAA", "match"),            # the manual's 9-point match position
    ("4HPwATDgc/ABMA:MAEAAAAAAAAA:rolled", "expected POSITIONID:MATCHID"),
    ("4HPwATDgc/ABMA:MAEAAAAAAAAA:roll:x", "expected POSITIONID:MATCHID"),
    ("4HPwATDgc/ABMA:MAE!AAAAAAAA", "base64"),
])
def test_bad_position_texts_are_refused_in_one_line(g, bad, why):
    with pytest.raises(InvalidPositionError, match=why):
        g.from_text(bad)


def test_cube_words_parse_and_others_are_refused(g):
    s = _first_decision(g)
    assert g.parse_move(s, "Double") == DOUBLE and g.parse_move(s, "no double") == ROLL
    offered = g.afterstate(s, DOUBLE)
    assert g.parse_move(offered, "drop") == PASS and g.parse_move(offered, "take") == TAKE
    with pytest.raises(IllegalMoveError, match="legal: take, pass"):
        g.parse_move(offered, "13/7")
    assert "doubles to 2" in g.render(offered) and "cube 1, centred" in g.render(offered)


@pytest.fixture(scope="module")
def td_agents(g):
    return {ply: load_agent(g, f"td:model={MODEL},ply={ply}") for ply in (1, 2)}


@pytest.fixture(scope="module")
def net_heads():
    """The slow reference: the generic encoder and the net's forward pass, player-0 heads of a state."""
    from engine.value import load_numba_model
    net, info = load_numba_model(MODEL, game="backgammon")
    enc = Backgammon().encoder(info["encoder"])
    return lambda state: net.evaluate(enc.encode([state]))[0].astype(np.float64)


def _equity0(h) -> float:
    return 2 * h[0] - 1 + (h[1] - h[3]) + (h[2] - h[4])


def test_td_cube_decisions_are_janowski_on_the_nets_chances(g, td_agents, net_heads):
    """At ply 1 the chances are the net's value of the position before the roll; at ply 2 the average
    over the 21 rolls of the heads of the roller's best reply, here by the generic rules and encoder."""
    base = Backgammon()
    states = [s for s in _random_states(g, 6, 3) if s.phase in (DECIDE, OFFERED)][:20]
    assert len(states) >= 10
    seen = set()
    for s in states:
        roller = s.pos.turn
        rows = rows_of(s.pos.board)
        x = cube_efficiency(rows, roller)
        owner = C if s.owner == CENTRED else OWNED
        before = State(s.pos.board, roller, None)
        want1 = cube_decision(on_roll_heads(net_heads(before), roller), x=x, owner=owner, cube=s.cube)
        d1 = td_agents[1].decision(s)
        assert d1.action == want1.action and d1.nd == pytest.approx(want1.nd, abs=1e-5)
        acc = np.zeros(5)
        for (a, b), p in base.chance_outcomes(before):
            pos = State(s.pos.board, roller, (a, b))
            hs = []
            for m in base.legal_moves(pos):
                after = base.afterstate(pos, m)
                o = base.outcome(after)
                hs.append(net_heads(after) if o is None else
                          np.array([o.winner == 0, (o.winner == 0) * (abs(o.returns[0]) >= 2),
                                    (o.winner == 0) * (abs(o.returns[0]) >= 3), (o.winner == 1) * (abs(o.returns[0]) >= 2),
                                    (o.winner == 1) * (abs(o.returns[0]) >= 3)], float))
            eq = [_equity0(h) for h in hs]
            acc += p * hs[int(np.argmax(eq) if roller == 0 else np.argmin(eq))]
        want2 = cube_decision(on_roll_heads(acc, roller), x=x, owner=owner, cube=s.cube)
        d2 = td_agents[2].decision(s)
        assert d2.p == pytest.approx(want2.p, abs=1e-5) and d2.nd == pytest.approx(want2.nd, abs=1e-4)
        assert d2.action == want2.action
        seen.add(d2.action)
        a1 = td_agents[1].act(s)
        assert a1 == ((DOUBLE if d1.double else ROLL) if s.phase == DECIDE else (TAKE if d1.take else PASS))
    assert len(seen) >= 2


def test_one_ply_heads_equal_the_generic_encoder_and_net(td_agents, net_heads):
    """``static_heads`` (numba, the cube's 1-ply chances) against the encoder and the net's forward pass."""
    from games.backgammon.search import one_ply_heads
    sr = td_agents[1].inner.search
    base = Backgammon()
    rng = np.random.default_rng(5)
    afters = []
    while len(afters) < 60:
        s = base.new_initial_state()
        while base.current_player(s) != TERMINAL:
            if base.current_player(s) == CHANCE:
                s = base.sample_chance(s, rng)
                continue
            moves = base.legal_moves(s)
            s = base.afterstate(s, moves[int(rng.integers(len(moves)))])
            if base.current_player(s) != TERMINAL:
                afters.append(s)
    afters = afters[:: max(1, len(afters) // 60)][:60]
    boards = np.stack([rows_of(a.board) for a in afters]).astype(np.int8)
    movers = np.array([1 - a.turn for a in afters], np.int64)
    got = one_ply_heads((sr.W1, sr.b1, sr.W2, sr.b2), boards, movers)
    want = np.stack([net_heads(a) for a in afters])
    np.testing.assert_allclose(got, want, atol=2e-5)


def test_cubeless_agents_and_agent_parameters(g):
    pub = load_agent(g, "pubeval")
    s = _first_decision(g)
    assert pub.act(s) == ROLL and pub.act(g.afterstate(s, DOUBLE)) == TAKE
    with pytest.raises(TdplayError, match="cube=none"):
        load_agent(g, "pubeval:cube=janowski")
    with pytest.raises(TdplayError, match="janowski or none"):
        load_agent(g, f"td:model={MODEL},cube=always")
    with pytest.raises(TdplayError, match=r"x=1.5 must be in \[0, 1\]"):
        load_agent(g, f"td:model={MODEL},x=1.5")
    a = load_agent(g, f"td:model={MODEL},ply=1,cube=none")
    assert a.act(s) == ROLL
    dead = load_agent(g, f"td:model={MODEL},ply=1,x=0")
    assert dead.decision(s).x == 0.0


def test_arena_records_replay_and_export_the_cube(tmp_path):
    """``tdplay arena backgammon:cube=money``: the games are recorded with their cube actions, replay
    on the rules to the recorded results (``tdplay replay``), and the .mat file has them in Jellyfish
    form."""
    out = tmp_path / "arena"
    tdplay = os.path.join(os.path.dirname(sys.executable), "tdplay")
    r = subprocess.run([tdplay, "arena", "backgammon:cube=money", "--agents", f"td:model={MODEL},ply=1", "pubeval",
                        "--games", "8", "--seed", "3", "--out", str(out)], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    recs = [json.loads(x) for x in (out / "results.jsonl").read_text().splitlines()[1:]]
    assert len(recs) == 8 and any("double" in rec["moves"] for rec in recs)
    assert any(abs(rec["returns"][0]) >= 2 for rec in recs)
    mat = (out / "pair0.mat").read_text()
    assert "Doubles => 2" in mat and ("Takes" in mat or "Drops" in mat)
    g = load_game("backgammon", cube="money")
    from engine.records import replay_verified
    for rec in recs:
        rp = replay_verified(g, rec)
        assert g.outcome(rp.final).returns == tuple(rec["returns"])


def test_terminal_play_with_the_cube_hint_and_coach():
    """``tdplay play backgammon:cube=money --coach``: the human doubles or rolls, the hint at a cube
    decision gives the engine's decision with ND/DT/DP, the coach prices a wrong double, and the
    engine's take is announced with the new cube."""
    tdplay = os.path.join(os.path.dirname(sys.executable), "tdplay")
    r = subprocess.run([tdplay, "play", "backgammon:cube=money", "--seed", "2", "--coach"],
                       input="hint\nroll\n1\ndouble\nquit\n", capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    out = r.stdout
    assert "double or roll (or hint, help, quit)>" in out
    assert "cube (money, centred, x=0.68): no double, ND " in out and "DT " in out and "DP +1.000" in out
    assert "coach: roll is right (no double)" in out
    assert "coach: you chose double; right was roll (no double): lost " in out and "equity per unit of the cube" in out
    assert "takes: the cube is at 2" in out and "cube 2, owned by td(ply=2)+cube" in out
    assert "Traceback" not in r.stderr


# --- match play ------------------------------------------------------------------------------------
def _play_to_game_end(g, s, rng, double_p=0.0):
    """Random play from ``s`` until a new game starts or the match ends; returns the states passed."""
    seen = []
    start_score = s.score
    while g.current_player(s) != TERMINAL:
        seen.append(s)
        if g.current_player(s) == CHANCE:
            s = g.sample_chance(s, rng)
        elif s.phase == DECIDE:
            s = g.afterstate(s, DOUBLE if rng.random() < double_p else ROLL)
        elif s.phase == OFFERED:
            s = g.afterstate(s, TAKE)
        else:
            moves = g.legal_moves(s)
            s = g.afterstate(s, moves[int(rng.integers(len(moves)))])
        if s.score != start_score:
            break
    seen.append(s)
    return seen


def test_a_match_adds_each_games_points_times_the_cube_and_keeps_the_crawford_rule():
    g = load_game("backgammon", match=5)
    assert g.match_length == 5 and g.jacoby is False
    crawford_seen = post_seen = 0
    for seed in range(20):
        rng = np.random.default_rng(seed)
        s = g.new_initial_state()
        while g.current_player(s) != TERMINAL:
            states = _play_to_game_end(g, s, rng, double_p=0.05)
            game_states, s = states[:-1], states[-1]
            before = game_states[0]
            if before.crawford:
                crawford_seen += 1
                assert 4 in before.score and all(x.phase != DECIDE and x.cube == 1 for x in game_states)
            elif 4 in before.score:
                post_seen += 1
                assert g.post_crawford(before)
            if g.current_player(s) != TERMINAL:
                last = game_states[-1]
                # the points of the game just played: its result (no Jacoby in a match) times the cube
                gained = [s.score[p] - before.score[p] for p in (0, 1)]
                assert sorted(gained)[0] == 0 and max(gained) in (last.cube, 2 * last.cube, 3 * last.cube)
                assert s.pos.turn == -1 and s.cube == 1 and s.owner == CENTRED
                # the game after a side first reaches 1-away is the Crawford game, and only that one
                assert s.crawford == (4 in s.score and 4 not in before.score)
        o = g.outcome(s)
        assert o.reason == "match" and abs(o.returns[0]) == 1.0
    assert crawford_seen >= 2 and post_seen >= 1, (crawford_seen, post_seen)
    with pytest.raises(TdplayError, match="1 to 25 points"):
        load_game("backgammon", match=26)
    with pytest.raises(TdplayError, match="played with the cube"):
        load_game("backgammon", match=3, cube="cubeless")


def test_match_states_round_trip_their_text_with_score_and_crawford():
    g = load_game("backgammon", match=3)
    rng = np.random.default_rng(2)
    texts = set()
    for _ in range(6):
        s = g.new_initial_state()
        while True:
            states = _play_to_game_end(g, s, rng, double_p=0.2)
            for x in states:
                t = g.to_text(x)
                assert g.from_text(t) == x, t
                texts.add(t)
            s = states[-1]
            if g.current_player(s) == TERMINAL:
                break
    assert any(t.endswith(":open") and not t.startswith("4HPwATDgc/ABMA:open") for t in texts)
    money = load_game("backgammon", cube="money")
    with pytest.raises(InvalidPositionError, match="3-point match; this game is money play"):
        money.from_text(next(t for t in texts if not t.endswith(":open") and ":roll" not in t))


def test_match_cube_decisions_use_the_match_equity_table(net_heads):
    """A td agent in a match decides by ``match.match_cube_decision`` on its chances at the away
    scores (Kazaross-XG2), which differ from the money decision in the same position."""
    from games.backgammon.match import match_cube_decision
    g = load_game("backgammon", match=7)
    agent = load_agent(g, f"td:model={MODEL},ply=1")
    money = load_game("backgammon", cube="money")
    mstates = [s for s in _random_states(money, 4, 8) if s.phase == DECIDE][:15]
    differ = 0
    for ms in mstates:
        for score in ((0, 0), (4, 2), (5, 1)):
            s = CubeState(ms.pos, ms.cube, ms.owner, DECIDE, score=score)
            roller = s.pos.turn
            heads = on_roll_heads(net_heads(State(s.pos.board, roller, None)), roller)
            x = cube_efficiency(rows_of(s.pos.board), roller)
            want = match_cube_decision(heads, 7 - score[roller], 7 - score[1 - roller], cube=s.cube,
                                       owner=C if s.owner == CENTRED else OWNED, x=x)
            got = agent.decision(s)
            assert got.action == want.action and got.nd == pytest.approx(want.nd, abs=1e-5)
            differ += got.action != load_agent(money, f"td:model={MODEL},ply=1").decision(ms).action
    assert differ >= 1


def test_an_arena_match_is_one_record_replayed_and_one_mat_file(tmp_path):
    from games.backgammon.matimport import parse_mat
    from engine.records import replay_verified
    out = tmp_path / "m"
    tdplay = os.path.join(os.path.dirname(sys.executable), "tdplay")
    r = subprocess.run([tdplay, "arena", "backgammon:match=3", "--agents", f"td:model={MODEL},ply=1", "pubeval",
                        "--games", "2", "--seed", "3", "--out", str(out)], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    recs = [json.loads(x) for x in (out / "results.jsonl").read_text().splitlines()[1:]]
    g = load_game("backgammon", match=3)
    for rec in recs:
        assert rec["reason"] == "match" and abs(rec["returns"][0]) == 1
        rp = replay_verified(g, rec)
        mat = parse_mat((out / f"game{rec['id']}.mat").read_text())
        assert mat.match_length == 3 and len(mat.games) >= 2
        # each game's scores are the match's running score, and the last game's winner wins the match
        scores = [x.before.score for x in rp.steps if x.player < 0 and x.before.pos.turn < 0]
        assert [gm.scores for gm in mat.games] == scores
        assert mat.games[-1].winner == rec["winner"]
        final = mat.games[-1]
        assert final.scores[final.winner] + final.points >= 3


def test_three_ply_cube_chances_average_the_two_ply_plays_backups(g, net_heads):
    """``td:...,ply=3`` decides the cube on the 21-roll average, for each roll, of the 2-ply search's
    play valued by its 2-ply backup; here the backups come from the generic rules and encoder."""
    from engine.search import Limits
    from games.backgammon.search import BackgammonSearch
    base = Backgammon()
    agent = load_agent(g, f"td:model={MODEL},ply=3")
    sr = agent.inner.search
    deep = BackgammonSearch((sr.W1, sr.b1, sr.W2, sr.b2), Limits(depth=2))

    def backup(after: State) -> np.ndarray:        # the opponent's 21 rolls, its best 1-ply reply each
        acc = np.zeros(5)
        for dice, p in base.chance_outcomes(after):
            pos = State(after.board, after.turn, dice)
            hs = [net_heads(base.afterstate(pos, m)) if base.outcome(base.afterstate(pos, m)) is None else None
                  for m in base.legal_moves(pos)]
            assert all(h is not None for h in hs)
            eq = [_equity0(h) for h in hs]
            acc += p * hs[int(np.argmax(eq) if pos.turn == 0 else np.argmin(eq))]
        return acc

    states = [s for s in _random_states(g, 2, 11) if s.phase == DECIDE][3:4]
    for s in states:
        roller = s.pos.turn
        want = np.zeros(5)
        for dice, p in base.chance_outcomes(State(s.pos.board, roller, None)):
            best = deep.search(State(s.pos.board, roller, dice)).move
            want += p * backup(State(best.board, 1 - roller, None))
        d = agent.decision(s)
        assert d.p == pytest.approx(on_roll_heads(want, roller)[0], abs=1e-5)


def test_terminal_match_hint_values_are_match_winning_chances():
    """In ``tdplay play backgammon:match=N`` the checker-play hint is score-aware and says so."""
    tdplay = os.path.join(os.path.dirname(sys.executable), "tdplay")
    r = subprocess.run([tdplay, "play", "backgammon:match=3", "--seed", "1", "--agent", f"td:model={MODEL},ply=1"],
                       input="roll\nhint\nquit\n", capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    assert "top plays (your match-winning chance at this score, normalised: +1 = a single win" in r.stdout
    assert "match stopped (quit)" in r.stdout and "Traceback" not in r.stderr
