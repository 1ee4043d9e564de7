"""Checkers agents: ``alphabeta:depth=N|time=S|nodes=N[,eval=material|td:model=PATH|ntuple:model=PATH][,egdb=auto|off|PATH][,pvs=true][,contempt=C][,lmr=N][,aspiration=A][,partial=true]``.

``pvs=true`` searches by principal-variation search (null windows after each node's first move,
``games.checkers.search.search_kernel_egdb``); off by default.

``contempt=C`` scores every draw in the agent's search as -C for itself (+C where the opponent is to
move), in the evaluation's units (material: a man = 100; the nets: 1000 = a sure win): an agent that
expects to be the stronger plays on instead of repeating. 0 (default) is the plain search.

``lmr=N`` reduces late quiet moves (after the first N at a node, not the table's move or a killer)
by one ply, searching them again in full when they beat alpha; 0 (default) is off.

``aspiration=A`` searches each iteration from depth 4 on with the root window (v - A, v + A) around the
previous iteration's value, again in full when the value falls outside; 0 (default) is off.

``partial=true``: when the time (or node) limit stops an iteration that has finished some root moves,
the best of those is played (their values are exact at the deeper depth) instead of the last finished
iteration's move; off by default.

``eval=material`` (default) is the hand-written evaluation in ``games.checkers.search``.
``eval=td:model=PATH`` (or ``eval=td,model=PATH``; a nested spec, read by ``engine.params``) loads the project's one model format, a ``.pt``
written by ``engine.value.save_model`` (game ``checkers``, encoder ``checkers32_v1``, a tanh MLP
with one tanh output: the side to move's value in [-1, 1]); its weights are converted to the numba
MLP that the alpha-beta search evaluates. ``td:model=PATH,ply=N[,time=S]`` reaches the same search
through ``Checkers.make_search`` (``NetSearch`` below).
``eval=ntuple:model=PATH`` is the pattern (n-tuple) network of ``games.checkers.patterns``: an
``engine.ntuple`` model file (``.npz``, encoder ``checkers_cells5_v1``, written by ``tdplay train
checkers --set eval=ntuple``), evaluated in the same search as ``round(1000 * tanh(sum of the active
weights))``. That is the one way to name it: ``eval=td`` reads MLP files only, and points an ``.npz``
to ``eval=ntuple``.

``egdb=auto`` (default) probes the project's endgame database (``games.checkers.egdb``, built by
``tdplay egdb checkers build --pieces 5``) from its default folder when one is built there (the
largest piece count whose slices are all present), and plays without one otherwise; ``egdb=off``
never uses one; ``egdb=PATH`` reads the database in folder PATH (an error if none is there). With a
database of N pieces, every position of at most N pieces in the search takes its exact value (a win
``MATE`` minus the plies to mate, so shorter wins are preferred; a loss the opposite; a draw 0), and
a position of at most N pieces on the board is played from the database without a search: a won
one to the successor with the shortest distance to mate, a lost one to the longest resistance, a
drawn one to a drawing successor. The database values ignore the 40-move rule (a database win can
need more than 80 quiet plies; see the report in ``tests/test_checkers_egdb_search.py``). The
database is read (about 150 MB in memory for 5 pieces, shared by the process's agents) at the
first move whose position has at most N + 6 pieces.

The agent is deterministic for a given position and history (the transposition table is cleared
at ``reset``); seat rotation and the ACF opening ballots (``games.checkers.openings``) give variety.
"""
from __future__ import annotations

from pathlib import Path
from typing import Any

from engine.agents import MoveStats
from engine.game import TdplayError
from engine.params import Spec, bind, split_items, typed_params
from engine.search import Limits, SearchResult
from games.checkers import egdb as egdb_mod
from games.checkers.model import net_from_torch
from games.checkers.patterns import PatternEval, load_patterns
from games.checkers.search import MATE, CheckersAlphaBeta, Net

LADDER = (2, 4, 6, 8)


def load_net(path: str) -> Net:
    """A checkers model file (``engine.value.save_model`` .pt) as the search's numba ``Net``."""
    from engine.value import load_numba_model
    from games.checkers.model import net_from_torch
    if not Path(path).is_file():
        raise TdplayError(f"checkers: model file {path!r} not found")
    if str(path).endswith(".npz"):
        raise TdplayError(f"checkers: {path!r} looks like a pattern (n-tuple) model; play it with "
                          f"eval=ntuple:model={path}")
    net, _ = load_numba_model(path, game="checkers", encoder="checkers32_v1")
    return net_from_torch(net)


