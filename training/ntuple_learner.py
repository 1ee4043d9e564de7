"""The general n-tuple TD learner for deterministic board games with afterstates.

A game describes itself with an ``engine.ntuple.NTupleBoard`` (cells in the side-to-move view, its
symmetries, and a numba ``expand`` kernel for the legal afterstates of a position) and names this
module's ``make_learner`` in its plugins::

    plugins = {"learner": "training.ntuple_learner:make_learner",
               "ntuple_board": "games.<name>.learner:BOARD"}

so the game imports only the engine. Every self-play episode runs in one numba kernel
(``selfplay_kernel``) that calls ``expand`` and learns with the rules of ``training.td_core``:

- values are of afterstates in the view of the side to move there; the mover's value of move j is
  ``q_j = r_j + γ·V(a_j)`` (``V = 0`` where the move ends the game, ``r_j`` its result then), with
  ``γ = board.gamma`` (−1: two players alternate in a zero-sum game, so the λ-return is
  ``G_t = r_{t+1} + γ(1−λ)V(a_{t+1}) + γλG_{t+1}`` in a_t's side-to-move view; 1: one player);
- ε-greedy: with probability ``epsilon`` a uniformly random move, else the best ``q`` (ties to the
  first move); every afterstate played is learned, exploratory or not;
- **TD(0)** (``lam=0``): the previous afterstate moves towards the chosen move's ``q``;
- **TD(λ)** forward (``lam>0``): the truncated λ-return over the next ``horizon`` afterstates
  (``td_core.lambda_return``, values as they were when each was chosen, as in TDL2048), flushed at the
  end of the game;
- **backward TD(λ)** (``backward=True``): the episode is played with the weights fixed, then
  ``td_core.backward_lambda_episode`` updates its afterstates from the last to the first;
- **TC** (``tc=True``): temporal-coherence step sizes (``td_core.sparse_tc_step``; alpha ~ 1.0);
- alpha is the step on V itself: each of the F active weights moves by ``alpha / F`` times the error.

``reference_selfplay`` is the slow twin through the Python ``Game`` protocol (legal moves, afterstate,
outcome and the board's ``encode``), drawing the same random numbers and calling the same td_core
rules from Python; tests check the kernel against it update by update.
"""
from __future__ import annotations

import hashlib
import importlib.util
import inspect
import os
import sys
from typing import Any

import numpy as np
from numba import njit

from engine.files import atomic_write
from engine.game import TERMINAL, TdplayError
from engine.learner import EpisodeStats
from engine.ntuple import NTupleAgent, NTupleBoard, nt_indices_at, save_network, tuples_text
from training.td_core import (backward_lambda_episode, lambda_return, sparse_tc_step, sparse_td_step,
                              sparse_value)


@njit(cache=True, inline="always")
def _step(W, E, A, idx, o, F, target, beta, use_tc):
    if use_tc:
        return sparse_tc_step(W, E, A, idx, o, F, target, beta)
    return sparse_td_step(W, idx, o, F, target, beta)


@njit(cache=True)
def _uniform():
    return np.random.random()


@njit(cache=True)
def _randint(n):
    return np.random.randint(0, n)


@njit(cache=True)
def _seed(seed):
    np.random.seed(seed)


