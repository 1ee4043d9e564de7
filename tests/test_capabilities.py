"""A game is one folder and one entry point: what only some games have is declared by the game
(engine.game.GameBase's capabilities), and nothing outside games/ names a game or probes for a hook."""
from __future__ import annotations

import ast
import pathlib
import re

import pytest

from engine.game import GameBase, TdplayError
from engine.registry import game_names, load_agent, load_game
from toygames import TicTacToe

ROOT = pathlib.Path(__file__).resolve().parents[1]
LAYERS = ("engine", "eval", "training", "scripts")


def _code_strings_and_names(path: pathlib.Path):
    """Every string constant outside docstrings, and every dotted import, of a module."""
    tree = ast.parse(path.read_text())
    docstrings = set()
    for node in ast.walk(tree):
        if isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)) and node.body:
            first = node.body[0]
            if isinstance(first, ast.Expr) and isinstance(first.value, ast.Constant):
                docstrings.add(id(first.value))
    for node in ast.walk(tree):
        if isinstance(node, ast.Constant) and isinstance(node.value, str) and id(node) not in docstrings:
            yield node.lineno, node.value
        elif isinstance(node, ast.ImportFrom) and node.module:
            yield node.lineno, node.module
        elif isinstance(node, ast.Import):
            for a in node.names:
                yield node.lineno, a.name


def test_no_game_is_named_outside_games():
    games = [g for g in game_names()]
    assert {"backgammon", "checkers", "2048"} <= set(games)
    word = re.compile(r"(?<![\w/.-])(" + "|".join(map(re.escape, games)) + r")(?![\w.-])|games\.\w+")
    found = []
    for layer in LAYERS:
        for path in sorted((ROOT / layer).rglob("*.py")):
            for line, text in _code_strings_and_names(path):
                if word.search(text) and not text.startswith(("tdplay ", "usage")):
                    found.append(f"{path.relative_to(ROOT)}:{line}: {text!r}")
    assert not found, "game names or game modules outside games/:\n" + "\n".join(found)


def test_no_layer_probes_a_game_for_an_undeclared_hook():
    """Capabilities are GameBase methods with defaults; ``getattr(game, "hook", None)`` is not needed."""
    probe = re.compile(r"getattr\(\s*(self\.)?game\b")
    found = [f"{p.relative_to(ROOT)}:{i}" for layer in LAYERS for p in sorted((ROOT / layer).rglob("*.py"))
             for i, line in enumerate(p.read_text().splitlines(), 1) if probe.search(line)]
    assert not found, found


def test_every_capability_has_a_default():
    g = TicTacToe()
    assert g.commands() == {} and g.terminal() is None and g.codec() is None and g.openspiel_info() is None
    assert g.openspiel_bridge() is None and g.record_exports() == {} and g.default_openings() is None
    assert g.make_search(None, 1) is None and g.summary(g.new_initial_state()) == {} and g.default_model is None
    assert g.demo(None, 0, None) is False and g.agents() == {} and g.learner() is None
    with pytest.raises(TdplayError, match="no hand-written evaluation"):
        g.heuristic_agent()
    with pytest.raises(TdplayError, match="no hand-written evaluation"):
        load_agent(g, "heuristic")


def test_the_shipped_games_declare_theirs():
    bg, ck, t48 = (load_game(n) for n in ("backgammon", "checkers", "2048"))
    assert set(bg.record_exports()) == {"mat"} and bg.record_exports()["mat"].per_pair
    assert set(ck.record_exports()) == {"pdn"} and t48.record_exports() == {}
    for g in (bg, ck, t48):
        assert g.codec() is not None and g.openspiel_info() is not None and g.openspiel_bridge() is not None
        assert {"bench", "moves"} <= set(g.commands()) and g.terminal() is not None
    assert load_game("checkers", rules="openspiel").openspiel_params() == {"rules": "openspiel"}
    assert len(ck.default_openings()) == 312 and bg.default_openings() is None