class NetSearch:
    """The numba alpha-beta on a net for ``td:`` agents: ``search(state)`` returns its
    ``SearchResult`` with the value in [-1, 1] from the mover's view (1000 x net units / 1000; a
    forced win or loss reads +-1, the kernel's integer score stays in ``info["score"]``);
    ``reset()`` clears the transposition table."""

    def __init__(self, game, net: Net | None, depth: int | None = None, time_s: float | None = None,
                 nodes: int | None = None):
        self.game, self.depth, self.time, self.nodes = game, depth, time_s, nodes
        if time_s is not None and depth is not None and depth <= 1:
            self.depth = None           # ply=1 with a time limit: iterate as deep as time allows
        self.searcher = CheckersAlphaBeta(net, Limits(depth=self.depth, nodes=nodes, time=time_s), game=game)
        self.scale = 1000.0 if net is not None else 100.0

    def reset(self) -> None:
        self.searcher.reset()

    def to_unit(self, v: int) -> float:
        if v > MATE - 1000:
            return 1.0
        if v < -MATE + 1000:
            return -1.0
        return float(v) / self.scale

    def search(self, state) -> SearchResult:
        r = self.searcher.search(state)
        if r.move is None:
            raise TdplayError("checkers search: no legal move in this position")
        v = self.to_unit(r.value)
        return SearchResult(r.move, v, r.nodes, [(r.move, v)], list(r.pv), r.depth, {**r.info, "score": r.value})

    def analyse(self, state, top: int = 5):
        """Every root move scored by a search one ply shallower (for hints): [(move, value)], best first."""
        g = self.game
        rows = []
        for m in g.legal_moves(state):
            after = g.afterstate(state, m, check=False)
            o = g.outcome(after)
            if o is not None:
                v = float(o.returns[state.turn])
            else:
                d = None if self.depth is None else max(1, self.depth - 1)
                t = None if self.time is None else self.time / max(1, len(g.legal_moves(state)))
                r = self.searcher.search(after, Limits(depth=d or (None if t else 4), time=t))
                v = -self.to_unit(r.value)
            rows.append((m, v))
        rows.sort(key=lambda mv: -mv[1])
        return rows[:top]


EGDB_MARGIN = 6        # the database is read at the first position of at most its pieces + this


def egdb_source(egdb: str | None) -> tuple[str, int] | None:
    """(folder, pieces) of an ``egdb=`` option: ``auto``/None the default folder's database if one is
    built (else None), ``off`` None, a folder its database (TdplayError if it holds none)."""
    if egdb is None or egdb == "auto":
        folder = egdb_mod.default_dir()
        n = egdb_mod.complete_pieces(folder)
        return (folder, n) if n >= 2 else None
    if egdb == "off":
        return None
    n = egdb_mod.complete_pieces(egdb)
    if n < 2:
        raise TdplayError(f"agent alphabeta: egdb={egdb}: no checkers endgame database there "
                          f"(tdplay egdb checkers build --pieces 5 --out {egdb}); use egdb=auto or egdb=off")
    return egdb, n


class AlphaBetaAgent:
    def __init__(self, depth=None, time=None, nodes=None, net: Net | PatternEval | None = None, label="material",
                 egdb: str | None = "auto", pvs: bool = False, contempt: int = 0, lmr: int = 0,
                 aspiration: int = 0, partial: bool = False):
        if depth is None and time is None and nodes is None:
            depth = 6
        self.depth, self.time, self.nodes = depth, time, nodes
        self.searcher = CheckersAlphaBeta(net, Limits(depth=depth, nodes=nodes, time=time), pvs=pvs,
                                          contempt=contempt, lmr=lmr, aspiration=aspiration, partial=partial)
        self.egdb_source = egdb_source(egdb)
        parts = [f"depth={depth}" if depth else "", f"time={time}" if time else "", f"nodes={nodes}" if nodes else ""]
        self.name = "alphabeta:" + ",".join(p for p in parts if p) + ("" if label == "material" else f",eval={label}")
        if egdb not in (None, "auto"):
            self.name += f",egdb={egdb}"
        if pvs:
            self.name += ",pvs=true"
        if contempt:
            self.name += f",contempt={contempt}"
        if lmr:
            self.name += f",lmr={lmr}"
        if aspiration:
            self.name += f",aspiration={aspiration}"
        if partial:
            self.name += ",partial=true"
        self.last = None
        self.stats = MoveStats()

    def _load_egdb(self, state) -> None:
        src = self.egdb_source
        if src is None or self.searcher.egdb is not None:
            return
        if bin(state.b | state.w).count("1") <= src[1] + EGDB_MARGIN:
            try:
                self.searcher.egdb = egdb_mod.search_tables(src[1], src[0])
            except (OSError, ValueError) as e:
                raise TdplayError(f"agent alphabeta: endgame database in {src[0]}: {e}") from None

    def reset(self, game, player, rng) -> None:
        self.game, self.player = game, player
        self.searcher.game = game
        self.searcher.reset()
        self.stats.clear()

    def act(self, state):
        self._load_egdb(state)
        self.last = self.searcher.search(state)
        if self.last.move is None:
            raise TdplayError("alphabeta: no legal move in this position")
        self.stats.add(self.last)
        return self.last.move

    def move_stats(self) -> dict[str, int]:
        """This game's searched moves, their completed depths and nodes (the arena's depth per move)."""
        return self.stats.as_dict()


