"""Terminal play against any agent (games may ship a richer ``play`` of their own)."""
from __future__ import annotations

import sys

import numpy as np

from engine.agents import HumanAgent, QuitGame
from engine.registry import load_agent, load_game
from eval.arena import play_game


def play_terminal(game_name: str, agent_spec: str, seat: int, hint_spec: str | None, seed: int | None,
                  stdin=None, stdout=None, game_params: dict | None = None) -> int:
    out = stdout or sys.stdout
    game = load_game(game_name, **(game_params or {}))
    opponent = load_agent(game, agent_spec)
    hint_agent = load_agent(game, hint_spec) if hint_spec else (opponent if hasattr(opponent, "analyse") else None)
    human = HumanAgent(game, hint_agent, stdin=stdin, stdout=out)
    if game.num_players == 1:
        agents, seat = [human], 0
    else:
        agents = [opponent, opponent]
        agents[seat] = human
    rng = np.random.default_rng(seed)

    def show(state, move, player):
        if player != seat:
            print(f"{getattr(opponent, 'name', agent_spec)} plays {game.format_move(state, move)}", file=out)

    try:
        played = play_game(game, agents, rng, [np.random.default_rng(rng.integers(2**63)) for _ in agents],
                           on_move=show)
    except QuitGame:
        print("game abandoned", file=out)
        return 0
    s, n, score = played.state, played.decisions, played.score
    print(game.render(s), file=out)
    o = game.outcome(s)
    if o is None:
        print(f"game stopped: {played.error}", file=out)
        return 0
    if game.num_players == 1:
        print(f"game over after {n} moves: score {score:,.0f} ({o.reason})", file=out)
    elif o.winner is None:
        print(f"draw ({o.reason}) after {n} moves", file=out)
    else:
        who = "you win" if o.winner == seat else "you lose"
        print(f"{who}: {o.reason}, {abs(o.returns[seat]):g} point(s), after {n} moves", file=out)
    return 0
