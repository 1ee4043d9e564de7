"""Search on any value function: Greedy (1-ply), Expectimax (chance nodes) and AlphaBeta (negamax).

Ply convention, stated once for the whole project: **1-ply = greedy over afterstates** (TD-Gammon's
1-ply, gnubg's 0-ply). Each further ply adds one (chance, reply) layer: 2-ply backgammon averages
the opponent's best 1-ply reply over the 21 rolls; 2-ply 2048 averages our best next slide over the
tile spawns; depth-N alpha-beta looks N moves ahead.

An evaluator is any callable ``evaluate(states) -> np.ndarray`` giving, for a batch of
non-terminal states, the *return still to come for player 0* (see engine.game). Search never imports
torch; it hands the evaluator whole batches (all afterstates of a node, all leaves of a layer) and
converts player-0 values to the mover's view only in ``for_player``.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any, Callable, Hashable, Sequence

import numpy as np

from engine.game import CHANCE, TERMINAL, Game, Move, State, TdplayError

Evaluator = Callable[[Sequence[State]], np.ndarray]


_DEPTH_UNSET = -1   # Limits' depth when the caller gave none


@dataclass(frozen=True)
class Limits:
    """Search limits; ``None`` means unlimited. Iterative deepening stops at whichever comes first.

    A depth not given is 1 when neither ``nodes`` nor ``time`` is given either, and unlimited when one
    is: ``Limits(time=0.1)`` deepens until its time is up, as a user who names only a time means (it
    used to search one ply)."""

    depth: int | None = _DEPTH_UNSET
    nodes: int | None = None
    time: float | None = None  # seconds

    def __post_init__(self) -> None:
        if self.depth == _DEPTH_UNSET:
            object.__setattr__(self, "depth", None if self.nodes is not None or self.time is not None else 1)


@dataclass
class SearchResult:
    """What every search returns, the generic ones here and each game's fast search alike."""

    move: Move
    value: float                     # the chosen move's value from the mover's view
    nodes: int                       # states evaluated or expanded
    scores: list[tuple[Move, float]] = field(default_factory=list)  # root moves, best first, mover's view
    pv: list[Move] = field(default_factory=list)
    depth: int = 1                   # the deepest completed iteration
    info: dict[str, Any] = field(default_factory=dict)  # search-specific extras, documented by each search


def for_player(game: Game, player: int, values: np.ndarray | float) -> Any:
    """The one place where player-0 values become the mover's values (zero-sum for two players)."""
    if game.num_players == 2 and player == 1:
        return -values
    return values


def terminal_value(game: Game, s: State) -> float:
    """Return still to come at a terminal state, player-0 view.

    Two-player games pay their result at the end (``Outcome.returns[0]``); one-player games pay their
    return move by move (``move_reward``), so nothing is left to come at the end."""
    if game.num_players == 1:
        return 0.0
    return float(game.outcome(s).returns[0])


class _Budget(Exception):
    """Raised inside a search when a node or time limit is reached mid-iteration."""


class Search:
    """Common machinery: limits, node counting and the batched evaluation of afterstates.

    The shape every search has, here and in the games' fast searches: built from an evaluator (or
    a net) and ``Limits``; ``search(state) -> SearchResult``; ``reset()`` between games."""

    def __init__(self, game: Game, evaluate: Evaluator, limits: Limits = Limits()):
        self.game, self.evaluate, self.limits = game, evaluate, limits
        self.nodes = 0
        self._deadline = float("inf")

    def reset(self) -> None:
        """Forget everything cached between moves (new game)."""
        self.nodes = 0

    def _check_budget(self) -> None:
        lim = self.limits
        if lim.nodes is not None and self.nodes >= lim.nodes:
            raise _Budget
        if time.perf_counter() > self._deadline:
            raise _Budget

    def values_of(self, states: Sequence[State]) -> np.ndarray:
        """Player-0 values of any states, terminal ones included, with one evaluator call."""
        g = self.game
        out = np.empty(len(states), dtype=np.float64)
        live = []
        for i, s in enumerate(states):
            if g.current_player(s) == TERMINAL:
                out[i] = terminal_value(g, s)
            else:
                live.append(i)
        if live:
            v = np.asarray(self.evaluate([states[i] for i in live]), dtype=np.float64).reshape(-1)
            if v.shape[0] != len(live):
                raise TdplayError(f"evaluator returned {v.shape[0]} values for {len(live)} states")
            out[live] = v
        self.nodes += len(states)
        return out

    def _expand(self, s: State) -> tuple[list[Move], list[State], np.ndarray]:
        g = self.game
        moves = list(g.legal_moves(s))
        if not moves:
            raise TdplayError(f"{g.name}: no legal move at a decision node")
        after = [g.afterstate(s, m, check=False) for m in moves]
        rewards = np.array([g.move_reward(s, m) for m in moves], dtype=np.float64)
        return moves, after, rewards

    def _start(self) -> None:
        self._deadline = time.perf_counter() + self.limits.time if self.limits.time else float("inf")


