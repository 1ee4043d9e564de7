"""What the self-play trainer drives: a Learner plays episodes against itself and learns from them.

The trainer (training.trainer.SelfPlayTrainer) is game-agnostic: it asks a learner for chunks of
episodes, each chunk seeded from the run's SeedSequence by its index, and handles progress,
metrics, checkpoints, resume and periodic evaluation. A learner owns the game, the value function,
the exploration policy and the update rule; fast learners run whole episodes inside numba kernels.

Determinism contract: ``play_episodes(n, seed)`` depends only on the learner's weights/state and the
seed, so a run resumed from a checkpoint taken at a chunk boundary reproduces the uninterrupted run.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Protocol, runtime_checkable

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
        """Write the playable model file that ``load_agent`` specs point at (e.g. ``td:model=PATH``)."""


def coerce_settings(factory: Any, settings: dict[str, Any]) -> dict[str, Any]:
    """``--set key=value`` settings typed by ``factory``'s signature (``engine.params.bind``: one line for an
    unknown setting, listing the known ones, or for a value of the wrong type)."""
    from engine.params import bind
    game = getattr(factory, "game_name", "")
    return bind(factory, settings, f"{game} learner setting".strip())


def learner_settings(factory: Any) -> tuple[list[tuple[str, Any, str]], str | None]:
    """The ``--set`` settings of a ``tdplay.learners`` entry point: ``[(key, default, text)]`` in the
    order of the learner's constructor, and the factory's example command (or None).

    The keys and defaults are the keyword arguments of the learner class that ``factory`` is annotated to
    return (``-> tuple[Learner, dict]``), the class whose signature ``coerce_settings`` reads, so they
    cannot drift from what ``--set`` accepts; each text is the ``key: text`` line of the factory's
    docstring under ``Settings`` (empty if it has none), the example its ``example:`` line."""
    import inspect
    import typing

    hints = typing.get_type_hints(factory)
    args = typing.get_args(hints.get("return"))
    cls = args[0] if args else None
    if cls is None:
        return [], None
    texts: dict[str, str] = {}
    example = None
    in_settings = False
    for line in inspect.getdoc(factory).splitlines() if factory.__doc__ else []:
        stripped = line.strip()
        if stripped.lower().startswith("example:"):
            example = stripped.partition(":")[2].strip() or None
        elif stripped.startswith("Settings"):
            in_settings = True
        elif not stripped:
            in_settings = False
        elif in_settings:
            key, colon, text = stripped.partition(":")
            if colon and key.isidentifier():
                texts[key] = text.strip()
    rows = [(name, p.default, texts.get(name, "")) for name, p in inspect.signature(cls).parameters.items()
            if name not in ("self", "game") and p.kind is p.POSITIONAL_OR_KEYWORD]
    return rows, example
