"""Ecosystem adapters: codecs, PettingZoo AEC envs, the Gymnasium 2048 env, the tdplay_* OpenSpiel
games, OpenSpiel bots as tdplay agents, and tdplay agents in OpenSpiel's native games."""
from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from engine.game import CHANCE, TERMINAL, TdplayError
from engine.registry import game_names, load_game, register_agent

pyspiel = pytest.importorskip("pyspiel")
pytest.importorskip("pettingzoo")
pytest.importorskip("gymnasium")

from engine.adapters.codec import Turn, codec_for  # noqa: E402
from engine.adapters.openspiel_agents import make_openspiel_agent  # noqa: E402

register_agent("openspiel", make_openspiel_agent)


def _games_with(capability: str, players: tuple[int, ...] = (1, 2)) -> list[str]:
    """The registered games that declare ``capability`` (every game that has it is checked alike)."""
    return [n for n in game_names()
            if getattr(load_game(n), capability)() is not None and load_game(n).num_players in players]


def test_engine_import_adds_no_adapter_libraries():
    code = ("import sys, engine, engine.game, engine.registry, engine.agents, engine.search, engine.adapters\n"
            "bad = [m for m in ('pettingzoo', 'gymnasium', 'pyspiel', 'open_spiel') if m in sys.modules]\n"
            "assert not bad, bad\n")
    subprocess.run([sys.executable, "-c", code], check=True)


def _decision_states(game, n_games, seed, every=1):
    rng = np.random.default_rng(seed)
    for _ in range(n_games):
        s = game.new_initial_state(rng)
        i = 0
        while game.current_player(s) != TERMINAL:
            if game.current_player(s) == CHANCE:
                s = game.sample_chance(s, rng)
                continue
            if i % every == 0:
                yield s
            i += 1
            moves = game.legal_moves(s)
            s = game.afterstate(s, moves[int(rng.integers(len(moves)))])


@pytest.mark.parametrize("name", _games_with("codec"))
def test_codec_plans_cover_every_move_and_walk_back(name):
    g = load_game(name, **load_game(name).openspiel_params())
    games = 3
    c = codec_for(g)
    rng = np.random.default_rng(3)
    for s in _decision_states(g, games, seed=1):
        plans = c.plans(s)
        moves = g.legal_moves(s)
        assert set(plans.values()) == set(moves)
        assert all(0 <= a < c.num_actions and len(seq) <= c.max_actions_per_move
                   for seq in plans for a in seq)
        # walk one random plan through Turn: strings unique, the end is the plan's move
        seq = list(plans)[int(rng.integers(len(plans)))]
        t = Turn(c, s)
        for a in seq:
            legal = t.legal_actions()
            assert a in legal
            assert len({t.action_to_string(x) for x in legal}) == len(legal)
            t = t.push(a)
        assert t == plans[seq]
        assert plans[c.actions_for(s, plans[seq])] == plans[seq]


def test_backgammon_codec_uses_openspiel_ids():
    """On non-double rolls, for both players, our action ids are among OpenSpiel's own."""
    from games.backgammon.openspiel_bridge import BackgammonBridge
    br = BackgammonBridge()
    c = codec_for(br.game)
    st = pyspiel.load_game("backgammon").new_initial_state()
    rng = np.random.default_rng(0)
    seen = set()
    while not st.is_terminal():
        if st.is_chance_node():
            acts, probs = zip(*st.chance_outcomes())
            st.apply_action(int(rng.choice(acts, p=probs)))
            continue
        s = br.to_tdplay(st)
        if s.dice[0] != s.dice[1]:
            assert {seq[0] for seq in c.plans(s)} <= set(st.legal_actions()), br.game.to_text(s)
            seen.add(s.turn)
        for a in br.native_actions(st, s, br.game.legal_moves(s)[0]):
            st.apply_action(a)
    assert seen == {0, 1}


def test_pettingzoo_envs_pass_api_and_seed_tests():
    from pettingzoo.test import api_test, seed_test

    from engine.adapters import pettingzoo_env
    names = _games_with("codec", players=(2,))
    assert {"backgammon", "checkers"} <= set(names)
    for name in names:
        family = getattr(pettingzoo_env, f"{name}_v0")
        env = family.env(render_mode="ansi")
        api_test(env, num_cycles=200)
        seed_test(family.env, num_cycles=200)
        env.reset(seed=5)
        assert isinstance(env.render(), str)
        assert env.unwrapped.metadata["name"] == f"{name}_v0"


def test_pettingzoo_backgammon_double_is_two_actions_by_one_agent():
    from engine.adapters.pettingzoo_env import backgammon_v0
    env = backgammon_v0.env()
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    seen_double = False
    for agent in env.agent_iter(2000):
        obs, _, term, trunc, _ = env.last()
        if term or trunc:
            env.step(None)
            continue
        raw = env.unwrapped
        s = raw.turn.state
        double = s.dice[0] == s.dice[1] and not raw.turn.prefix
        legal = np.flatnonzero(obs["action_mask"])
        env.step(int(rng.choice(legal)))
        if double and not all(raw.terminations.values()):
            seen_double = True
            assert env.agent_selection == agent and len(raw.turn.prefix) == 1
    assert seen_double


