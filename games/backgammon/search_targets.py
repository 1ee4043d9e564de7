"""Learning from search instead of from one sampled roll (``--set target=backup2`` or ``target=rollout``
of the backgammon learner): an expert-iteration loop.

Each call plays games of greedy 1-ply self-play with the current net (``kernels.selfplay_positions``,
game i seeded ``(seed * 1_000_003 + i) mod 2**32`` as the TD learner's), takes every afterstate of them,
computes its **2-ply backup** under the same net (``search.backup_heads``: the average over the 21
rolls of the heads of the roller's best reply; the self-play analogue of a rollout target, with the
dice's variance averaged out instead of sampled) — or, with ``target=rollout``, a truncated rollout
(``search.rollout_heads``: ``trials`` games of the net's greedy policy, the 36 first rolls rotated,
``truncate`` plays deep, finished by the net) — and fits the net to those targets by minibatch Adam
on the squared error of the five sigmoid heads, in torch. With ``mirror`` each position is also
fitted colour-swapped. The targets are pure functions of (net, positions), so computing them in
``workers`` processes, or as Ray tasks on a cluster (``backend=ray``), gives exactly the targets of one.
"""
from __future__ import annotations

from concurrent.futures import ProcessPoolExecutor
from typing import Any

import numpy as np

from . import kernels as K

MAX_POSITIONS_PER_GAME = 512


def _no_setup() -> None:
    """The target workers need no set-up: each job carries its weights."""


def _targets_job(kind: str, W: tuple, boards: np.ndarray, movers: np.ndarray, seeds: np.ndarray,
                 trials: int, truncate: int) -> np.ndarray:
    """One worker's share: the targets of its slice of positions."""
    from .search import rollout_targets, two_ply_targets
    if kind == "rollout":
        return rollout_targets(W, boards, movers, seeds, trials, truncate)
    return two_ply_targets(W, boards, movers)


