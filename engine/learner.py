"""What the self-play trainer drives, and the seam between training and evaluation.

A ``Learner`` plays episodes against itself and learns from them; it owns the game, the value
function, the exploration policy and the update rule (fast learners run whole episodes inside numba
kernels), and reports each chunk as ``EpisodeStats``. The trainer (``training.trainer``) is
game-agnostic: it asks a learner for chunks of episodes, each seeded from the run's SeedSequence by
its index, and handles progress, metrics, checkpoints, resume and periodic evaluation. The games
define their learners against this protocol, so they never import ``training``.

The trainer is handed its periodic evaluation as an ``Evaluation`` callable, so ``training`` never
imports ``eval``; ``eval.evaluation.evaluate_agent`` is the one the command line hands it.

Determinism contract: ``play_episodes(n, seed)`` depends only on the learner's weights/state and the
seed, so a run resumed from a checkpoint taken at a chunk boundary reproduces the uninterrupted run.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Callable, Protocol, runtime_checkable

import numpy as np


@dataclass
class EpisodeStats:
    """What a chunk of self-play episodes reports back to the trainer."""

    returns: np.ndarray            # (n,) player-0 return of each episode (score for one-player games)
    lengths: np.ndarray            # (n,) decisions per episode
    td_error: float                # mean |TD error| over the chunk's updates
    extra: dict[str, float] = field(default_factory=dict)  # game-specific figures (gammon rate, max tile...)


@runtime_checkable
class Learner(Protocol):
    game_name: str
    encoder_name: str              # versioned encoder / feature set, checked when a checkpoint loads

    def config(self) -> dict[str, Any]:
        """Hyper-parameters that define the learner (saved in checkpoints, JSON-serialisable)."""

    def play_episodes(self, n: int, seed: int) -> EpisodeStats:
        """Play ``n`` self-play episodes seeded by ``seed``, learning online as they go."""

    def state_dict(self) -> dict[str, Any]:
        """Everything needed to resume exactly: weights, traces, optimiser state, step counters.

        Values must be numpy arrays, torch tensors, or JSON-serialisable scalars / lists / dicts."""

    def load_state_dict(self, state: dict[str, Any]) -> None: ...

    def make_agent(self) -> Any:
        """An engine Agent that plays greedily with the current weights (used for evaluation)."""

    def save_model(self, path: str) -> None:
        """Write the playable model file that ``load_agent`` specs point at (e.g. ``td:model=PATH``).

        A learner with worker processes also has ``close(now: bool)``, which the trainer calls when
        a run ends (``now`` after an interrupt: the work in flight is dropped)."""


@dataclass(frozen=True)
class EvaluationRequest:
    """One periodic evaluation: ``games`` games of the learner's agent against ``opponent`` (an agent
    spec; None: the agent scores alone). ``seed`` is the run's seed, the same for every evaluation of
    the run; ``match_seed`` is this evaluation's own."""

    games: int
    opponent: str | None
    seed: int
    match_seed: int


# (game, the learner's agent, the request) -> the evaluation row's figures after its "games" column:
# "opponent", "points", "ci" and, against an opponent, "score"
Evaluation = Callable[[Any, Any, EvaluationRequest], dict[str, Any]]