def test_gymnasium_2048_env():
    import gymnasium as gym
    from gymnasium.utils.env_checker import check_env

    import games.g2048.gym_env  # noqa: F401
    env = gym.make("tdplay/2048-v0", render_mode="ansi")
    check_env(env.unwrapped, skip_render_check=False)
    obs, info = env.reset(seed=1)
    assert obs.shape == (4, 4) and env.action_space.n == 4
    total, steps = 0.0, 0
    while True:
        a = int(np.flatnonzero(info["action_mask"])[0])
        obs, r, term, trunc, info = env.step(a)
        total += r
        steps += 1
        if term:
            break
    assert total == info["score"] and not info["action_mask"].any() and steps > 10
    assert "score" in env.render()


@pytest.mark.parametrize("name", _games_with("openspiel_info"))
def test_openspiel_random_sim_test(name):
    import engine.adapters.openspiel_game  # noqa: F401
    game = pyspiel.load_game(f"tdplay_{name}")
    pyspiel.random_sim_test(game, num_sims=2, serialize=False, verbose=False)


def test_openspiel_checkers_params_and_state_at():
    import engine.adapters.openspiel_game  # noqa: F401
    game = pyspiel.load_game("tdplay_checkers", {"rules": "openspiel"})
    assert game.tdplay_game.rules == "openspiel"
    st = game.state_at(game.tdplay_game.new_initial_state())
    assert st.legal_actions() and st.clone().current_player() == 0


def test_openspiel_agents_play_our_games():
    from eval.tournament import Tournament, TournamentConfig
    for name, bot in (("checkers", "openspiel:bot=mcts,sims=10"), ("backgammon", "openspiel:bot=random")):
        cfg = TournamentConfig([bot, "random"], games=2, seed=2, openings=[], record_moves=False, bootstrap=0)
        r = Tournament(name, cfg).run().pairs[0]
        assert r.games == 2 and not r.forfeits
    for name, sims in (("backgammon", 2), ("2048", 3)):
        g = load_game(name)
        agent = make_openspiel_agent(g, bot="mcts", sims=str(sims))
        agent.reset(g, 0, np.random.default_rng(0))
        s = next(_decision_states(g, 1, seed=4))
        assert agent.act(s) in g.legal_moves(s)


def test_backgammon_bridge_matches_openspiel_moves():
    """Our legal plays of the converted state == the positions OpenSpiel's sub-actions reach."""
    from games.backgammon.openspiel_bridge import BackgammonBridge
    br = BackgammonBridge()
    os_game = pyspiel.load_game("backgammon")
    rng = np.random.default_rng(8)
    checked = 0
    for _ in range(2):
        st = os_game.new_initial_state()
        while not st.is_terminal():
            if st.is_chance_node():
                acts, probs = zip(*st.chance_outcomes())
                st.apply_action(int(rng.choice(acts, p=probs)))
                continue
            s = br.to_tdplay(st)
            player, reach = st.current_player(), set()

            def walk(x):
                for a in x.legal_actions():
                    ch = x.child(a)
                    if not ch.is_terminal() and ch.current_player() == player:
                        walk(ch)
                    else:
                        reach.add(br.board_key(ch))
            walk(st)
            assert reach == {m.board for m in br.game.legal_moves(s)}, br.game.to_text(s)
            checked += 1
            m = br.game.legal_moves(s)[0]
            for a in br.native_actions(st, s, m):
                st.apply_action(a)
    assert checked > 50


@pytest.mark.parametrize("name", _games_with("openspiel_bridge"))
def test_tdplay_agents_play_native_openspiel_games(name):
    from engine.adapters.openspiel_agents import native_bridge, play_native
    from engine.agents import RandomAgent
    br = native_bridge(name)
    os_game = pyspiel.load_game(name)
    for i in range(2):
        returns, moves = play_native(br, [RandomAgent()] * os_game.num_players(), os_game,
                                     np.random.default_rng(i))
        assert moves > 5 and len(returns) == os_game.num_players()


def test_native_match_alphabeta_vs_openspiel_mcts_small():
    from engine.adapters.openspiel_agents import native_bridge
    from eval.arena import native_match
    with pytest.raises(TdplayError, match="no bridge"):
        native_bridge("random_walk")
    r = native_match("alphabeta:depth=2", "checkers", games=2, sims=10, seed=1)
    assert r["games"] == 2 and r["wins"] + r["draws"] + r["losses"] == 2
    assert 0.0 <= r["score_ci"][0] <= r["score"] <= r["score_ci"][1] <= 1.0


def test_arena_native_checkers_starts_from_the_initial_position(tmp_path, capsys):
    """OpenSpiel's checkers cannot be set up at an opening: --native says so and plays from the start."""
    pytest.importorskip("pyspiel")
    from scripts.cli import main
    assert main(["arena", "checkers", "--agents", "random", "openspiel:mcts,sims=2", "--native", "--games", "2",
                 "--seed", "1", "--out", str(tmp_path / "n")]) == 0
    out, err = capsys.readouterr()
    assert "start from the initial position" in err and "of 2 from no openings" in out
