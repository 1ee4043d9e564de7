"""Bad command-line input is refused up front with one line (output paths, numbers, export formats,
agent counts), before any game is played or any file written; terminal sessions end cleanly whoever
quits; ``heuristic`` names each game's hand-written evaluation; the random walk is no game to play."""
from __future__ import annotations

import io
import json
import os
import pathlib
import sys

import pytest

import scripts.cli as cli
from engine.game import TdplayError
from engine.registry import environment_names, game_names, load_agent, load_game

ROOT = pathlib.Path(__file__).resolve().parents[1]
BG_MODEL = ROOT / "models" / "backgammon" / "model.pt"


@pytest.fixture
def tdplay(monkeypatch, capsys):
    """``tdplay ARGS`` in this process: (exit code, stdout, stderr)."""
    monkeypatch.setattr(cli, "_stop_like_ctrl_c", lambda: None)   # leave pytest's signal handlers alone

    def run(*args: str) -> tuple[int, str, str]:
        rc = cli.main([str(a) for a in args])
        out, err = capsys.readouterr()
        return rc, out, err
    return run


def _refused(result, message: str) -> None:
    rc, out, err = result
    assert rc == 2, (out, err)
    assert message in err, err
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in out + err


def _tree(path: pathlib.Path) -> dict[str, bytes]:
    return {str(p.relative_to(path)): (p.read_bytes() if p.is_file() else b"") for p in sorted(path.rglob("*"))}


@pytest.fixture(scope="module")
def tiny_2048_model(tmp_path_factory) -> str:
    """A small untrained 2048 net (these tests are refused before any game, so it never plays)."""
    from games.g2048.model import save_model
    from games.g2048.ntuple import NTupleNet
    path = tmp_path_factory.mktemp("model") / "tiny.npz"
    save_model(str(path), NTupleNet("01 56 0145"))
    return str(path)


# ---- output paths --------------------------------------------------------------------------------
@pytest.mark.parametrize("args,message", [
    (["arena", "checkers", "--agents", "random", "random", "--games", "2", "--out", "{file}"], "is a file, not a folder"),
    (["arena", "checkers", "--agents", "random", "random", "--games", "2", "--out", "{file}/sub"],
     "{file} is a file, not a folder"),
    (["train", "2048", "--games", "10", "--out", "{file}"], "is a file, not a folder"),
    (["train", "checkers", "--games", "10", "--out", "{file}/sub/run"], "{file} is a file, not a folder"),
    (["bench", "backgammon", "--strength", str(BG_MODEL), "--games", "2", "--out", "{file}"], "is a file, not a folder"),
    (["experiment", "random-walk", "--runs", "1", "--out", "{file}/x.png"], "{file} is a file, not a folder"),
    (["experiment", "random-walk", "--runs", "1", "--out", "{dir}"], "is a folder; give a file name"),
    (["bench", "2048", "--scores", "{model}", "--games", "4", "--out", "{dir}"], "is a folder; give a file name"),
    (["bench", "2048", "--scores", "{model}", "--games", "4", "--out", "{file}/x.jsonl"], "{file} is a file, not a folder"),
])
def test_output_paths_that_cannot_be_written_are_refused_before_any_work(tdplay, tmp_path, tiny_2048_model,
                                                                         args, message):
    work = tmp_path / "work"
    work.mkdir()
    (work / "notes.txt").write_text("my notes\n")
    (work / "folder").mkdir()
    names = {"file": str(work / "notes.txt"), "dir": str(work / "folder"), "model": tiny_2048_model}
    before = _tree(work)
    _refused(tdplay(*(a.format(**names) for a in args)), message.format(**names))
    assert _tree(work) == before                     # nothing written


def test_the_random_walk_figure_goes_into_a_new_folder(tdplay, tmp_path):
    png = tmp_path / "new" / "rw.png"
    rc, out, err = tdplay("experiment", "random-walk", "--runs", "1", "--episodes", "2", "--out", png)
    assert rc == 0, err
    assert png.stat().st_size > 1000