def _td_eval(model: str | None = None) -> str | None:
    """What ``eval=td:...`` may set: the model file."""
    return model


def _ntuple_eval(model: str | None = None) -> str | None:
    """What ``eval=ntuple:...`` may set: the model file."""
    return model


@typed_params("agent alphabeta")
def make_alphabeta_agent(game, depth: int | None = None, time: float | None = None, nodes: int | None = None,
                         eval: Spec | None = None, model: str | None = None, egdb: str = "auto",
                         pvs: bool = False, contempt: int = 0, lmr: int = 0, aspiration: int = 0,
                         partial: bool = False):
    d, t, n = depth, time, nodes
    ev = eval or Spec("material", {}, "material")
    model_path = model
    if getattr(game, "name", None) != "checkers":
        raise TdplayError("alphabeta agents play checkers only")
    for key, v in (("depth", d), ("time", t), ("nodes", n)):
        if v is not None and v <= 0:
            raise TdplayError(f"agent alphabeta: {key} must be positive")
    if not 0 <= contempt < 1000:
        raise TdplayError("agent alphabeta: contempt must be in 0..999 (the evaluation's units)")
    if lmr < 0:
        raise TdplayError("agent alphabeta: lmr must be 0 (off) or the moves searched in full before reducing")
    if aspiration < 0:
        raise TdplayError("agent alphabeta: aspiration must be 0 (off) or the window's half-width")
    net = None
    if ev.kind == "td":
        model_path = bind(_td_eval, ev.params, "agent alphabeta: eval=td").get("model", model_path)
        if not model_path:
            raise TdplayError("agent alphabeta: eval=td needs model=PATH (a .pt from engine.value.save_model)")
        net = load_net(model_path)
    elif ev.kind == "ntuple":
        model_path = bind(_ntuple_eval, ev.params, "agent alphabeta: eval=ntuple").get("model", model_path)
        if not model_path:
            raise TdplayError("agent alphabeta: eval=ntuple needs model=PATH (an .npz from "
                              "tdplay train checkers --set eval=ntuple)")
        net = load_patterns(model_path)
    elif ev.kind != "material" or ev.params:
        raise TdplayError(f"agent alphabeta: unknown eval {str(ev)!r}; use material, td:model=PATH "
                          f"or ntuple:model=PATH")
    return AlphaBetaAgent(depth=d, time=t, nodes=n, net=net, label=str(ev), egdb=egdb, pvs=pvs,
                          contempt=contempt, lmr=lmr, aspiration=aspiration, partial=partial)


def expand_ladder(spec: str = "alphabeta:depth=2/4/6/8") -> list[str]:
    """``alphabeta:depth=2/4/6/8[,...]`` -> one spec per depth (the heuristic-eval ladder)."""
    kind, _, rest = spec.partition(":")
    items = [x for x in split_items(rest) if x]
    for i, item in enumerate(items):
        key, _, val = item.partition("=")
        if "/" in val:
            return [kind + ":" + ",".join(items[:i] + [f"{key}={v}"] + items[i + 1:]) for v in val.split("/")]
    return [spec]


def ladder_specs() -> list[str]:
    return [f"alphabeta:depth={d}" for d in LADDER]


def td_search(game: Any, net: Any, ply: int, *, time_s: float | None = None, keep: int | None = None,
              margin: float | None = None, encoder: str | None = None) -> "NetSearch":
    """The game's ``make_search`` capability for ``td:`` agents: a torch value net (from ``load_model``)
    searched by the numba alpha-beta, engine.search compatible."""
    if encoder not in (None, "checkers32_v1"):
        raise TdplayError(f"checkers: the search reads checkers32_v1 features, not {encoder!r}")
    return NetSearch(game, net_from_torch(net), depth=ply, time_s=time_s)


def make_heuristic_agent(game: Any, **params: str) -> Any:
    """The game's ``heuristic_agent`` capability, ``heuristic[:depth=N|time=S|nodes=N]``: alpha-beta on
    the hand-written material evaluation (``alphabeta:depth=N`` with ``eval=material``; depth 6 by default)."""
    if "eval" in params or "model" in params:
        raise TdplayError("agent heuristic: the heuristic is the material evaluation; "
                          "for another evaluation use alphabeta:eval=...")
    return make_alphabeta_agent(game, **params)


# the agent kinds only this game has (its ``agents`` capability)
AGENTS = {"alphabeta": make_alphabeta_agent}