def test_a_game_without_a_codec_is_refused_by_the_adapters_in_one_line():
    from engine.adapters.codec import codec_for
    with pytest.raises(TdplayError, match="no fixed-action codec"):
        codec_for(TicTacToe())
    from engine.adapters import pettingzoo_env
    assert pettingzoo_env.checkers_v0.env_name == "checkers_v0"
    with pytest.raises(AttributeError):
        pettingzoo_env.tictactoe_v0


def test_a_plugin_path_is_resolved_on_first_use():
    class Plugged(GameBase):
        name = "plugged"
        plugins = {"commands": "toygames:TOY_COMMANDS", "demo": "toygames:toy_demo"}

    import toygames
    toygames.TOY_COMMANDS = {"perft": object()}
    shown = []
    toygames.toy_demo = lambda games, seed, services: shown.append((games, seed))
    g = Plugged()
    assert set(g.commands()) == {"perft"} and g.demo(3, 1, None) is True and shown == [(3, 1)]


def test_agent_kinds_belong_to_their_game():
    """``alphabeta`` is checkers', ``ntuple`` 2048's: another game may have its own of the same name."""
    import toygames

    class Plugged(TicTacToe):
        plugins = {"agents": "toygames:TOY_AGENTS"}

    made = []

    class Made:
        pass

    def make_alphabeta(game, depth: int):
        made.append((game.name, depth))
        return Made()

    toygames.TOY_AGENTS = {"alphabeta": make_alphabeta}
    load_agent(Plugged(), "alphabeta:depth=3")
    assert made == [("tictactoe", 3)]
    with pytest.raises(TdplayError, match="unknown agent 'alphabeta' for tictactoe; its agents: .*random"):
        load_agent(TicTacToe(), "alphabeta:depth=3")
    with pytest.raises(TdplayError, match="unknown agent 'alphabeta' for 2048"):
        load_agent(load_game("2048"), "alphabeta")
    with pytest.raises(TdplayError, match="unknown agent 'ntuple' for checkers"):
        load_agent(load_game("checkers"), "ntuple:model=x")
    assert load_game("checkers").learner() is not None


def test_a_game_without_a_learner_trains_the_generic_mlp(tmp_path, capsys):
    """``tdplay train`` on a game that brings only an encoder: the generic torch TD(λ) learner, whose model
    the ``td`` agent then plays."""
    from engine.registry import register_game
    from scripts.cli import main
    register_game("tictactoe", TicTacToe)
    out = tmp_path / "run"
    assert main(["train", "tictactoe", "--games", "30", "--out", str(out), "--no-tensorboard", "--no-progress",
                 "--set", "hidden=8", "--set", "epsilon=0.2", "--eval-every", "0"]) == 0
    assert "trained 30 games" in capsys.readouterr().out and (out / "model.pt").exists()
    assert (out / "learning_curve.png").exists() and (out / "metrics.csv").exists()
    bare = tmp_path / "bare"                   # --no-plot: the figures are in metrics.csv alone
    assert main(["train", "tictactoe", "--games", "4", "--out", str(bare), "--no-tensorboard", "--no-progress",
                 "--no-plot", "--set", "hidden=8", "--eval-every", "0"]) == 0
    assert (bare / "metrics.csv").exists() and not (bare / "learning_curve.png").exists()
    capsys.readouterr()
    agent = load_agent(TicTacToe(), f"td:model={out / 'model.pt'}")
    g = TicTacToe()
    import numpy as np
    agent.reset(g, 0, np.random.default_rng(0))
    assert agent.act(g.new_initial_state()) in g.legal_moves(g.new_initial_state())
    assert main(["train", "tictactoe", "--games", "2", "--out", str(tmp_path / "x"), "--set", "hidden=0"]) == 2
    assert "hidden must be at least 1" in capsys.readouterr().err