def test_the_scores_tool_refuses_a_file_that_is_not_one_of_its_runs(tdplay, tmp_path, tiny_2048_model):
    for text in ("my notes\nmore notes\n", "my notes\n", "my notes", "[1, 2]\n"):
        f = tmp_path / "notes.txt"
        f.write_text(text)
        _refused(tdplay("bench", "2048", "--scores", tiny_2048_model, "--games", "4", "--out", f), "not a scores file")
        assert f.read_text() == text                 # left as it was
    arena_file = tmp_path / "results.jsonl"          # a resumable log, but another kind of run
    arena_file.write_text(json.dumps({"type": "header", "game": "checkers"}) + "\n")
    _refused(tdplay("bench", "2048", "--scores", tiny_2048_model, "--games", "4", "--out", arena_file),
             "holds a different tournament")
    # (a file of its own runs is continued: tests/test_g2048_play.py::test_scores_tool_resumes)


def test_a_torn_last_write_is_still_resumed(tmp_path):
    from eval.arena import read_log
    log = tmp_path / "log.jsonl"
    log.write_text('{"type": "header"}\n{"n": 0}\n{"n": 1, "x"')
    assert read_log(str(log), "test log", repair=True) == ({"type": "header"}, [{"n": 0}])
    assert log.read_text() == '{"type": "header"}\n{"n": 0}\n'


# ---- numbers -------------------------------------------------------------------------------------
@pytest.mark.parametrize("args,message", [
    (["arena", "checkers", "--agents", "random", "random", "--seed", "-1"], "argument --seed: a seed is a non-negative"),
    (["train", "2048", "--games", "10", "--seed", "-1", "--out", "{tmp}/t"], "argument --seed: a seed is a non-negative"),
    (["arena", "checkers", "--agents", "random", "random", "--games", "2", "--bootstrap", "-1"],
     "argument --bootstrap: must be at least 0"),
    (["arena", "checkers", "--agents", "random", "random", "--workers", "0"], "argument --workers: must be at least 1"),
    (["train", "checkers", "--chunk", "0", "--out", "{tmp}/t"], "argument --chunk: must be at least 1"),
    (["train", "checkers", "--eval-every", "-5", "--out", "{tmp}/t"], "argument --eval-every: must be at least 0"),
    (["bench", "backgammon", "--positions", "0", "--search-only"], "argument --positions: must be at least 1"),
    (["bench", "backgammon", "--strength", str(BG_MODEL), "--games", "2", "--seed", "-3"], "a seed is a non-negative"),
    (["bench", "2048", "--scores", "m.npz", "--chunk", "-1"], "argument --chunk: must be at least 0"),
    (["bench", "2048", "--scores", "m.npz", "--seed", "-1"], "a seed is a non-negative"),
    (["experiment", "random-walk", "--runs", "0"], "argument --runs: must be at least 1"),
    (["experiment", "random-walk", "--seed", "-2"], "a seed is a non-negative"),
    (["replay", "{tmp}/results.jsonl", "0", "--delay", "-1"], "argument --delay: must be a number of seconds >= 0"),
    (["replay", "{tmp}/results.jsonl", "0", "--delay", "nan"], "argument --delay: must be a number of seconds >= 0"),
    (["play", "checkers", "--time", "0"], "argument --time: must be a number of seconds > 0"),
    (["play", "checkers", "--seed", "-1"], "a seed is a non-negative"),
    (["play", "backgammon", "--agent", "random", "--seed", "-1"], "a seed is a non-negative"),
    (["play", "backgammon", "--agent", "random", "--games", "0"], "argument --games: must be at least 1"),
    (["play", "2048", "--delay", "-0.5"], "argument --delay: must be a number of seconds >= 0"),
    (["moves", "checkers", "--seed", "-1"], "a seed is a non-negative"),
])
def test_bad_numbers_are_refused_before_any_work(tdplay, tmp_path, args, message):
    before = _tree(tmp_path)
    _refused(tdplay(*(a.format(tmp=tmp_path) for a in args)), message)
    assert _tree(tmp_path) == before


