"""2048 agents: ``ntuple:model=PATH,ply=1..6[,limit=555544443][,downgrade=32768][,time=S]`` and ``heuristic``.

- ``make_ntuple_agent(game, model, ply="1", cache_bits="0")`` loads a model written by
  ``NTupleLearner.save_model`` and plays by expectimax (see ``games.g2048.search`` for "ply").
- ``make_heuristic_agent(game, empty="10", corner="5", mono="1")`` is a one-ply heuristic without a
  model: it picks the move maximising ``reward + empty * (empty cells) + corner * (max tile is in a
  corner, in log2 units) + mono * (monotonicity of rows and columns)`` on the afterstate; ties go to
  the lowest move id (up, right, down, left).
"""
from __future__ import annotations

from typing import Any

import numpy as np

from engine.game import IllegalMoveError, TdplayError
from engine.params import typed_params
from games.g2048 import kernels as B
from games.g2048.game import G2048State
from games.g2048.model import load_model
from games.g2048.ntuple import NTupleNet
from engine.search import Limits
from games.g2048.search import MAX_PLY, NTupleExpectimax, depth_limits


def _check_game(game: Any) -> None:
    if getattr(game, "name", None) != "2048":
        raise TdplayError(f"2048 agents play 2048, not {getattr(game, 'name', game)!r}")


def _state(state: Any) -> G2048State:
    if not isinstance(state, G2048State) or state.chance:
        raise IllegalMoveError("a 2048 agent can only act at a decision node")
    return state


class NTupleAgent:
    """Expectimax over an n-tuple net (ply 1 = greedy over afterstates)."""

    def __init__(self, net: NTupleNet, ply: int = 1, cache_bits: int = 0, name: str | None = None,
                 limit: str | None = None, downgrade: int = 0, time_s: float = 0.0):
        self.search = NTupleExpectimax(net, Limits(depth=ply, time=float(time_s) or None), cache_bits=cache_bits,
                                       limit=limit, downgrade=downgrade)
        self.net, self.ply, self.time_s = net, int(ply), float(time_s)
        self.name = name or f"ntuple({net.feature_name},ply={ply})"
        self.depths: list[int] = []      # with a time limit: the depth each move reached
        self._compiled = False

    def play_games(self, n: int, seed: int) -> dict[str, Any]:
        """``n`` whole games inside numba from the integer ``seed`` (a tournament's batch job: the score runs
        of ``tdplay bench 2048 --scores``); the CPU seconds exclude the first call's compilation."""
        import time
        if self.time_s > 0:
            raise TdplayError("a timed ntuple agent plays move by move; give it no time= to play batches")
        if not self._compiled:
            self.search.play(0, 12345)      # load (or compile) the kernel outside the timing; no game played
            self._compiled = True
        t = time.process_time()
        scores, moves, maxexp = self.search.play(n, seed)
        return {"returns": scores, "lengths": moves, "cpu": time.process_time() - t,
                "summaries": {"score": scores, "max_tile": np.left_shift(1, maxexp)}}

    def reset(self, game: Any, player: int, rng: np.random.Generator) -> None:
        self.search.reset()

    def act(self, state: Any) -> int:
        s = _state(state)
        if self.time_s > 0:
            m, depth = self.search.best_move_timed(s.board, self.time_s)
            self.depths.append(depth)
        else:
            m = self.search.best_move(s.board)
        if m < 0:
            raise IllegalMoveError("no legal move: the game is over")
        return m


def heuristic_score(after: int, reward: int, empty: float, corner: float, mono: float) -> float:
    cells = B.cells(after)
    top = max(cells)
    n_empty = cells.count(0)
    in_corner = top if max(cells[0], cells[3], cells[12], cells[15]) == top else 0
    m = 0
    for r in range(4):
        row = cells[4 * r:4 * r + 4]
        col = cells[r::4]
        for line in (row, col):
            inc = sum(max(0, line[i + 1] - line[i]) for i in range(3))
            dec = sum(max(0, line[i] - line[i + 1]) for i in range(3))
            m -= min(inc, dec)
    return reward + empty * n_empty + corner * in_corner + mono * m


class HeuristicAgent:
    def __init__(self, empty: float = 10.0, corner: float = 5.0, mono: float = 1.0):
        self.empty, self.corner, self.mono = empty, corner, mono
        self.name = f"heuristic(empty={empty:g},corner={corner:g},mono={mono:g})"

    def reset(self, game: Any, player: int, rng: np.random.Generator) -> None:
        pass

    def act(self, state: Any) -> int:
        s = _state(state)
        best, best_v = -1, -np.inf
        mask = B.legal_mask_int(s.board)
        for d in range(4):
            if (mask >> d) & 1:
                a, r = B.move_int(s.board, d)
                v = heuristic_score(a, r, self.empty, self.corner, self.mono)
                if v > best_v:
                    best, best_v = d, v
        if best < 0:
            raise IllegalMoveError("no legal move: the game is over")
        return best


@typed_params("agent ntuple")
def make_ntuple_agent(game: Any, model: str | None = None, ply: int = 1, cache_bits: int = 0, limit: str = "",
                      downgrade: int = 0, time: float = 0.0) -> NTupleAgent:
    """``ply`` up to MAX_PLY (with ``time`` the deepest ply tried); ``limit`` the depth per number of
    empty cells (``555544443``); ``downgrade`` the tile sum from which tiles are downgraded (32768);
    ``time`` seconds per move by iterative deepening (0: fixed depth); ``cache_bits`` the log2 size of the
    chance-node cache (0: sized by the depth, ``search.cache_bits_for``)."""
    _check_game(game)
    path = model
    if not path:
        raise TdplayError("agent ntuple: model=PATH is required (a file written by the 2048 learner)")
    if not 1 <= ply <= MAX_PLY:
        raise TdplayError(f"agent ntuple: ply must be 1..{MAX_PLY}, got {ply}")
    if time < 0:
        raise TdplayError(f"agent ntuple: time must be >= 0 seconds, got {time}")
    depth_limits(limit, ply)            # a bad limit is refused before the model is read
    net, _ = load_model(path)
    return NTupleAgent(net, ply=ply, cache_bits=cache_bits, name=f"ntuple(ply={ply})", limit=limit or None,
                       downgrade=downgrade, time_s=time)


@typed_params("agent heuristic")
def make_heuristic_agent(game: Any, empty: float = 10.0, corner: float = 5.0, mono: float = 1.0) -> HeuristicAgent:
    _check_game(game)
    return HeuristicAgent(empty=empty, corner=corner, mono=mono)


# the agent kinds only this game has (its ``agents`` capability)
AGENTS = {"ntuple": make_ntuple_agent}