class Greedy(Search):
    """1-ply: pick the move whose afterstate (plus its immediate reward) is best for the mover."""

    def search(self, s: State) -> SearchResult:
        self._start()
        self.nodes = 0
        p = self.game.current_player(s)
        moves, after, rewards = self._expand(s)
        scores = for_player(self.game, p, rewards + self.values_of(after))
        order = np.argsort(-scores, kind="stable")
        ranked = [(moves[i], float(scores[i])) for i in order]
        return SearchResult(ranked[0][0], ranked[0][1], self.nodes, ranked, [ranked[0][0]], 1)


class Expectimax(Search):
    """N-ply expectimax over chance nodes with a transposition cache and a gnubg-style move filter.

    Below the root, each decision node first ranks its moves at 1-ply and searches only the best
    ``filter_keep`` (and, if ``filter_margin`` is set, only those within that margin of the best) one
    level deeper. The deepest layer's leaves are evaluated in one batch per chance node."""

    def __init__(self, game: Game, evaluate: Evaluator, limits: Limits = Limits(depth=2),
                 filter_keep: int = 8, filter_margin: float | None = None, root_keep: int | None = None):
        super().__init__(game, evaluate, limits)
        self.filter_keep, self.filter_margin = filter_keep, filter_margin
        self.root_keep = root_keep if root_keep is not None else filter_keep
        self.cache: dict[tuple[Hashable, int], float] = {}

    def reset(self) -> None:
        super().reset()
        self.cache.clear()

    def _filter(self, scores: np.ndarray, keep: int) -> np.ndarray:
        order = np.argsort(-scores, kind="stable")[:max(1, keep)]
        if self.filter_margin is not None:
            order = order[scores[order] >= scores[order[0]] - self.filter_margin]
        return order

    def _best_1ply_of_many(self, states: Sequence[State]) -> np.ndarray:
        """Player-0 value of the mover's best 1-ply move in each decision state, one evaluator call."""
        g = self.game
        spans, all_after, all_rewards = [], [], []
        for s in states:
            moves, after, rewards = self._expand(s)
            spans.append((len(all_after), len(after), g.current_player(s)))
            all_after.extend(after)
            all_rewards.append(rewards)
        v0 = np.concatenate(all_rewards) + self.values_of(all_after)
        out = np.empty(len(states))
        for i, (start, n, p) in enumerate(spans):
            seg = for_player(g, p, v0[start:start + n])
            out[i] = for_player(g, p, float(seg.max()))
        return out

    def _state_value(self, s: State, depth: int) -> float:
        """Player-0 value of a state of any kind, searching ``depth`` plies from decision nodes."""
        g = self.game
        p = g.current_player(s)
        if p == TERMINAL:
            return terminal_value(g, s)
        key = (g.key(s), depth)
        hit = self.cache.get(key)
        if hit is not None:
            return hit
        self._check_budget()
        if p == CHANCE:
            outcomes = g.chance_outcomes(s)
            children = [g.apply_chance(s, c) for c, _ in outcomes]
            probs = np.array([q for _, q in outcomes])
            if depth == 1 and all(g.current_player(c) >= 0 for c in children):
                vals = self._best_1ply_of_many(children)
            else:
                vals = np.array([self._state_value(c, depth) for c in children])
            value = float(probs @ vals)
        elif depth == 1:
            value = float(self._best_1ply_of_many([s])[0])
        else:
            value = self._decision(s, depth, self.filter_keep)[1]
        self.cache[key] = value
        return value

    def _decision(self, s: State, depth: int, keep: int) -> tuple[int, float, list[tuple[Move, float]]]:
        """Best move index, its player-0 value and the ranked (move, mover-view score) list."""
        g = self.game
        p = g.current_player(s)
        moves, after, rewards = self._expand(s)
        shallow = for_player(g, p, rewards + self.values_of(after))
        if depth == 1:
            order = np.argsort(-shallow, kind="stable")
            ranked = [(moves[i], float(shallow[i])) for i in order]
            return int(order[0]), float(for_player(g, p, shallow[order[0]])), ranked
        kept = self._filter(shallow, keep)
        deep = {int(i): float(for_player(g, p, rewards[i] + self._state_value(after[i], depth - 1)))
                for i in kept}
        best = max(deep, key=lambda i: (deep[i], -i))
        ranked = sorted(deep.items(), key=lambda kv: -kv[1])
        ranked = [(moves[i], v) for i, v in ranked]
        return best, float(for_player(g, p, deep[best])), ranked

    def search(self, s: State) -> SearchResult:
        self._start()
        self.nodes = 0
        target = self.limits.depth or 1
        result = None
        # with a node or time budget, deepen iteratively and keep the deepest finished result;
        # a plain depth-limited search goes straight to its depth
        budgeted = self.limits.time is not None or self.limits.nodes is not None
        for depth in (range(1, target + 1) if budgeted else (target,)):
            try:
                best, v0, ranked = self._decision(s, depth, self.root_keep)
            except _Budget:
                break
            result = SearchResult(ranked[0][0], ranked[0][1], self.nodes, ranked, [ranked[0][0]], depth)
        if result is None:  # budget hit at depth 1 itself: fall back to greedy
            best, v0, ranked = self._decision(s, 1, self.root_keep)
            result = SearchResult(ranked[0][0], ranked[0][1], self.nodes, ranked, [ranked[0][0]], 1)
        return result


