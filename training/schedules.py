"""The step-size schedules, each written once.

A learner's step size is a function of how many episodes (games) it has learned from, ``t``, counted
over its whole life so that a resumed run continues the schedule. Within an episode α is constant.

- ``constant``:        ``α_t = α0``
- ``halflife``:        ``α_t = max(floor, α0 · 0.5^(t / halflife))``; ``halflife <= 0`` means constant
                       (the step halves every ``halflife`` episodes; the floor 0 means none)
- ``exponential``:     ``α_t = max(floor, α0 · decay^(t / every))`` (the same curve written with a
                       decay factor per ``every`` episodes; ``decay = 0.5, every = h`` is ``halflife(h)``)
- ``per_feature``:     ``β = α / F`` for a value that sums F active weights (TDL2048's convention: each
                       active weight takes β·δ so that V itself moves by α·δ)

Temporal coherence, which gives every weight its own adaptive rate, is a rule of its own
(``training.td_core.sparse_tc_step``): α then acts as the meta step size.
"""
from __future__ import annotations

from dataclasses import dataclass


def constant(alpha0: float, episodes: int = 0) -> float:
    """``α0`` whatever the episode count."""
    return float(alpha0)


def halflife(alpha0: float, episodes: int, halflife_episodes: float, floor: float = 0.0) -> float:
    """``max(floor, α0 · 0.5^(episodes / halflife))``; a halflife of 0 or less keeps α0."""
    if halflife_episodes <= 0:
        return max(float(floor), float(alpha0))
    return max(float(floor), float(alpha0) * 0.5 ** (episodes / halflife_episodes))


def exponential(alpha0: float, episodes: int, decay: float = 1.0, every: int = 1, floor: float = 0.0) -> float:
    """``max(floor, α0 · decay^(episodes / every))``."""
    return max(float(floor), float(alpha0) * float(decay) ** (episodes / max(1, int(every))))


def per_feature(alpha: float, n_features: int) -> float:
    """The step size of each of ``n_features`` active weights when V must move by ``alpha·δ``."""
    return float(alpha) / int(n_features)


@dataclass
class Schedule:
    """Step size α_t = alpha * decay^(t / every), floored at ``minimum`` (t = episodes seen): ``exponential``."""

    alpha: float = 0.1
    decay: float = 1.0
    every: int = 1
    minimum: float = 0.0

    def at(self, episode: int) -> float:
        return exponential(self.alpha, episode, self.decay, self.every, self.minimum)
