"""TD(λ) learners, built on the rules of ``training.td_core`` and the schedules of ``training.schedules``.

- ``EligibilityTraceTD``: online TD(λ) with accumulating eligibility traces on any differentiable torch
  value function with K outputs (Tesauro's rule; one trace per output):
      e_k <- γλ e_k + ∇y_k(x_t)          δ_k = r_{t+1} + γ y_k(x_{t+1}) - y_k(x_t)
      w   <- w + α Σ_k δ_k e_k
  applied after every step; at the end of an episode y(x_{t+1}) is replaced by the outcome's head
  targets (so with γ = 1 the only reward is the final result). Torch's own arithmetic on parameter
  tensors; tested equal to ``td_core.online_td_lambda_step`` and to ``tabular_td_lambda``.
- ``tabular_td_lambda``: the same rule for a table of values (one-hot features), a numba kernel calling
  ``td_core.online_td_lambda_step`` (accumulating or replacing traces), used by the 19-state random walk
  experiment.
- ``LambdaReturnTD``: the truncated forward-view λ-return (TDL2048) for sparse linear values (a value is
  the sum of the weights a state activates, as in n-tuple networks), α split over the active weights
  (``schedules.per_feature``), through ``td_core.lambda_return`` and ``td_core.sparse_td_step``;
  ``lambda_returns`` is the plain definition (a weighted sum of n-step returns) it is tested against.
"""
from __future__ import annotations

from typing import Any

import numpy as np
from numba import njit

from training.schedules import Schedule, per_feature
from training.td_core import lambda_return, online_td_lambda_step, sparse_td_step, sparse_value

__all__ = ["EligibilityTraceTD", "LambdaReturnTD", "Schedule", "lambda_returns", "tabular_td_lambda"]


class EligibilityTraceTD:
    """Online TD(λ) with accumulating traces on a torch module with K outputs (see module docstring)."""

    def __init__(self, net, alpha: float | Schedule = 0.1, lam: float = 0.7, gamma: float = 1.0):
        import torch
        self.torch = torch
        self.net = net
        self.schedule = alpha if isinstance(alpha, Schedule) else Schedule(alpha=float(alpha))
        self.lam, self.gamma = float(lam), float(gamma)
        self.params = [p for p in net.parameters() if p.requires_grad]
        self.episodes = 0
        self._traces: list[list[Any]] | None = None
        self._y: Any = None
        self._abs_delta_sum, self._n_delta = 0.0, 0

    @property
    def alpha(self) -> float:
        return self.schedule.at(self.episodes)

    def _value_and_grads(self, x):
        torch = self.torch
        y = self.net(torch.as_tensor(x, dtype=torch.float32).reshape(1, -1)).reshape(-1)
        grads = [torch.autograd.grad(y[k], self.params, retain_graph=k + 1 < y.shape[0]) for k in range(y.shape[0])]
        return y.detach(), grads

    def begin(self, x) -> None:
        """Start an episode at features ``x`` (the first afterstate)."""
        self._y, grads = self._value_and_grads(x)
        self._traces = [[g.clone() for g in gk] for gk in grads]

    def _apply(self, delta) -> None:
        torch = self.torch
        a = self.alpha
        with torch.no_grad():
            for k, trace in enumerate(self._traces):
                d = float(delta[k])
                if d == 0.0:
                    continue
                for p, e in zip(self.params, trace):
                    p.add_(e, alpha=a * d)
        self._abs_delta_sum += float(delta.abs().mean())
        self._n_delta += 1

    def advance(self, x_next, reward: float = 0.0) -> None:
        """Observe the next afterstate: update toward r + γ y(x_next), then extend the traces."""
        torch = self.torch
        with torch.no_grad():
            y_next = self.net(torch.as_tensor(x_next, dtype=torch.float32).reshape(1, -1)).reshape(-1)
        self._apply(reward + self.gamma * y_next - self._y)
        self._y, grads = self._value_and_grads(x_next)
        decay = self.gamma * self.lam
        for trace, gk in zip(self._traces, grads):
            for e, g in zip(trace, gk):
                e.mul_(decay).add_(g)

    def finish(self, targets, reward: float = 0.0) -> None:
        """End the episode: update toward the outcome's head ``targets`` (plus a final reward)."""
        t = self.torch.as_tensor(np.asarray(targets, dtype=np.float32)).reshape(-1)
        self._apply(reward + t - self._y)
        self._traces, self._y = None, None
        self.episodes += 1

    def pop_mean_abs_delta(self) -> float:
        """Mean |δ| since the last call (for progress reports)."""
        m = self._abs_delta_sum / self._n_delta if self._n_delta else 0.0
        self._abs_delta_sum, self._n_delta = 0.0, 0
        return m

    def state_dict(self) -> dict[str, Any]:
        return {"episodes": self.episodes, "lam": self.lam, "gamma": self.gamma,
                "schedule": [self.schedule.alpha, self.schedule.decay, self.schedule.every, self.schedule.minimum]}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self.episodes = int(state["episodes"])
        self.lam, self.gamma = float(state["lam"]), float(state["gamma"])
        a, d, e, m = state["schedule"]
        self.schedule = Schedule(float(a), float(d), int(e), float(m))


