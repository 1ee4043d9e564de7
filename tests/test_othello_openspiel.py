"""Cross-check against OpenSpiel's ``othello`` (test oracle only).

OpenSpiel's squares and action ids are ours (``8 * (rank - 1) + file``, pass = 64, rank 1 printed on
top, Black ``x`` first). At every position of random games we compare the board (through the
bridge, which reads OpenSpiel's board string), the side to move, the legal moves, the position after
the move played, and at the end the returns.
"""
from __future__ import annotations

import numpy as np
import pytest

pyspiel = pytest.importorskip("pyspiel")

from games.othello import Othello  # noqa: E402
from games.othello.openspiel_bridge import OthelloBridge  # noqa: E402

G = Othello()
OS = pyspiel.load_game("othello")
BR = OthelloBridge()


def _check_games(n_games: int, seed: int) -> int:
    rng = np.random.default_rng(seed)
    positions = 0
    for _ in range(n_games):
        s, st = G.new_initial_state(), OS.new_initial_state()
        while True:
            assert BR.board_key(st) == BR.after_key(s), G.to_text(s)
            if st.is_terminal():
                o = G.outcome(s)
                assert o is not None and tuple(st.returns()) == o.returns
                break
            assert G.outcome(s) is None and st.current_player() == s.turn
            moves = G.legal_moves(s)
            assert moves == sorted(st.legal_actions()), G.to_text(s)
            assert BR.to_tdplay(st) == s
            m = moves[int(rng.integers(len(moves)))]
            assert st.action_to_string(st.current_player(), m) == G.format_move(s, m)
            s = G.afterstate(s, m)
            st.apply_action(m)
            positions += 1
    return positions


def test_initial_board_is_openspiels():
    st = OS.new_initial_state()
    s = G.new_initial_state()
    assert BR.board_key(st) == BR.after_key(s) and G.to_text(s)[27:37] == "OX------XO"


def test_moves_and_results_match_openspiel_100_games():
    assert _check_games(100, seed=1) > 5000


@pytest.mark.slow
def test_moves_and_results_match_openspiel_1000_games():
    assert _check_games(1000, seed=2) > 50_000


def test_codec_ids_are_openspiels_and_the_native_bridge_plays():
    from engine.adapters.codec import codec_for
    from engine.adapters.openspiel_agents import play_native
    from engine.agents import RandomAgent
    c = codec_for(G)
    s = G.new_initial_state()
    assert c.num_actions == OS.num_distinct_actions() == 65
    assert sorted(a for (a,) in c.plans(s)) == sorted(OS.new_initial_state().legal_actions())
    returns, moves = play_native(BR, [RandomAgent(), RandomAgent()], OS, np.random.default_rng(0))
    assert moves > 20 and len(returns) == 2


def test_tdplay_othello_passes_openspiels_random_sim_test():
    import engine.adapters.openspiel_game  # noqa: F401
    pyspiel.random_sim_test(pyspiel.load_game("tdplay_othello"), num_sims=3, serialize=False, verbose=False)


def test_pettingzoo_env_passes_api_and_seed_tests():
    pytest.importorskip("pettingzoo")
    from pettingzoo.test import api_test, seed_test

    from engine.adapters.pettingzoo_env import othello_v0
    env = othello_v0.env(render_mode="ansi")
    api_test(env, num_cycles=200)
    seed_test(othello_v0.env, num_cycles=200)
    env.reset(seed=3)
    assert isinstance(env.render(), str)


def test_native_state_of_every_stored_opening():
    """Each balanced opening is set up in OpenSpiel's game (a search over its moves from the start)."""
    from games.othello.openings import load_openings
    for text in load_openings()[:200]:
        s = G.from_text(text)
        assert BR.to_tdplay(BR.native_state(OS, s)) == s


def test_native_match_from_openings_resumes(tmp_path):
    """Games 2k and 2k+1 start from opening k with the colours swapped; a rerun continues the log and
    ends where an unbroken match does; another match's log is refused."""
    from engine.game import TdplayError
    from eval.arena import native_match
    from games.othello.openings import load_openings
    ops = load_openings()[:3]
    whole = native_match("alphabeta:depth=1", "othello", games=6, sims=5, seed=2, openings=ops)
    log = tmp_path / "m.jsonl"
    native_match("alphabeta:depth=1", "othello", games=3, sims=5, seed=2, openings=ops, out=str(log))
    resumed = native_match("alphabeta:depth=1", "othello", games=6, sims=5, seed=2, openings=ops, out=str(log))
    assert (resumed["wins"], resumed["draws"], resumed["losses"]) == (whole["wins"], whole["draws"], whole["losses"])
    assert len(log.read_text().splitlines()) == 7 and whole["openings"] == 3
    with pytest.raises(TdplayError, match="different match"):
        native_match("alphabeta:depth=1", "othello", games=6, sims=5, seed=3, openings=ops, out=str(log))


def test_arena_native_runs_and_refuses_what_it_cannot_play(tmp_path, capsys):
    from scripts.cli import main
    out = tmp_path / "nat"
    assert main(["arena", "othello", "--agents", "heuristic:depth=1", "openspiel:mcts,sims=5", "--native",
                 "--games", "2", "--seed", "1", "--out", str(out)]) == 0
    assert "of 2 from 1000 openings" in capsys.readouterr().out
    assert len((out / "native.jsonl").read_text().splitlines()) == 3
    assert main(["arena", "othello", "--agents", "heuristic:depth=1", "random", "--native"]) == 2
    assert main(["arena", "2048", "--agents", "random", "openspiel:mcts", "--native"]) == 2
    err = capsys.readouterr().err
    assert "OpenSpiel's MCTS" in err and "not a two-player game" in err and "Traceback" not in err
