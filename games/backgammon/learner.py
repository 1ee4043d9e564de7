"""TD-Gammon style learner: online TD(lambda) self-play on a 198-H-5 (or 200-H-5, ``encoder=tesauro200_v2``,
or 211-H-5, ``encoder=tesauro211_v3``) sigmoid MLP, in numba.

Defaults: H = 80 hidden units, lambda = 0.7, alpha = 0.1 decaying.

* lambda = 0.7 was Tesauro's choice for TD-Gammon; lambda = 0 (plain TD(0)) is common in later work
  and learns about as well with far cheaper updates. Both are one parameter away.
* alpha schedule, per game g (0-based, counted over the learner's whole life and saved in
  ``state_dict`` so a resumed run continues the schedule):
  ``alpha(g) = max(alpha_min, alpha0 * 0.5 ** (g / alpha_halflife))`` with alpha0 = 0.1,
  alpha_halflife = 100_000 games and alpha_min = 0.01; alpha is constant within a game.
* Exploration: greedy by default (``epsilon = 0``), as TD-Gammon; the dice supply variety.
* ``mirror``: each update is repeated on the colour-swapped afterstate and target (the net's
  player-0 view makes the two colours separate inputs; the mirror teaches it they are the same game).
* ``start_from``: a model file whose weights the run starts from (e.g. the shipped net), so a new
  schedule can continue an old run; the run's game counter (and so the alpha schedule) starts at 0.

Determinism: ``play_episodes(n, seed)`` plays game i with numba's RNG seeded by
``(seed * 1_000_003 + i) mod 2**32``; it depends only on the weights, the game counter and the seed.
"""
from __future__ import annotations

import math
from typing import Any

import numpy as np

from engine.game import TdplayError
from engine.learner import EpisodeStats

from . import kernels as K
from .encoding import ENCODERS, HEADS, Tesauro198
from .model import load_model, save_model
from .search_targets import mirrored
from .game import INITIAL_BOARD, Backgammon