@njit(cache=True)
def tabular_td_lambda(values, episodes, lengths, rewards, alpha, lam, gamma, replacing=False):
    """Online tabular TD(λ) over pre-sampled episodes (accumulating traces, or replacing ones).

    ``episodes[i, :lengths[i]+1]`` are the visited state indices of episode i (the last one terminal,
    whose value is taken as 0); ``rewards[i, t]`` is the reward of step t. ``values`` is updated in
    place; returns the values after each episode, shape (n_episodes, n_states). A table is a linear
    value on one-hot features, so each step is ``td_core.online_td_lambda_step`` with a one-hot gradient."""
    n_ep = episodes.shape[0]
    n = values.shape[0]
    history = np.empty((n_ep, n))
    traces = np.zeros((1, n))
    onehot = np.zeros((1, n))
    delta = np.zeros(1)
    for i in range(n_ep):
        traces[:] = 0.0
        for t in range(lengths[i]):
            s, s2 = episodes[i, t], episodes[i, t + 1]
            v2 = 0.0 if t + 1 == lengths[i] else values[s2]
            delta[0] = rewards[i, t] + gamma * v2 - values[s]
            onehot[0, s] = 1.0
            online_td_lambda_step(values, traces, onehot, delta, alpha, gamma * lam, replacing)
            onehot[0, s] = 0.0
        history[i] = values
    return history


def lambda_returns(rewards: np.ndarray, values: np.ndarray, lam: float, gamma: float = 1.0,
                   horizon: int | None = None) -> np.ndarray:
    """Forward-view λ-returns G^λ_t, truncated after ``horizon`` steps (None = to the episode end).

    ``rewards[t]`` follows state t; ``values[t]`` = V(state t) with ``values[T] = 0`` at the end.
    G^λ_t = (1-λ) Σ_{n=1}^{h-1} λ^{n-1} G_t^{(n)} + λ^{h-1} G_t^{(h)}, with h cut at the episode end."""
    T = len(rewards)
    values = np.asarray(values, dtype=np.float64)
    out = np.empty(T)
    for t in range(T):
        h = T - t if horizon is None else min(horizon, T - t)
        g, acc, disc = 0.0, 0.0, 1.0
        for n in range(1, h + 1):
            g += disc * rewards[t + n - 1]
            disc *= gamma
            n_step = g + disc * values[t + n]
            weight = lam ** (n - 1) * ((1.0 - lam) if n < h else 1.0)
            acc += weight * n_step
        out[t] = acc
    return out


class LambdaReturnTD:
    """Truncated forward-view TD(λ) on a weight table (TDL2048 style).

    ``observe(idx, reward)`` is called with the active weight indices of each new afterstate and the
    reward collected on the move into it. Values are recorded when a state is observed; once ``horizon``
    later states are known, the oldest state is moved toward its λ-return over that window,
    ``w[idx] += α / len(idx) · (G^λ − V(idx))`` (each listing of a weight counts); ``finish()`` flushes the rest with a terminal value of 0.
    With λ = 0 and horizon 1 this is afterstate TD(0) (Szubert & Jaśkowski 2014)."""

    def __init__(self, weights: np.ndarray, alpha: float = 0.1, lam: float = 0.5, horizon: int = 5,
                 gamma: float = 1.0):
        if horizon < 1:
            raise ValueError("horizon must be at least 1")
        self.w, self.alpha, self.lam, self.horizon, self.gamma = weights, float(alpha), float(lam), int(horizon), float(gamma)
        self._window: list[tuple[np.ndarray, float]] = []   # (indices, value when observed)
        self._rewards: list[float] = []                     # reward on the move into window[i + 1]

    def value(self, idx: np.ndarray) -> float:
        return float(sparse_value(self.w, idx, 0, len(idx)))

    def observe(self, idx: np.ndarray, reward: float = 0.0) -> None:
        idx = np.asarray(idx, dtype=np.int64)
        if self._window:
            self._rewards.append(float(reward))
        self._window.append((idx, self.value(idx)))
        if len(self._window) > self.horizon:
            self._update_oldest(terminal=False)

    def finish(self, reward: float = 0.0) -> None:
        """The episode ended (``reward`` is collected after the last afterstate, usually 0)."""
        if self._window:
            self._rewards.append(float(reward))
        while self._window:
            self._update_oldest(terminal=True)
        self._rewards.clear()

    def _update_oldest(self, terminal: bool) -> None:
        n = len(self._window)
        steps = n if terminal else n - 1            # rewards known after the oldest state
        values = [v for _, v in self._window[1:n]] + ([0.0] if terminal else [])
        tail = 0.0 if terminal else values[-1]
        target = lambda_return(np.array(self._rewards[:steps], np.float64), np.array(values, np.float64),
                               self.lam, tail, self.gamma)
        idx, _ = self._window.pop(0)
        self._rewards.pop(0)
        sparse_td_step(self.w, idx, 0, len(idx), target, per_feature(self.alpha, len(idx)))
