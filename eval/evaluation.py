"""The periodic evaluation of an agent under training, handed to ``SelfPlayTrainer`` as its
``evaluation``: a one-player agent (or one given no opponent) scores alone on games seeded by the run's
seed, the same games every time, so that evaluations are comparable; a two-player agent plays a
``Tournament`` against the opponent from the game's default openings, seeded by the evaluation's own
seed."""
from __future__ import annotations

from typing import Any

import numpy as np

from engine.game import Game
from engine.learner import EvaluationRequest
from eval.arena import play_game
from eval.stats import mean_ci
from eval.tournament import Tournament, TournamentConfig


def evaluate_agent(game: Game, agent: Any, request: EvaluationRequest) -> dict[str, Any]:
    """The evaluation row's figures: opponent, points, their 95 % half-width ci, and the score share
    against an opponent."""
    if game.num_players == 1 or request.opponent is None:
        scores = []
        for i in range(request.games):
            played = play_game(game, [agent], np.random.default_rng([request.seed, i]),
                               [np.random.default_rng([request.seed, i, 1])], record_moves=False)
            scores.append(played.score)
        m, ci = mean_ci(scores)
        return {"opponent": "none", "points": round(m, 4), "ci": round(ci, 4)}
    # the match starts from the game's default openings where it has them, so every evaluation plays
    # the same openings
    match = TournamentConfig(["learner", request.opponent], games=request.games, seed=request.match_seed,
                             record_moves=False, bootstrap=0)
    r = Tournament(game, match, players={"learner": agent}).run().pairs[0]
    return {"opponent": request.opponent, "points": round(r.points, 4), "ci": round(r.points_ci, 4),
            "score": round(r.score, 4)}