@njit(cache=True, nogil=True)
def selfplay_kernel(expand, W, E, A, L, starts, n, seed, beta, lam, horizon, backward, use_tc, eps, gamma,
                    max_moves, max_len, returns, lengths):
    """``n`` self-play episodes (see the module docstring); ``returns[g]`` the first mover's return
    (Σ_t γ^t r_t), ``lengths[g]`` the moves played. Returns (Σ |TD error|, updates)."""
    np.random.seed(seed)
    F = L[0].shape[0]
    N = starts.shape[1]
    kids = np.zeros((max_moves, N), np.int8)
    krew = np.zeros(max_moves, np.float64)
    kdone = np.zeros(max_moves, np.bool_)
    kidx = np.zeros(max_moves * F, np.int64)
    kval = np.zeros(max_moves, np.float64)
    idx = np.zeros((max_len + 1) * F, np.int64)    # features of afterstate t at idx[t*F:(t+1)*F]
    rs = np.zeros(max_len + 1, np.float64)         # reward of the move into afterstate t (mover's view)
    vs = np.zeros(max_len + 1, np.float64)         # V(afterstate t) when chosen (0 where terminal)
    cur = np.zeros(N, np.int8)
    err = 0.0
    nupd = 0
    h = horizon if lam > 0.0 else 1
    for g in range(n):
        s = 0
        if starts.shape[0] > 1:
            s = np.random.randint(0, starts.shape[0])
        cur[:] = starts[s]
        T = 0          # afterstates chosen so far
        ret0 = 0.0
        sign = 1.0
        over = False
        while not over:
            nk = expand(cur, kids, krew, kdone)
            if nk == 0:            # a terminal position the previous move did not flag: value 0
                rs[T] = 0.0
                vs[T] = 0.0
                over = True
            else:
                for j in range(nk):
                    if kdone[j]:
                        kval[j] = 0.0
                    else:
                        nt_indices_at(L, kids[j], kidx, j * F)
                        kval[j] = sparse_value(W, kidx, j * F, F)
                j = 0
                if eps > 0.0 and np.random.random() < eps:
                    j = np.random.randint(0, nk)
                else:
                    best = -np.inf
                    for k in range(nk):
                        q = krew[k] + gamma * kval[k]
                        if q > best:
                            best = q
                            j = k
                if T >= max_len:
                    raise ValueError("n-tuple learner: a game lasted longer than the board's max_length")
                rs[T] = krew[j]
                vs[T] = kval[j]
                ret0 += sign * krew[j]
                sign *= gamma
                if kdone[j]:
                    over = True
                else:
                    idx[T * F:(T + 1) * F] = kidx[j * F:(j + 1) * F]
                    cur[:] = kids[j]
            # afterstates 0..T-1 are learnable; T is the one just chosen (or the end)
            if not backward:
                u = T - h
                if u >= 0:
                    tail = vs[T]
                    err += _step(W, E, A, idx, u * F, F,
                                 lambda_return(rs[u + 1:T + 1], vs[u + 1:T + 1], lam, tail, gamma), beta, use_tc)
                    nupd += 1
                if over:
                    for u in range(max(T - h + 1, 0), T):
                        err += _step(W, E, A, idx, u * F, F,
                                     lambda_return(rs[u + 1:T + 1], vs[u + 1:T + 1], lam, 0.0, gamma), beta, use_tc)
                        nupd += 1
            if not over:
                T += 1
        moves = T + 1 if nk > 0 else T
        if backward and T > 0:
            err += backward_lambda_episode(W, E, A, idx[:T * F].reshape(T, F), rs[:T], lam, beta, use_tc,
                                           rs[T], gamma)
            nupd += T
        returns[g] = ret0
        lengths[g] = moves
    return err, nupd


_ENTRY_SOURCE = '''"""Generated by training.ntuple_learner.selfplay_entry: selfplay_kernel with {module}.{name} as
its expand, named through its module so that numba caches this kernel (a kernel handed a function by
Python is typed by that object, new in every process, and compiled again each time). Sources: {digest}."""
from numba import njit

import {module} as _board
from training.ntuple_learner import selfplay_kernel


@njit(cache=True, nogil=True)
def entry(W, E, A, L, starts, n, seed, beta, lam, horizon, backward, use_tc, eps, gamma, max_moves, max_len,
          returns, lengths):
    return selfplay_kernel(_board.{name}, W, E, A, L, starts, n, seed, beta, lam, horizon, backward, use_tc,
                           eps, gamma, max_moves, max_len, returns, lengths)
'''
_entries: dict[int, Any] = {}


