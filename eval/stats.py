"""Tournament statistics: confidence intervals, Elo, Bradley–Terry ratings with bootstrap intervals,
and the SPRT.

Conventions
-----------
- A *score* is a fraction of the points available: win 1, draw ½, loss 0.
- Elo differences are logistic: ``E = 1 / (1 + 10^(-d/400))``.
- The SPRT is the generalised SPRT of engine-testing frameworks (Fishtest, cutechess): the log
  likelihood ratio of H1 (Elo difference ``elo1``) against H0 (``elo0``) under a normal
  approximation of the per-trial score, ``LLR = n (s1 - s0) (2 x̄ - s0 - s1) / (2 σ²)``, with
  ``x̄`` and ``σ²`` the sample mean and (biased) variance of the trial scores. A trial is one game
  (trinomial W/D/L counts) or, for colour-swapped pairs, the mean of a pair (pentanomial counts).
  H1 is accepted when ``LLR ≥ ln((1-β)/α)``, H0 when ``LLR ≤ ln(β/(1-α))``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Sequence

import numpy as np


def score_from_elo(d: float) -> float:
    """Expected score of a player ``d`` Elo stronger."""
    return 1.0 / (1.0 + 10.0 ** (-d / 400.0))


def elo_from_score(s: float) -> float:
    """Elo difference that gives the expected score ``s`` (±inf at 0 and 1)."""
    if s <= 0.0:
        return -math.inf
    if s >= 1.0:
        return math.inf
    return -400.0 * math.log10(1.0 / s - 1.0)


# --- confidence intervals ---------------------------------------------------------------------------

def wilson_interval(successes: float, n: int, z: float = 1.96) -> tuple[float, float]:
    """Wilson score interval for a proportion (draws may count half)."""
    if n == 0:
        return (0.0, 1.0)
    p = successes / n
    den = 1 + z * z / n
    centre = (p + z * z / (2 * n)) / den
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / den
    return (max(0.0, centre - half), min(1.0, centre + half))


def mean_ci(x: Sequence[float], z: float = 1.96) -> tuple[float, float]:
    """Mean and the half-width of its normal-approximation confidence interval."""
    a = np.asarray(x, dtype=np.float64)
    if a.size == 0:
        return (float("nan"), float("nan"))
    if a.size == 1:
        return (float(a[0]), float("inf"))
    return (float(a.mean()), float(z * a.std(ddof=1) / math.sqrt(a.size)))


# --- Bradley–Terry ---------------------------------------------------------------------------------

def _strongly_connected(wins: np.ndarray) -> bool:
    """Is every agent reachable from every other along 'scored something against' edges?"""
    n = len(wins)
    if n <= 1:
        return True
    for adj in (wins > 0, (wins > 0).T):
        seen, todo = {0}, [0]
        while todo:
            i = todo.pop()
            for j in np.nonzero(adj[i])[0]:
                if int(j) not in seen:
                    seen.add(int(j))
                    todo.append(int(j))
        if len(seen) < n:
            return False
    return True


def fit_bradley_terry(wins: np.ndarray, games: np.ndarray, anchor: int = 0, prior: float | None = None,
                      iters: int = 10_000, tol: float = 1e-10) -> np.ndarray:
    """Elo ratings (agent ``anchor`` at 0) maximising the Bradley–Terry likelihood.

    ``wins[i, j]`` is i's score against j (draws count ½), ``games[i, j]`` the games between them
    (symmetric). Fitted with Hunter's MM iteration ``γ_i ← W_i / Σ_j n_ij / (γ_i + γ_j)``.
    ``prior`` adds that many virtual drawn games to every pair that played (it keeps ratings finite
    when some agent won or lost everything); ``None`` adds one only when the MLE would be infinite.
    """
    w = np.asarray(wins, dtype=np.float64).copy()
    n = np.asarray(games, dtype=np.float64).copy()
    k = len(w)
    if k == 1:
        return np.zeros(1)
    if prior is None:
        prior = 0.0 if _strongly_connected(w) else 1.0
    if prior:
        played = n > 0
        w = w + 0.5 * prior * played
        n = n + prior * played
    total = w.sum(axis=1)
    gamma = np.ones(k)
    for _ in range(iters):
        denom = (n / (gamma[:, None] + gamma[None, :])).sum(axis=1)
        new = np.where(denom > 0, total / np.where(denom > 0, denom, 1.0), gamma)
        new = np.maximum(new, 1e-300)
        new /= math.exp(np.mean(np.log(new)))
        if np.max(np.abs(np.log(new) - np.log(gamma))) < tol:
            gamma = new
            break
        gamma = new
    r = 400.0 * np.log10(gamma)
    return r - r[anchor]


@dataclass
class Ratings:
    names: list[str]
    elo: np.ndarray                 # anchored at names[anchor] = 0
    lo: np.ndarray                  # bootstrap 2.5 % / 97.5 % quantiles
    hi: np.ndarray
    anchor: int = 0
    samples: int = 0
    games: list[int] = field(default_factory=list)

    def rows(self) -> list[tuple[str, float, float, float, int]]:
        order = sorted(range(len(self.names)), key=lambda i: -self.elo[i])
        return [(self.names[i], float(self.elo[i]), float(self.lo[i]), float(self.hi[i]),
                 self.games[i] if self.games else 0) for i in order]


def pair_table(k: int, units: dict[tuple[int, int], Sequence[tuple[float, int]]]) -> tuple[np.ndarray, np.ndarray]:
    """(wins, games) matrices from per-pair lists of (score of i, games) units."""
    w = np.zeros((k, k))
    n = np.zeros((k, k))
    for (i, j), us in units.items():
        s = sum(u[0] for u in us)
        g = sum(u[1] for u in us)
        w[i, j] += s
        w[j, i] += g - s
        n[i, j] += g
        n[j, i] += g
    return w, n


def bootstrap_ratings(names: list[str], units: dict[tuple[int, int], Sequence[tuple[float, int]]],
                      anchor: int = 0, samples: int = 200, seed: int = 0, level: float = 0.95) -> Ratings:
    """Bradley–Terry Elo ratings with bootstrap intervals.

    ``units[(i, j)]`` lists the independent units of the match between agents i and j as
    ``(score of i, games)`` — single games, or colour-swapped / chance-paired pairs of games. The
    bootstrap resamples units within every match, refits, and takes the quantiles."""
    k = len(names)
    w, n = pair_table(k, units)
    elo = fit_bradley_terry(w, n, anchor)
    rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(0xB007,)))
    arrays = {key: np.asarray(us, dtype=np.float64).reshape(-1, 2) for key, us in units.items() if len(us)}
    draws = np.empty((samples, k))
    for b in range(samples):
        wb = np.zeros((k, k))
        for (i, j), a in arrays.items():
            pick = a[rng.integers(len(a), size=len(a))]
            s, g = pick[:, 0].sum(), pick[:, 1].sum()
            wb[i, j] += s
            wb[j, i] += g - s
        draws[b] = fit_bradley_terry(wb, n, anchor, prior=None, iters=2000, tol=1e-8)
    q = (1.0 - level) / 2.0
    lo = np.quantile(draws, q, axis=0) if samples else elo.copy()
    hi = np.quantile(draws, 1.0 - q, axis=0) if samples else elo.copy()
    return Ratings(list(names), elo, lo, hi, anchor, samples, [int(x) for x in n.sum(axis=1)])


# --- SPRT -------------------------------------------------------------------------------------------

def sprt_bounds(alpha: float = 0.05, beta: float = 0.05) -> tuple[float, float]:
    """(lower, upper) LLR bounds: accept H0 at or below ``ln(β/(1-α))``, H1 at or above ``ln((1-β)/α)``."""
    return math.log(beta / (1.0 - alpha)), math.log((1.0 - beta) / alpha)


def llr_normal(n: float, mean: float, var: float, elo0: float, elo1: float) -> float:
    """GSPRT log-likelihood ratio for ``n`` trials of mean score ``mean`` and variance ``var``."""
    if n <= 0 or var <= 0:
        return 0.0
    s0, s1 = score_from_elo(elo0), score_from_elo(elo1)
    return n * (s1 - s0) * (2.0 * mean - s0 - s1) / (2.0 * var)


def llr_trinomial(wins: int, draws: int, losses: int, elo0: float, elo1: float) -> float:
    """LLR from game counts (each game one trial scoring 1, ½ or 0)."""
    n = wins + draws + losses
    if n == 0:
        return 0.0
    mean = (wins + 0.5 * draws) / n
    var = (wins + 0.25 * draws) / n - mean * mean
    if var <= 0:
        return _degenerate(n, mean, elo0, elo1)
    return llr_normal(n, mean, var, elo0, elo1)


def llr_pentanomial(counts: Sequence[int], elo0: float, elo1: float) -> float:
    """LLR from pair counts: ``counts[k]`` = pairs in which the tested agent scored ``k/2`` of 2 games."""
    c = np.asarray(counts, dtype=np.float64)
    n = c.sum()
    if n == 0:
        return 0.0
    x = np.arange(5) / 4.0          # pair mean score 0, ¼, ½, ¾, 1
    mean = float((c * x).sum() / n)
    var = float((c * x * x).sum() / n - mean * mean)
    if var <= 0:
        return _degenerate(n, mean, elo0, elo1)
    return llr_normal(n, mean, var, elo0, elo1)


def _degenerate(n: float, mean: float, elo0: float, elo1: float) -> float:
    # all trials identical: regularise the variance as if one trial in n had scored the other way
    # (keeps the LLR finite and of the right sign until real variation appears)
    var = max(1e-3, 0.25 / max(n, 1.0))
    return llr_normal(n, mean, var, elo0, elo1)


@dataclass
class SPRT:
    """Sequential test of H0: Elo difference = elo0 against H1: = elo1 on colour-swapped pairs."""

    elo0: float
    elo1: float
    alpha: float = 0.05
    beta: float = 0.05
    pentanomial: list[int] = field(default_factory=lambda: [0] * 5)
    wdl: list[int] = field(default_factory=lambda: [0, 0, 0])

    @property
    def bounds(self) -> tuple[float, float]:
        return sprt_bounds(self.alpha, self.beta)

    def add_pair(self, score_a: float, score_b: float) -> None:
        """Add a pair of games; each score is the tested agent's 1, ½ or 0."""
        for s in (score_a, score_b):
            self.wdl[0 if s == 1.0 else 1 if s == 0.5 else 2] += 1
        self.pentanomial[int(round(2 * (score_a + score_b)))] += 1

    @property
    def llr(self) -> float:
        return llr_pentanomial(self.pentanomial, self.elo0, self.elo1)

    @property
    def decision(self) -> str | None:
        lo, hi = self.bounds
        v = self.llr
        if v >= hi:
            return "H1"
        if v <= lo:
            return "H0"
        return None

    def line(self) -> str:
        lo, hi = self.bounds
        w, d, l = self.wdl
        return (f"SPRT elo0={self.elo0:g} elo1={self.elo1:g}: LLR {self.llr:+.3f} [{lo:.3f}, {hi:.3f}] "
                f"after {sum(self.pentanomial)} pairs (+{w} ={d} -{l}) pentanomial {self.pentanomial}")
