"""The arena's game loop and in-process matches: seats, forfeits, crashes, decision limits,
confidence intervals, and agents given as objects to the Tournament."""
import numpy as np
import pytest

from engine.agents import RandomAgent
from engine.game import TdplayError
from eval.arena import mean_ci, play_game, wilson_interval
from eval.tournament import Tournament, TournamentConfig
from toygames import ChanceNim, TicTacToe


class FirstMove:
    name = "first"

    def reset(self, game, player, rng):
        self.game = game

    def act(self, s):
        return self.game.legal_moves(s)[0]


class Cheater(FirstMove):
    name = "cheater"

    def act(self, s):
        return 99  # never a legal square


class Crasher(FirstMove):
    name = "crasher"

    def act(self, s):
        raise RuntimeError("out of memory in my evaluator")


def match(game, a, b, games, seed=0, **kw):
    """a against b with both given as objects; returns (pair stats, records)."""
    t = Tournament(game, TournamentConfig(["a", "b"], games=games, seed=seed, bootstrap=0, **kw),
                   players={"a": a, "b": b})
    return t.run().pairs[0], t.records


def test_seats_alternate_and_results_are_counted_from_a():
    p, recs = match(TicTacToe(), FirstMove(), FirstMove(), 4, seed=1)
    # first-move vs first-move is deterministic: X always wins (squares 1,2,3 vs 4,5)
    assert (p.wins, p.losses, p.draws) == (2, 2, 0)
    assert [r["seats"] for r in sorted(recs, key=lambda r: r["index"])] == [["a", "b"], ["b", "a"]] * 2
    assert all(r["winner"] == 0 for r in recs)
    assert p.points == pytest.approx(0.0)


def test_illegal_move_forfeits_and_is_reported():
    p, recs = match(TicTacToe(), Cheater(), RandomAgent(), 4)
    assert p.losses == 4 and p.forfeits == 4
    assert all("illegal move" in r["error"] and r["reason"] == "forfeit" for r in recs)
    assert all(r["returns"][r["forfeit"]] == -1.0 for r in recs)


def test_a_crashing_agent_forfeits_and_the_match_goes_on():
    p, recs = match(TicTacToe(), RandomAgent(), Crasher(), 4)
    assert p.wins == 4 and p.forfeits == 4
    assert "agent error: RuntimeError: out of memory" in recs[0]["error"]


def test_identical_agents_on_paired_chance_split_every_pair():
    p, _ = match(ChanceNim(start=15), FirstMove(), FirstMove(), 6, seed=7)
    q, _ = match(ChanceNim(start=15), FirstMove(), FirstMove(), 6, seed=7)
    assert (p.wins, p.losses) == (q.wins, q.losses)  # same seed, same games
    # deterministic identical agents on the same chance stream with seats swapped: each pair 1-1
    assert p.wins == p.losses == 3


def test_objects_play_in_process_only_and_must_be_named_agents():
    with pytest.raises(TdplayError, match="workers=1"):
        Tournament(TicTacToe(), TournamentConfig(["a", "random"], games=2, workers=2), players={"a": FirstMove()})
    with pytest.raises(TdplayError, match="not among the agents"):
        Tournament(TicTacToe(), TournamentConfig(["a", "random"], games=2), players={"c": FirstMove()})
    # an object next to a spec the arena loads itself
    t = Tournament(TicTacToe(), TournamentConfig(["first", "random"], games=4, bootstrap=0),
                   players={"first": FirstMove()})
    s = t.run()
    assert s.pairs[0].games == 4 and {r["seats"][0] for r in t.records} == {"first", "random"}


def test_confidence_intervals():
    lo, hi = wilson_interval(50, 100)
    assert lo == pytest.approx(0.4038, abs=1e-3) and hi == pytest.approx(0.5962, abs=1e-3)
    m, h = mean_ci([1, -1] * 50)
    assert m == 0 and h == pytest.approx(1.96 * np.std([1, -1] * 50, ddof=1) / 10)


def test_a_game_over_its_length_bound_is_stopped_not_hung():
    g = TicTacToe()
    played = play_game(g, [FirstMove(), FirstMove()], np.random.default_rng(0),
                       [np.random.default_rng(1), np.random.default_rng(2)], max_decisions=3)
    assert played.decisions == 3 and played.error == "stopped after 3 decisions" and played.forfeit is None


def test_resume_log_keeps_finished_rows_and_refuses_foreign_files(tmp_path):
    from eval.arena import read_log, resume_log
    log = tmp_path / "run.jsonl"
    header = {"type": "header", "seed": 1}
    in_order = lambda row, i: row.get("n") == i  # noqa: E731
    assert resume_log(str(log), header, "test log", "run", in_order) == []
    with open(log, "a") as f:
        f.write('{"n": 0}\n{"n": 1}\n{"n": 5}\n{"n": 3')          # a gap, then a torn write
    assert resume_log(str(log), header, "test log", "run", in_order) == [{"n": 0}, {"n": 1}]
    assert read_log(str(log), "test log") == (header, [{"n": 0}, {"n": 1}])   # the file was cut back
    with pytest.raises(TdplayError, match="different run"):
        resume_log(str(log), {"type": "header", "seed": 2}, "test log", "run", in_order)
    log.write_text('{"type": "header", "seed": 1}\nnot json\n{"n": 0}\n')
    with pytest.raises(TdplayError, match="line 2 is not valid JSON"):
        resume_log(str(log), header, "test log", "run", in_order)
    log.write_text('{"n": 0}\n')
    with pytest.raises(TdplayError, match="not a test log"):
        read_log(str(log), "test log")
    with pytest.raises(TdplayError, match="no such test log"):
        read_log(str(tmp_path / "missing.jsonl"), "test log")