def selfplay_entry(expand: Any) -> Any:
    """A cached numba entry kernel that runs ``selfplay_kernel`` with ``expand`` fixed (its arguments are
    ``selfplay_kernel``'s without the first), or None where ``expand`` is not a module-level kernel or
    the cache folder cannot be written (the caller then hands ``expand`` over and compiles in each process).

    The entry is a small generated module in the numba cache folder, named by a digest of the sources of
    ``expand``'s module and of this one, so an edit of either gets a new entry and a fresh compile."""
    key = id(expand)
    if key in _entries:
        return _entries[key]
    entry = None
    py_func = getattr(expand, "py_func", None)
    module = sys.modules.get(getattr(py_func, "__module__", None) or "")
    name = getattr(py_func, "__name__", "")
    if module is not None and getattr(module, name, None) is expand:
        try:
            digest = hashlib.sha1()
            for mod in (module, sys.modules[__name__]):
                with open(inspect.getsourcefile(mod) or "", "rb") as f:
                    digest.update(f.read())
            from engine.kernel_cache import active_dir
            folder = os.path.join(active_dir(), "ntuple_entries")
            os.makedirs(folder, exist_ok=True)
            stem = f"{module.__name__.replace('.', '_')}__{name}_{digest.hexdigest()[:12]}"
            path = os.path.join(folder, stem + ".py")
            if not os.path.exists(path):
                with atomic_write(path, "w") as f:
                    f.write(_ENTRY_SOURCE.format(module=module.__name__, name=name, digest=digest.hexdigest()))
            spec = importlib.util.spec_from_file_location(f"_tdplay_ntuple_entry_{stem}", path)
            generated = importlib.util.module_from_spec(spec)
            sys.modules[spec.name] = generated     # numba's cached code finds its module by name
            spec.loader.exec_module(generated)
            entry = generated.entry
        except (OSError, TypeError, ImportError):
            entry = None
    _entries[key] = entry
    return entry


def reference_selfplay(game: Any, board: NTupleBoard, net: Any, E: np.ndarray, A: np.ndarray, n: int, seed: int,
                       alpha: float, lam: float = 0.0, horizon: int = 1, backward: bool = False, tc: bool = False,
                       epsilon: float = 0.0) -> list[float]:
    """``selfplay_kernel`` through the Python Game protocol and ``board.encode``: the same episodes,
    random draws and td_core updates, slow and plain (tests compare the two). Returns the first mover's
    returns."""
    if board.encode is None:
        raise TdplayError("the board has no encode(state) for the Python path")
    W, L = net.kernel_args()
    F = net.num_features
    beta = alpha / F
    gamma = board.gamma
    h = horizon if lam > 0.0 else 1
    starts = board.starts()
    if starts.shape[0] != 1:
        raise TdplayError("the Python path starts from the game's initial state (one start position)")
    _seed(seed)

    def feats(cells):
        out = np.empty(F, np.int64)
        nt_indices_at(L, np.ascontiguousarray(cells, np.int8), out, 0)
        return out

    def step(f, target):
        if tc:
            sparse_tc_step(W, E, A, f, 0, F, target, beta)
        else:
            sparse_td_step(W, f, 0, F, target, beta)

    out = []
    for _ in range(n):
        s = game.new_initial_state(np.random.default_rng(0))
        played = []            # (features or None, reward into it, V when chosen)
        ret0, sign = 0.0, 1.0
        while True:
            if game.current_player(s) == TERMINAL:
                played.append((None, 0.0, 0.0))
                break
            mover = game.current_player(s)
            kids = []
            for m in game.legal_moves(s):
                a = game.afterstate(s, m, check=False)
                if game.current_player(a) == TERMINAL:
                    kids.append((a, None, float(game.outcome(a).returns[mover]), 0.0))
                else:
                    f = feats(board.encode(a))
                    kids.append((a, f, float(game.move_reward(s, m)), sparse_value(W, f, 0, F)))
            if epsilon > 0.0 and _uniform() < epsilon:
                j = _randint(len(kids))
            else:
                j, best = 0, -np.inf
                for k, (_, _, r, v) in enumerate(kids):
                    if r + gamma * v > best:
                        j, best = k, r + gamma * v
            a, f, r, v = kids[j]
            played.append((f, r, v))
            ret0 += sign * r
            sign *= gamma
            T = len(played) - 1
            over = f is None
            rs = np.array([p[1] for p in played])
            vs = np.array([p[2] for p in played])
            if not backward:
                u = T - h
                if u >= 0:
                    step(played[u][0], lambda_return(rs[u + 1:], vs[u + 1:], lam, vs[T], gamma))
                if over:
                    for u in range(max(T - h + 1, 0), T):
                        step(played[u][0], lambda_return(rs[u + 1:], vs[u + 1:], lam, 0.0, gamma))
            if over:
                break
            s = a
        if backward and len(played) > 1:
            T = len(played) - 1
            backward_lambda_episode(W, E, A, np.array([p[0] for p in played[:T]]),
                                    np.array([p[1] for p in played[:T]]), lam, beta, tc, played[T][1], gamma)
        out.append(ret0)
    return out