# ---- arena: entries, resume, wording ---------------------------------------------------------------
def test_an_agent_can_play_itself_and_a_rerun_with_another_seed_is_refused_first(tdplay, tmp_path):
    out = tmp_path / "self"
    rc, text, err = tdplay("arena", "checkers", "--agents", "random", "random", "--games", "2", "--out", out)
    assert rc == 0, err
    header = json.loads((out / "results.jsonl").read_text().splitlines()[0])
    assert header["agents"] == ["random#1", "random#2"]
    assert "random#1" in text and "random#2" in text
    rc, text, err = tdplay("arena", "checkers", "--agents", "random", "random", "--games", "4", "--out", out)
    assert rc == 0 and "continuing" in text and "2 games already played" in text
    size = (out / "results.jsonl").stat().st_size
    rc, text, err = tdplay("arena", "checkers", "--agents", "random", "random", "--games", "4", "--out", out,
                           "--seed", "5")
    _refused((rc, text, err), "holds a different tournament (its seed differs:")
    assert "continuing" not in text and (out / "results.jsonl").stat().st_size == size


def test_entries_are_labelled_only_when_a_spec_repeats():
    from scripts.arena import label_entries
    assert label_entries(["random", "heuristic"]) == (["random", "heuristic"], None)
    assert label_entries(["random", "random", "heuristic"]) == (["random#1", "random#2", "heuristic"], None)
    assert label_entries(["random"], "random") == (["random#1"], "random#2")
    agent = load_agent(load_game("checkers"), "random#2")
    assert agent.spec == "random#2" and agent.name == "random"


def test_one_agent_is_enough_for_a_one_player_game_not_for_two(tdplay):
    rc, text, err = tdplay("arena", "2048", "--agents", "random", "--games", "2")
    assert rc == 0, err
    assert "random" in text and "mean score" in text
    _refused(tdplay("arena", "checkers", "--agents", "random", "--games", "2"),
             "checkers is a two-player game: give at least two agents")


def test_results_file_wording(tdplay, tmp_path):
    f = tmp_path / "results.jsonl"
    f.write_text('{"a": 1}\n')
    _refused(tdplay("replay", f, "0"), "not an arena results file (no header line)")


def test_version(tdplay):
    from importlib.metadata import version
    rc, out, _ = tdplay("--version")
    assert rc == 0 and out.strip() == f"tdplay {version('tdplay')}"


# ---- replay ----------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def recorded(tmp_path_factory) -> dict[str, pathlib.Path]:
    from scripts.arena import run_arena
    root = tmp_path_factory.mktemp("records")
    paths = {}
    for game in ("checkers", "backgammon", "2048"):
        paths[game] = root / game
        run_arena(game, ["random#1", "random#2"], 2, str(paths[game]), 0, bootstrap=0, quiet=True)
    return paths


@pytest.mark.parametrize("game,fmt,message", [
    ("checkers", "mat", "checkers records do not export as mat (its format: pdn)"),
    ("backgammon", "pdn", "backgammon records do not export as pdn (its format: mat)"),
    ("2048", "pdn", "2048 records do not export as pdn (it has no export format)"),
    ("checkers", "sgf", "checkers records do not export as sgf"),
])
def test_replay_refuses_a_format_the_game_has_not(tdplay, recorded, game, fmt, message):
    _refused(tdplay("replay", recorded[game] / "results.jsonl", "1", "--export", fmt), message)


def test_replay_exports_the_games_own_format(tdplay, recorded):
    rc, out, err = tdplay("replay", recorded["checkers"], "1", "--export", "pdn")
    assert rc == 0 and '[Result "' in out and "[White " in out
    rc, out, err = tdplay("replay", recorded["backgammon"], "1", "--export", "mat")
    assert rc == 0 and "point match" in out and "Game 1" in out
    assert {p.name for p in recorded["checkers"].iterdir()} >= {"games.pdn"}
    assert any(p.suffix == ".mat" for p in recorded["backgammon"].iterdir())