def mirrored(boards: np.ndarray, movers: np.ndarray, heads: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The same positions with the colours swapped: rows exchanged, the other player the mover,
    player-0 heads of the swapped position (win <-> lose, gammons exchanged)."""
    h = np.empty_like(heads)
    h[:, 0] = 1.0 - heads[:, 0]
    h[:, 1], h[:, 2], h[:, 3], h[:, 4] = heads[:, 3], heads[:, 4], heads[:, 1], heads[:, 2]
    return np.ascontiguousarray(boards[:, ::-1]), 1 - movers, h


class SearchTargetFit:
    """The state of the loop that a learner keeps: the torch copy of its net, Adam's moments and the
    worker pool (made on first use, not saved)."""

    def __init__(self, hidden: int, n_inputs: int, lr: float, batch: int, epochs: int, workers: int,
                 backend: str = "local", ray_address: str = "", kind: str = "backup2", trials: int = 36,
                 truncate: int = 6):
        self.kind, self.trials, self.truncate = kind, int(trials), int(truncate)
        self.hidden, self.n_inputs = hidden, n_inputs
        self.lr, self.batch, self.epochs, self.workers = float(lr), int(batch), int(epochs), int(workers)
        self.backend, self.ray_address = backend, ray_address
        self._ray_started = False
        self._net = self._opt = None
        self._pool: ProcessPoolExecutor | None = None
        self._pending_opt: dict | None = None     # Adam's saved moments, applied when the net is made

    # -- the loop ------------------------------------------------------------------------------------
    def positions(self, W: tuple, n_games: int, seed: int, epsilon: float, start: np.ndarray):
        """Afterstates of ``n_games`` self-play games: (boards (m, 2, 25), movers (m,), player-0
        points (n,), plays (n,))."""
        boards = np.zeros((MAX_POSITIONS_PER_GAME, 2, 25), np.int8)
        movers = np.zeros(MAX_POSITIONS_PER_GAME, np.int64)
        all_b, all_m = [], []
        returns = np.zeros(n_games, np.float64)
        lengths = np.zeros(n_games, np.int64)
        for i in range(n_games):
            s = (int(seed) * 1_000_003 + i) % (2 ** 32)
            rec, pts, ln = K.selfplay_positions(*W, epsilon, s, start, boards, movers)
            all_b.append(boards[:rec].copy())
            all_m.append(movers[:rec].copy())
            returns[i], lengths[i] = pts, ln
        return np.concatenate(all_b), np.concatenate(all_m), returns, lengths

    def targets(self, W: tuple, boards: np.ndarray, movers: np.ndarray, seeds: np.ndarray) -> np.ndarray:
        """The targets of the positions (2-ply backups, or truncated rollouts whose dice come from
        each position's seed), split in order over ``workers`` local processes or, with backend
        ray, ``workers`` Ray tasks (on the cluster at ``ray_address``, else a local one)."""
        args = (self.trials, self.truncate)
        if self.backend == "ray":
            return self._ray_targets(W, boards, movers, seeds)
        if self.workers <= 1 or len(boards) < 2 * self.workers:
            return _targets_job(self.kind, W, boards, movers, seeds, *args)
        if self._pool is None:       # the project's worker pool: exits with its parent, Ctrl-C left to it
            from engine.workers import spawn_pool
            self._pool = spawn_pool(self.workers, _no_setup)
        cuts = np.linspace(0, len(boards), self.workers + 1).astype(int)
        jobs = [self._pool.submit(_targets_job, self.kind, W, boards[a:b], movers[a:b], seeds[a:b], *args)
                for a, b in zip(cuts[:-1], cuts[1:])]
        return np.concatenate([j.result() for j in jobs])

    def _ray_targets(self, W: tuple, boards: np.ndarray, movers: np.ndarray, seeds: np.ndarray) -> np.ndarray:
        from engine.game import TdplayError
        try:
            import ray
        except ImportError:
            raise TdplayError("backend=ray needs ray (pip install 'tdplay[ray]')") from None
        if not ray.is_initialized():
            kw: dict[str, Any] = {"include_dashboard": False, "log_to_driver": False}
            if self.ray_address:
                kw["address"] = self.ray_address
            else:
                kw["num_cpus"] = self.workers
            ray.init(**kw)
            self._ray_started = True
        remote = ray.remote(num_cpus=1)(_targets_job)
        cuts = np.linspace(0, len(boards), max(1, self.workers) + 1).astype(int)
        refs = [remote.remote(self.kind, W, boards[a:b], movers[a:b], seeds[a:b], self.trials, self.truncate)
                for a, b in zip(cuts[:-1], cuts[1:]) if b > a]
        return np.concatenate(ray.get(refs))

    def fit(self, W: tuple, X: np.ndarray, Y: np.ndarray, rng: np.random.Generator) -> tuple[float, float]:
        """Minibatch Adam on the squared error of the sigmoid heads; W (numpy, float32) updated in
        place. Returns (mean |error| before, after)."""
        import torch
        net = self._torch_net(W)
        Xt = torch.from_numpy(np.ascontiguousarray(X, np.float32))
        Yt = torch.from_numpy(np.ascontiguousarray(Y, np.float32))
        with torch.no_grad():
            before = float((torch.sigmoid(net(Xt)) - Yt).abs().mean())
        for _ in range(self.epochs):
            order = torch.from_numpy(rng.permutation(len(X)))
            for a in range(0, len(X), self.batch):
                idx = order[a:a + self.batch]
                loss = ((torch.sigmoid(net(Xt[idx])) - Yt[idx]) ** 2).sum(dim=1).mean()
                self._opt.zero_grad()
                loss.backward()
                self._opt.step()
        with torch.no_grad():
            after = float((torch.sigmoid(net(Xt)) - Yt).abs().mean())
            W1, b1, W2, b2 = W
            W1[:] = net[0].weight.numpy()
            b1[:] = net[0].bias.numpy()
            W2[:] = net[2].weight.numpy()
            b2[:] = net[2].bias.numpy()
        return before, after

    def _torch_net(self, W: tuple):
        """The torch copy of the weights (made once, then kept in step with W), and its Adam."""
        import torch
        if self._net is None:
            self._net = torch.nn.Sequential(torch.nn.Linear(self.n_inputs, self.hidden), torch.nn.Sigmoid(),
                                            torch.nn.Linear(self.hidden, K.N_HEADS))
            self._opt = torch.optim.Adam(self._net.parameters(), lr=self.lr)
            if self._pending_opt is not None:
                self._opt.load_state_dict(self._pending_opt)
                self._pending_opt = None
        with torch.no_grad():
            for p, w in zip(self._net.parameters(), W):
                p.copy_(torch.from_numpy(np.asarray(w, np.float32)))
        return self._net

    # -- checkpoints ---------------------------------------------------------------------------------
    def state_dict(self) -> dict[str, Any] | None:
        """A copy of Adam's state (its live tensors go on changing)."""
        import copy
        if self._opt is None:
            return copy.deepcopy(self._pending_opt)
        return copy.deepcopy(self._opt.state_dict())

    def load_state_dict(self, state: dict[str, Any] | None) -> None:
        self._net = self._opt = None
        self._pending_opt = state

    def close(self, now: bool = False) -> None:
        if self._pool is not None:
            from engine.workers import close_pool
            close_pool(self._pool, now)
            self._pool = None
        if self._ray_started:
            import ray
            ray.shutdown()
            self._ray_started = False