class NTupleTDLearner:
    """Afterstate TD(0) / TD(λ) (forward or backward) / TC self-play over an n-tuple network, for any
    game that hands over an ``NTupleBoard`` (the ``engine.learner.Learner`` protocol)."""

    model_suffix = ".npz"

    def __init__(self, game: Any, tuples: str = "", alpha: float = 0.01, lam: float = 0.0, horizon: int = 3,
                 backward: bool = False, tc: bool = False, epsilon: float = 0.1, init: float = 0.0, *,
                 board: NTupleBoard | None = None):
        if board is None:
            board = game.ntuple_board()
            if board is None:
                raise TdplayError(f"{game.name} hands no n-tuple board to the n-tuple learner "
                                  "(plugins['ntuple_board'])")
        if not alpha > 0:
            raise TdplayError(f"alpha must be > 0, got {alpha}")
        if not 0.0 <= lam <= 1.0:
            raise TdplayError(f"lam must be in [0, 1], got {lam}")
        if horizon < 1:
            raise TdplayError(f"horizon must be >= 1, got {horizon}")
        if not 0.0 <= epsilon <= 1.0:
            raise TdplayError(f"epsilon must be in [0, 1], got {epsilon}")
        if board.gamma not in (-1.0, 1.0):
            raise TdplayError(f"the board's gamma must be -1 (two players) or 1 (one player), got {board.gamma}")
        self.game, self.board = game, board
        self.game_name = str(game.name)
        self.net = board.network(tuples or None)
        self.tuples = tuples_text(self.net.tuples)
        self.alpha, self.lam, self.horizon = float(alpha), float(lam), int(horizon)
        self.backward, self.tc, self.epsilon, self.init = bool(backward), bool(tc), float(epsilon), float(init)
        if self.init:
            self.net.weights[:] = np.float32(self.init / self.net.num_features)
        shape = self.net.size if self.tc else 1
        self.E = np.zeros(shape, np.float32)
        self.A = np.zeros(shape, np.float32)
        self.episodes = 0
        self.moves = 0

    @property
    def encoder_name(self) -> str:
        """``ntuple_<board name>_<digest of tuples and symmetries>``: checked when a checkpoint loads."""
        d = self.net.describe()
        h = hashlib.sha1(repr((d["tuples"], d["symmetries"], d["n_values"])).encode()).hexdigest()[:10]
        return f"ntuple_{self.board.name}_{h}"

    def config(self) -> dict[str, Any]:
        return {"tuples": self.tuples, "alpha": self.alpha, "lam": self.lam, "horizon": self.horizon,
                "backward": self.backward, "tc": self.tc, "epsilon": self.epsilon, "init": self.init}

    def play_episodes(self, n: int, seed: int) -> EpisodeStats:
        n = int(n)
        returns = np.zeros(n, np.float64)
        lengths = np.zeros(n, np.int64)
        W, L = self.net.kernel_args()
        b = self.board
        args = (W, self.E, self.A, L, b.starts(), n, int(seed) % (2**32), self.alpha / self.net.num_features,
                self.lam, self.horizon, self.backward, self.tc, self.epsilon, float(b.gamma), int(b.max_moves),
                int(b.max_length), returns, lengths)
        entry = selfplay_entry(b.expand)
        err, nupd = entry(*args) if entry is not None else selfplay_kernel(b.expand, *args)
        self.episodes += n
        self.moves += int(lengths.sum())
        extra = {}
        if b.gamma == -1.0 and n:
            extra = {"first_mover_wins": float((returns > 0).mean()), "draws": float((returns == 0).mean())}
        return EpisodeStats(returns=returns, lengths=lengths, td_error=float(err / max(nupd, 1)), extra=extra)

    def state_dict(self) -> dict[str, Any]:
        d: dict[str, Any] = {"weights": self.net.weights, "episodes": self.episodes, "moves": self.moves,
                             "config": self.config(), "encoder": self.encoder_name}
        if self.tc:
            d["tc_E"], d["tc_A"] = self.E, self.A
        return d

    def load_state_dict(self, state: dict[str, Any]) -> None:
        enc = state.get("encoder")
        if enc is not None and enc != self.encoder_name:
            raise TdplayError(f"checkpoint is for features {enc!r}, this learner uses {self.encoder_name!r}")
        w = np.asarray(state["weights"], np.float32)
        if w.shape != self.net.weights.shape:
            raise TdplayError(f"checkpoint weights have shape {w.shape}, expected {self.net.weights.shape}")
        self.net.weights[:] = w
        if self.tc:
            if "tc_E" not in state:
                raise TdplayError("checkpoint has no temporal-coherence accumulators but tc=True")
            self.E[:] = np.asarray(state["tc_E"], np.float32)
            self.A[:] = np.asarray(state["tc_A"], np.float32)
        self.episodes = int(state.get("episodes", 0))
        self.moves = int(state.get("moves", 0))

    def make_agent(self) -> NTupleAgent:
        if self.board.encode is None:
            raise TdplayError(f"{self.game_name}: the n-tuple board has no encode(state), so no agent can play")
        return NTupleAgent(self.net, self.board.encode)

    def save_model(self, path: str) -> None:
        save_network(path, self.net, game=self.game_name, encoder=self.encoder_name, config=self.config(),
                     extra={"episodes": self.episodes, "moves": self.moves})