# ---- terminal play -----------------------------------------------------------------------------------
@pytest.mark.parametrize("hint", ["random", "pubeval", "gnubg:ply=0"])
def test_backgammon_hint_and_coach_from_an_agent_that_only_chooses(hint):
    pytest.importorskip("gnubg_nn")
    from scripts.cli import game_commands
    cmd_play = game_commands("backgammon")["play"]
    out = io.StringIO()
    rc = cmd_play(["--agent", "pubeval", "--hint", hint, "--coach", "--seed", "3"],
                  stdin=io.StringIO("hint\n1\nquit\n"), stdout=out)
    text = out.getvalue()
    name = load_agent(load_game("backgammon"), hint).name
    assert rc == 0
    assert f"{name} plays " in text and "no equities" in text       # the hint: its chosen play
    assert "coach: " in text and "Traceback" not in text


def test_generic_hint_from_an_agent_that_only_chooses():
    from engine.agents import HumanAgent, RandomAgent
    import numpy as np
    g = load_game("checkers")
    human = HumanAgent(g, RandomAgent())
    human.reset(g, 0, np.random.default_rng(0))
    s = g.new_initial_state()
    text = human.hint_text(s)
    assert text.startswith("random plays ") and g.parse_move(s, text.split()[2]) in g.legal_moves(s)


@pytest.mark.parametrize("stdin", ["quit\n", ""])
def test_a_human_opponent_may_quit_too(monkeypatch, stdin):
    from scripts.cli import game_commands
    cmd_play = game_commands("backgammon")["play"]
    keyboard, out = io.StringIO(stdin), io.StringIO()
    monkeypatch.setattr(sys, "stdin", keyboard)      # the terminal's keyboard, for both humans
    # seed 1: the opponent (the second human) wins the opening roll, so it is the one who quits
    assert cmd_play(["--agent", "human", "--seed", "1"], stdin=keyboard, stdout=out) == 0
    text = out.getvalue()
    assert "player 1 (O) to play" in text and "match stopped" in text


def test_a_human_checkers_opponent_may_quit_too():
    from scripts.cli import game_commands
    COMMANDS = game_commands("checkers")
    out = io.StringIO()
    assert COMMANDS["play"](["--agent", "human", "--seat", "white"], stdin=io.StringIO("quit\n"), stdout=out) == 0
    assert "game abandoned" in out.getvalue()


@pytest.mark.parametrize("args,side", [([], "Black"), (["--seat", "1"], "White"), (["--seat", "white"], "White"),
                                       (["--seat", "B"], "Black"), (["--colour", "white"], "White"),
                                       (["--color", "0"], "Black")])
def test_checkers_side_is_seat_with_colour_names_and_the_old_spelling(args, side):
    from scripts.cli import game_commands
    COMMANDS = game_commands("checkers")
    out = io.StringIO()
    assert COMMANDS["play"](["--agent", "random", *args], stdin=io.StringIO("quit\n"), stdout=out) == 0
    assert f"You play {side}" in out.getvalue()


@pytest.mark.parametrize("seat,mark", [("0", "X, player 0"), ("1", "O, player 1"), ("o", "O, player 1"),
                                       ("X", "X, player 0")])
def test_backgammon_seat_takes_numbers_and_colour_names(seat, mark):
    from scripts.cli import game_commands
    cmd_play = game_commands("backgammon")["play"]
    out = io.StringIO()
    assert cmd_play(["--agent", "random", "--seat", seat], stdin=io.StringIO("quit\n"), stdout=out) == 0
    assert f"you ({mark})" in out.getvalue()


def test_a_side_that_is_no_side_is_one_line(tdplay):
    _refused(tdplay("play", "checkers", "--seat", "red"), "expected 0 or black, 1 or white, got 'red'")
    _refused(tdplay("play", "backgammon", "--agent", "random", "--seat", "2"), "expected 0 or x, 1 or o, got '2'")