_EXACT, _LOWER, _UPPER = 0, 1, 2


class AlphaBeta(Search):
    """Negamax alpha-beta for deterministic two-player games: iterative deepening, a transposition
    table (keyed by ``game.key``), TT-move-first ordering and 1-ply ordering of the other moves.

    Nodes one ply above the horizon evaluate all their children in one evaluator call."""

    def __init__(self, game: Game, evaluate: Evaluator, limits: Limits = Limits(depth=4)):
        if game.stochastic:
            raise TdplayError("AlphaBeta needs a deterministic game; use Expectimax")
        super().__init__(game, evaluate, limits)
        self.tt: dict[Hashable, tuple[int, int, float, int]] = {}  # key -> (depth, flag, value, move idx)

    def reset(self) -> None:
        super().reset()
        self.tt.clear()

    def _negamax(self, s: State, depth: int, alpha: float, beta: float) -> tuple[float, int]:
        """Value of decision state ``s`` from its mover's view, and the index of the best move."""
        g = self.game
        p = g.current_player(s)
        self._check_budget()
        key = g.key(s)
        entry = self.tt.get(key)
        tt_move = -1
        if entry is not None:
            e_depth, flag, value, tt_move = entry
            if e_depth >= depth and (flag == _EXACT or (flag == _LOWER and value >= beta)
                                     or (flag == _UPPER and value <= alpha)):
                return value, tt_move
        moves, after, _ = self._expand(s)
        shallow = for_player(g, p, self.values_of(after))
        if depth == 1:
            i = int(np.argmax(shallow))
            self.tt[key] = (1, _EXACT, float(shallow[i]), i)
            return float(shallow[i]), i
        order = sorted(range(len(moves)), key=lambda i: -shallow[i])
        if 0 <= tt_move < len(moves):
            order.remove(tt_move)
            order.insert(0, tt_move)
        alpha0, best, best_i = alpha, -np.inf, order[0]
        for i in order:
            child = after[i]
            q = g.current_player(child)
            if q == TERMINAL:
                v = float(shallow[i])
            elif q == p:
                v, _ = self._negamax(child, depth - 1, alpha, beta)
            else:
                v, _ = self._negamax(child, depth - 1, -beta, -alpha)
                v = -v
            if v > best:
                best, best_i = v, i
            alpha = max(alpha, v)
            if alpha >= beta:
                break
        flag = _UPPER if best <= alpha0 else (_LOWER if best >= beta else _EXACT)
        self.tt[key] = (depth, flag, best, best_i)
        return best, best_i

    def pv(self, s: State, depth: int) -> list[Move]:
        line = []
        g = self.game
        for _ in range(depth):
            if g.current_player(s) < 0:
                break
            entry = self.tt.get(g.key(s))
            if entry is None or entry[3] < 0:
                break
            moves = list(g.legal_moves(s))
            m = moves[entry[3]]
            line.append(m)
            s = g.afterstate(s, m, check=False)
        return line

    def search(self, s: State) -> SearchResult:
        self._start()
        self.nodes = 0
        g = self.game
        target = self.limits.depth or 64
        result = None
        for depth in range(1, target + 1):
            try:
                value, i = self._negamax(s, depth, -np.inf, np.inf)
            except _Budget:
                break
            moves = list(g.legal_moves(s))
            result = SearchResult(moves[i], float(value), self.nodes, [(moves[i], float(value))],
                                  self.pv(s, depth), depth)
        if result is None:
            moves = list(g.legal_moves(s))
            result = SearchResult(moves[0], float("nan"), self.nodes, [], [moves[0]], 0)
        return result