TRAIN_DEFAULTS = {"games": 100_000, "chunk": 1_000, "checkpoint_every": 10_000, "eval_every": 0,
                  "eval_games": 200, "eval_opponent": "random"}


def make_learner(game: Any, **settings: str) -> tuple[NTupleTDLearner, dict[str, Any]]:
    """``tdplay train GAME`` for a game whose plugins name this factory and an ``ntuple_board``.

    Settings (``--set KEY=VALUE``; the keyword arguments of ``NTupleTDLearner``):
        tuples: a preset of the game's, or cells such as 0,1,2,3 8,9,10,11 (default: the game's tuples)
        alpha: the step on V (with tc=true the meta learning rate, about 1.0)
        lam: lambda (0: TD(0))
        horizon: afterstates in the forward truncated lambda-return's window
        backward: backward TD(lambda): update a finished episode's afterstates from its end
        tc: temporal coherence: every weight gets its own adaptive step size
        epsilon: the probability of a random move in self-play
        init: the value every position starts with

    The game's board may bring its own defaults of these (``NTupleBoard.settings``) and of the run
    (``NTupleBoard.train``); ``--set`` and the command line's options override them.

    example: tdplay train GAME --games 100000 --set lam=0.5 --set backward=true --out runs/ntuple
    """
    from engine.params import coerce_settings
    board = game.ntuple_board()
    run = dict(board.train) if board is not None else {}
    learner = NTupleTDLearner(game, **coerce_settings(NTupleTDLearner, {**_game_defaults(game), **settings}))
    return learner, {**TRAIN_DEFAULTS, **run}


def _game_defaults(game: Any) -> dict[str, Any]:
    """The game's own defaults of the settings (``tdplay train GAME --help`` shows them)."""
    board = game.ntuple_board()
    return dict(board.settings) if board is not None else {}


make_learner.game_defaults = _game_defaults