# ---- heuristic -------------------------------------------------------------------------------------
def test_heuristic_is_each_games_hand_written_evaluation(tdplay):
    from games.checkers.agents import AlphaBetaAgent
    from games.g2048.agents import HeuristicAgent
    ck = load_agent(load_game("checkers"), "heuristic:depth=3")
    assert isinstance(ck, AlphaBetaAgent) and ck.depth == 3 and ck.searcher.net is None
    assert load_agent(load_game("checkers"), "heuristic").depth == 6
    assert isinstance(load_agent(load_game("2048"), "heuristic"), HeuristicAgent)
    assert isinstance(load_agent(load_game("2048"), "heuristic:empty=5"), HeuristicAgent)
    with pytest.raises(TdplayError, match="the heuristic is the material evaluation"):
        load_agent(load_game("checkers"), "heuristic:eval=td:model=x.pt")
    with pytest.raises(TdplayError, match="backgammon has no hand-written evaluation"):
        load_agent(load_game("backgammon"), "heuristic")
    rc, out, err = tdplay("arena", "checkers", "--agents", "heuristic:depth=2", "random", "--games", "2")
    assert rc == 0, err


# ---- the random walk ---------------------------------------------------------------------------------
@pytest.mark.parametrize("args", [["play", "random_walk"], ["arena", "random_walk", "--agents", "random"],
                                  ["train", "random_walk"], ["moves", "random_walk"]])
def test_the_random_walk_is_an_experiments_environment_not_a_game(tdplay, args):
    _refused(tdplay(*args), "'random_walk' is the environment of an experiment")


def test_game_lists_leave_the_random_walk_out(tdplay):
    assert "random_walk" not in game_names() and "random_walk" in environment_names()
    assert load_game("random_walk").name == "random_walk"            # the experiment still loads it
    rc, out, err = tdplay("play", "nosuch")
    assert rc == 2 and "random_walk" not in err and "known games: 2048, backgammon, checkers" in err
    assert "random_walk" not in cli.usage()


def test_usage_lists_the_commands_only_some_games_declare():
    from scripts import cli
    text = cli.usage()
    assert "game commands:" in text and "bearoff     backgammon" in text


def test_replay_of_a_scores_run_says_it_has_no_moves(tmp_path, capsys):
    import json
    from scripts.cli import main
    path = tmp_path / "results.jsonl"
    rows = [{"type": "header", "game": "2048", "agents": ["ntuple:model=m.npz"]},
            {"type": "batch", "id": 0, "index": 0, "agents": [0], "seats": [0], "games": 2, "returns": [100.0, 200.0],
             "lengths": [10, 20], "summaries": {}, "seconds": 0.1}]
    path.write_text("".join(json.dumps(r) + "\n" for r in rows))
    assert main(["replay", str(path), "0"]) == 2
    err = capsys.readouterr().err
    assert "no game to replay" in err and "Traceback" not in err


def test_resume_takes_the_runs_own_settings(tmp_path):
    """--resume --out DIR continues with the learner, --set values, seed and chunk the run was started
    with: it ends with the weights of an unbroken run; a setting given again that differs is refused."""
    import numpy as np
    from scripts.cli import main
    common = ["--chunk", "5", "--checkpoint-every", "5", "--eval-every", "0", "--no-progress", "--no-tensorboard"]
    sets = ["--set", "hidden=4", "--set", "lam=0", "--set", "mirror=true"]
    whole, part = tmp_path / "whole", tmp_path / "part"
    assert main(["train", "backgammon", "--games", "20", "--seed", "7", "--out", str(whole), *common, *sets]) == 0
    assert main(["train", "backgammon", "--games", "10", "--seed", "7", "--out", str(part), *common, *sets]) == 0
    assert main(["train", "backgammon", "--resume", "--games", "20", "--out", str(part), "--no-progress",
                 "--no-tensorboard"]) == 0
    from games.backgammon.model import load_model
    a, b = load_model(str(whole / "model.pt")), load_model(str(part / "model.pt"))
    assert a[4]["meta"]["info"]["games"] == b[4]["meta"]["info"]["games"] == 20
    assert all(np.array_equal(x, y) for x, y in zip(a[:4], b[:4]))
    assert main(["train", "backgammon", "--resume", "--out", str(part), "--set", "hidden=5", "--no-progress"]) == 2