class BackgammonTDLearner:
    game_name = "backgammon"

    def __init__(self, hidden: int = 80, alpha: float = 0.1, lam: float = 0.7,
                 alpha_halflife: float = 100_000, alpha_min: float = 0.01, epsilon: float = 0.0,
                 init_seed: int = 0, init_scale: float = 0.1, mirror: bool = False,
                 start_from: str = "", encoder: str = Tesauro198.name, target: str = "td",
                 lr: float = 1e-3, batch: int = 128, epochs: int = 1, workers: int = 1,
                 backend: str = "local", ray_address: str = "", trials: int = 36, truncate: int = 6):
        if hidden < 1 or not 0 <= lam <= 1 or alpha <= 0 or not 0 <= epsilon <= 1:
            raise TdplayError("bad learner parameters (need hidden >= 1, alpha > 0, 0 <= lam, epsilon <= 1)")
        if encoder not in ENCODERS:
            raise TdplayError(f"backgammon learner: no encoder {encoder!r}; known: {', '.join(ENCODERS)}")
        self.encoder_name = encoder
        self.encoder = ENCODERS[encoder]()
        if target not in TARGETS:
            raise TdplayError(f"backgammon learner: no target {target!r}; known: {', '.join(TARGETS)}")
        if lr <= 0 or batch < 1 or epochs < 1 or workers < 1 or trials < 1 or truncate < 0:
            raise TdplayError("backgammon learner: lr must be > 0, batch, epochs, workers and trials at least 1, "
                              "truncate at least 0")
        self.trials, self.truncate = int(trials), int(truncate)
        if backend not in ("local", "ray"):
            raise TdplayError(f"backgammon learner: backend must be local or ray, not {backend!r}")
        self.target, self.lr, self.batch, self.epochs, self.workers = target, float(lr), int(batch), int(epochs), int(workers)
        self.backend, self.ray_address = backend, str(ray_address)
        self.hidden, self.alpha0, self.lam = int(hidden), float(alpha), float(lam)
        self.alpha_halflife, self.alpha_min, self.epsilon = float(alpha_halflife), float(alpha_min), float(epsilon)
        self.init_seed, self.init_scale = int(init_seed), float(init_scale)
        rng = np.random.default_rng(init_seed)
        H, D = self.hidden, self.encoder.size
        self.W1 = (rng.uniform(-1, 1, (H, D)) * init_scale).astype(np.float32)
        self.b1 = np.zeros(H, np.float32)
        self.W2 = (rng.uniform(-1, 1, (len(HEADS), H)) * init_scale).astype(np.float32)
        self.b2 = np.zeros(len(HEADS), np.float32)
        self.mirror, self.start_from = bool(mirror), str(start_from)
        if self.start_from:
            W1, b1, W2, b2, info = load_model(self.start_from)
            if W1.shape != self.W1.shape or W2.shape != self.W2.shape:
                raise TdplayError(f"{self.start_from}: net {W1.shape[1]}-{W1.shape[0]}-{W2.shape[0]} does not match "
                                  f"this learner's {D}-{H}-{len(HEADS)} (the file's net needs "
                                  f"--set encoder={info.get('encoder')} --set hidden={W1.shape[0]})")
            self.W1, self.b1, self.W2, self.b2 = (np.ascontiguousarray(a, np.float32) for a in (W1, b1, W2, b2))
        self.games = 0
        self._fit = None
        if self.target != "td":
            from .search_targets import SearchTargetFit
            self._fit = SearchTargetFit(H, D, self.lr, self.batch, self.epochs, self.workers, self.backend,
                                        self.ray_address, self.target, self.trials, self.truncate)
        self._start = np.frombuffer(INITIAL_BOARD, np.int8).reshape(2, 25).copy()

    def alpha(self, game_index: int | None = None) -> float:
        g = self.games if game_index is None else game_index
        if self.alpha_halflife <= 0:           # no decay, as the checkers learner reads 0
            return self.alpha0
        return max(self.alpha_min, self.alpha0 * 0.5 ** (g / self.alpha_halflife))

    def config(self) -> dict[str, Any]:
        return {"game": self.game_name, "encoder": self.encoder_name, "hidden": self.hidden,
                "heads": list(HEADS), "alpha": self.alpha0, "alpha_halflife": self.alpha_halflife,
                "alpha_min": self.alpha_min, "lam": self.lam, "epsilon": self.epsilon,
                "init_seed": self.init_seed, "init_scale": self.init_scale, "mirror": self.mirror,
                "start_from": self.start_from, "target": self.target, "lr": self.lr, "batch": self.batch,
                "epochs": self.epochs, "workers": self.workers, "backend": self.backend,
                "trials": self.trials, "truncate": self.truncate}

    def play_episodes(self, n: int, seed: int) -> EpisodeStats:
        if self._fit is not None:
            return self._play_backup(n, seed)
        returns = np.zeros(n, np.float64)
        lengths = np.zeros(n, np.int64)
        tot, upd = 0.0, 0
        for i in range(n):
            s = (int(seed) * 1_000_003 + i) % (2 ** 32)
            pts, ln, d, u = K.selfplay_td_game(self.W1, self.b1, self.W2, self.b2, self.alpha(),
                                               self.lam, self.epsilon, s, self._start, self.mirror)
            returns[i], lengths[i] = pts, ln
            tot += d
            upd += u
            self.games += 1
        absr = np.abs(returns)
        extra = {"gammon_rate": float(np.mean(absr >= 2)) if n else 0.0,
                 "backgammon_rate": float(np.mean(absr >= 3)) if n else 0.0,
                 "alpha": self.alpha()}
        return EpisodeStats(returns=returns, lengths=lengths,
                            td_error=tot / max(1, upd * len(HEADS)), extra=extra)

    def _play_backup(self, n: int, seed: int) -> EpisodeStats:
        """target=backup2 / rollout: n self-play games' afterstates, their search targets under the
        current net, one fit of the net to them (``search_targets``)."""
        import time
        W = (self.W1, self.b1, self.W2, self.b2)
        t0 = time.perf_counter()
        boards, movers, returns, lengths = self._fit.positions(W, n, seed, self.epsilon, self._start)
        t1 = time.perf_counter()
        seeds = np.random.default_rng([int(seed), self.games, 1]).integers(2 ** 31, size=len(movers))
        heads = self._fit.targets(W, boards, movers, seeds)
        t2 = time.perf_counter()
        if self.mirror:
            mb, mm, mh = mirrored(boards, movers, heads)
            boards, movers, heads = np.concatenate([boards, mb]), np.concatenate([movers, mm]), np.concatenate([heads, mh])
        X = np.empty((len(boards), self.encoder.size), np.float32)
        K.encode_batch(boards, (1 - movers).astype(np.int8), X)
        before, after = self._fit.fit(W, X, heads, np.random.default_rng([int(seed), self.games]))
        self.games += n
        absr = np.abs(returns)
        extra = {"gammon_rate": float(np.mean(absr >= 2)) if n else 0.0,
                 "backgammon_rate": float(np.mean(absr >= 3)) if n else 0.0,
                 "positions": int(len(movers) // (2 if self.mirror else 1)),
                 "targets_per_s": float((len(movers) // (2 if self.mirror else 1)) / max(t2 - t1, 1e-9)),
                 "fit_error_after": after}
        return EpisodeStats(returns=returns, lengths=lengths, td_error=before, extra=extra)

    def state_dict(self) -> dict[str, Any]:
        return {"W1": self.W1.copy(), "b1": self.b1.copy(), "W2": self.W2.copy(), "b2": self.b2.copy(),
                "games": int(self.games), "config": self.config(),
                "optimizer": self._fit.state_dict() if self._fit is not None else None}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        cfg = state.get("config", {})
        if cfg.get("encoder", Tesauro198.name) != self.encoder_name:
            raise TdplayError(f"checkpoint encoder {cfg.get('encoder')!r} != {self.encoder_name!r} "
                              "(set encoder= as the run that wrote it)")
        W1 = np.asarray(state["W1"], np.float32)
        if W1.shape != self.W1.shape:
            raise TdplayError(f"checkpoint hidden size {W1.shape[0]} != {self.hidden}")
        self.W1 = np.ascontiguousarray(W1)
        self.b1 = np.ascontiguousarray(np.asarray(state["b1"], np.float32))
        self.W2 = np.ascontiguousarray(np.asarray(state["W2"], np.float32))
        self.b2 = np.ascontiguousarray(np.asarray(state["b2"], np.float32))
        self.games = int(state["games"])
        if self._fit is not None:
            self._fit.load_state_dict(state.get("optimizer"))

    def close(self, now: bool = False) -> None:
        """Stop the target workers of ``target=backup|rollout`` (the trainer calls it when a run ends)."""
        if self._fit is not None:
            self._fit.close(now)

    def make_agent(self):
        """The learner's current net as a 1-ply agent: the engine's one greedy path,
        ``SearchAgent(game, Greedy(game, make_evaluator(encoder, NumbaMLP(weights))))``."""
        from engine.agents import SearchAgent
        from engine.search import Greedy
        from engine.value import NumbaMLP, make_evaluator

        game = Backgammon()
        net = NumbaMLP([self.encoder.size, self.hidden, len(HEADS)], "sigmoid", "sigmoid",
                       [self.W1, self.b1, self.W2, self.b2])
        return SearchAgent(game, Greedy(game, make_evaluator(self.encoder, net)), name="td-greedy")

    def save_model(self, path: str) -> None:
        save_model(path, self.W1, self.b1, self.W2, self.b2,
                   extra={"games": int(self.games), "config": self.config()})


TARGETS = ("td", "backup2", "rollout")


TRAIN_DEFAULTS = {"games": 1_000_000, "chunk": 500, "checkpoint_every": 10_000, "eval_every": 50_000,
                  "eval_games": 1_000, "eval_opponent": "pubeval"}


def make_learner(game: Backgammon, **settings: str) -> tuple[BackgammonTDLearner, dict[str, Any]]:
    """``tdplay train backgammon`` entry point: the learner with ``--set`` overrides, and run defaults.

    Settings (``--set KEY=VALUE``; the keyword arguments of ``BackgammonTDLearner``):
        hidden: hidden units of the 198-H-5 (or 200-H-5, 211-H-5) sigmoid net
        alpha: initial step size; it halves every alpha_halflife games down to alpha_min
        lam: trace decay lambda of online TD(lambda) (0: the trace-free TD(0) step, about 1.4x faster)
        alpha_halflife: games over which the step size halves (0: constant)
        alpha_min: the floor of the step-size schedule
        epsilon: probability of a random play in self-play (0: greedy, as TD-Gammon)
        init_seed: seed of the initial random weights
        init_scale: the initial weights are uniform in [-init_scale, init_scale]
        mirror: repeat every update on the colour-swapped position and target
        start_from: a model file whose weights the run starts from (with a new step-size schedule)
        encoder: tesauro198_v1 (TD-Gammon's 198 inputs), tesauro200_v2 (two backgammon flags and consistent heads) or tesauro211_v3 (v2 and 11 hand-made features: pips, contact, shots, prime, home points, back checkers)
        target: td (online TD towards the next position's value), backup2 (fit each position's 2-ply backup) or rollout (fit its truncated rollout)
        lr: Adam's step size of the search-target fit (backup2, rollout)
        batch: positions per minibatch of the search-target fit
        epochs: passes over each chunk's positions in the search-target fit
        workers: processes (or Ray tasks) that compute the search targets (the same targets for any number)
        backend: local (worker processes) or ray (Ray tasks; the targets are the same)
        ray_address: the Ray cluster to use with backend=ray (empty: start a local one)
        trials: games per position of a rollout target (the 36 first rolls rotated)
        truncate: plays of each rollout game before the net values it

    example: tdplay train backgammon --games 20000 --set lam=0 --out runs/bg-td0 --eval-every 5000
    """
    from engine.params import coerce_settings
    return BackgammonTDLearner(**coerce_settings(BackgammonTDLearner, settings)), dict(TRAIN_DEFAULTS)
