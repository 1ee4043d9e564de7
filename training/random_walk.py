"""The textbook check of the TD(λ) core: online TD(λ) on the 19-state random walk.

Sutton & Barto (2nd ed.), Figure 12.6 / Example 7.1 setting: values start at 0, rewards -1/+1 at the
ends, γ = 1, RMS error over the 19 states at the end of each episode, averaged over the first 10
episodes and 100 runs, for λ in {0, .4, .8, .9, .95, .975, .99, 1} over a grid of α. Intermediate λ
is best. Every (λ, α) pair sees the same 100×10 sampled episodes (common random numbers).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from engine.game import TERMINAL, Game
from engine.registry import load_game
from training.td import tabular_td_lambda

LAMBDAS = (0.0, 0.4, 0.8, 0.9, 0.95, 0.975, 0.99, 1.0)
DIVERGED = 10.0
ALPHAS = (0.005, 0.01) + tuple(np.round(np.arange(0.02, 1.0001, 0.02), 4))


@dataclass
class RandomWalkResult:
    lambdas: tuple[float, ...]
    alphas: tuple[float, ...]
    errors: np.ndarray            # (len(lambdas), len(alphas)) mean RMS error
    best_alpha: np.ndarray        # per λ
    best_error: np.ndarray        # per λ

    def table(self) -> str:
        rows = [f"{'lambda':>7} {'best alpha':>10} {'RMS error':>10}"]
        rows += [f"{lam:>7g} {a:>10.2f} {e:>10.4f}"
                 for lam, a, e in zip(self.lambdas, self.best_alpha, self.best_error)]
        return "\n".join(rows)


def sample_episodes(game: Game, n: int, rng: np.random.Generator):
    """Episodes as padded arrays of state indices (1..19 mapped to rows 0..18 of the value table)."""
    walks = []
    for _ in range(n):
        s = game.new_initial_state(rng)
        path = [s]
        while game.current_player(s) != TERMINAL:
            s = game.sample_chance(s, rng)
            path.append(s)
        walks.append(path)
    longest = max(len(w) for w in walks)
    states = np.zeros((n, longest), dtype=np.int64)
    rewards = np.zeros((n, longest), dtype=np.float64)
    lengths = np.empty(n, dtype=np.int64)
    for i, w in enumerate(walks):
        lengths[i] = len(w) - 1
        states[i, :len(w)] = [max(0, min(game.n_states - 1, x - 1)) for x in w]
        rewards[i, len(w) - 2] = game.outcome(w[-1]).returns[0]
    return states, lengths, rewards


def run(runs: int = 100, episodes: int = 10, lambdas=LAMBDAS, alphas=ALPHAS, seed: int = 0) -> RandomWalkResult:
    game = load_game("random_walk", n_states=19)   # the registered game (games.random_walk)
    truth = game.true_values()
    rng = np.random.default_rng(seed)
    samples = [sample_episodes(game, episodes, rng) for _ in range(runs)]
    errors = np.zeros((len(lambdas), len(alphas)))
    for i, lam in enumerate(lambdas):
        for j, alpha in enumerate(alphas):
            total = 0.0
            for states, lengths, rewards in samples:
                v = np.zeros(game.n_states)
                hist = tabular_td_lambda(v, states, lengths, rewards, float(alpha), float(lam), 1.0)
                with np.errstate(over="ignore", invalid="ignore"):
                    rms = np.sqrt(np.mean((hist - truth) ** 2, axis=1))
                # a diverging run (large α with λ near 1) counts as error DIVERGED, never as NaN
                total += float(np.mean(np.where(np.isfinite(rms), np.minimum(rms, DIVERGED), DIVERGED)))
            errors[i, j] = total / runs
    best = np.argmin(errors, axis=1)
    return RandomWalkResult(tuple(lambdas), tuple(alphas), errors, np.array(alphas)[best],
                            errors[np.arange(len(lambdas)), best])


def plot(result: RandomWalkResult, path: str) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(7, 5))
    for lam, row in zip(result.lambdas, result.errors):
        ax.plot(result.alphas, row, label=f"λ={lam:g}")
    ax.set_ylim(0.2, 0.56)
    ax.set_xlabel("α")
    ax.set_ylabel("RMS error (mean over first episodes and runs)")
    ax.set_title("Online TD(λ) on the 19-state random walk")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
