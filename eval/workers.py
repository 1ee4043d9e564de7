"""Playing scheduled games: one job in this process, or many in local worker processes or on Ray.

A worker builds the game and the agents once (``Player``), then plays the jobs it is sent and hands
back each game's record; the parent decides what to keep (``on_result`` returns True to stop).
"""
from __future__ import annotations

import hashlib
import itertools
import time
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from dataclasses import dataclass
from typing import Any, Callable, Iterator, Sequence

from engine.game import Game, TdplayError
from engine.workers import one_thread, close_pool, spawn_pool
from eval.arena import play_game
from eval.schedule import Job, seed_rng


# --- playing one game -------------------------------------------------------------------------------

def _summary(game: Game, s: Any) -> dict[str, Any]:
    """The game's figures of a finished game (``Game.summary``) as JSON numbers."""
    if not hasattr(game, "summary"):             # a game written to the bare Game protocol has none
        return {}
    return {k: (v.item() if hasattr(v, "item") else v) for k, v in dict(game.summary(s)).items()}


def _move_stats(agents: Sequence[Any], seats: Sequence[int]) -> list[dict[str, int] | None]:
    """Each seat's search totals for the game just played (``Agent.move_stats``), None where it has none."""
    out = []
    for k in seats:
        f = getattr(agents[k], "move_stats", None)
        out.append({key: int(v) for key, v in f().items()} if callable(f) else None)
    return out


def play_batch(agents: Sequence[Any], specs: Sequence[str], seed: int, job: Job) -> dict[str, Any]:
    """Play a batch job: the agent plays ``job.games`` whole games itself (``play_games(n, seed)`` -> the
    games' returns, lengths, summary columns and the CPU seconds of the play, compilation excluded)."""
    agent = agents[job.seats[0]]
    if not callable(getattr(agent, "play_games", None)):
        raise TdplayError(f"agent {specs[job.seats[0]]!r} cannot play whole games by itself: "
                          "schedule it one game per job (batch 0)")
    t0 = time.perf_counter()
    played = agent.play_games(job.games, job.batch_seed)
    return {"type": "batch", "id": job.id, "pair": 0, "index": job.index, "games": job.games,
            "agents": list(job.seats), "seats": [specs[k] for k in job.seats], "seed": int(seed),
            "batch_seed": job.batch_seed, "returns": [float(x) for x in played["returns"]],
            "lengths": [int(x) for x in played["lengths"]],
            "summaries": {k: [float(x) for x in v] for k, v in played["summaries"].items()},
            "seconds": round(time.perf_counter() - t0, 6), "cpu": round(float(played["cpu"]), 6)}


def play_job(game: Game, agents: Sequence[Any], specs: Sequence[str], seed: int, job: Job,
             record_moves: bool = True) -> dict[str, Any]:
    """Play one scheduled game with ready agents (indexed like ``specs``); returns its record."""
    if job.games:
        return play_batch(agents, specs, seed, job)
    t0, c0 = time.perf_counter(), time.process_time()
    chance = seed_rng(seed, job.chance_key)
    start = game.from_text(job.opening) if job.opening is not None else None
    played = play_game(game, [agents[k] for k in job.seats], chance,
                       [seed_rng(seed, key) for key in job.agent_keys], record_moves, start=start)
    s, forfeit, error, n = played.state, played.forfeit, played.error, game.num_players
    if forfeit is not None:
        returns = [played.score] if n == 1 else [1.0] * n
        if n > 1:
            returns[forfeit] = -1.0
        winner, reason = (None if n == 1 else 1 - forfeit), "forfeit"
    elif error is not None:
        returns, winner, reason = ([played.score] if n == 1 else [0.0] * n), None, "decision limit"
    else:
        o = game.outcome(s)
        returns, winner, reason = list(o.returns), o.winner, o.reason
    return {"type": "game", "id": job.id, "pair": job.pair, "index": job.index,
            "seats": [specs[k] for k in job.seats], "agents": list(job.seats),
            "seed": int(seed), "chance_key": list(job.chance_key), "agent_keys": [list(k) for k in job.agent_keys],
            "opening": job.opening, "moves": played.moves, "returns": [float(x) for x in returns],
            "winner": winner, "reason": reason, "forfeit": forfeit, "error": error, "length": played.decisions,
            "summary": _summary(game, s), "final": game.to_text(s),
            "move_stats": _move_stats(agents, job.seats),
            "think": round(played.think, 6), "seconds": round(time.perf_counter() - t0, 6),
            "cpu": round(time.process_time() - c0, 6)}


# --- worker side ------------------------------------------------------------------------------------

@dataclass
class Context:
    """What a worker needs to play any game of the tournament (picklable)."""
    game: Any                 # a game name (str) or a picklable Game object
    game_params: dict[str, Any]
    specs: list[str]
    seed: int
    record_moves: bool = True


def _remember_legal_moves(game: Game) -> Game:
    """A shallow copy of ``game`` whose ``legal_moves`` remembers its answer for the last two state
    *objects*: the arena's legality check of an agent's move then reuses the agent's own move
    generation instead of repeating it (states are immutable, so the same object has the same moves)."""
    import copy
    g = copy.copy(game)
    inner = game.legal_moves
    memo: list[tuple[Any, Any]] = []

    def legal_moves(s: Any):
        for st, moves in memo:
            if st is s:
                return list(moves)
        moves = inner(s)
        memo.insert(0, (s, moves))
        del memo[2:]
        return list(moves)

    try:
        g.legal_moves = legal_moves
    except (AttributeError, TypeError):  # a game with __slots__: keep the original
        return game
    return g


class Player:
    """Builds the game and the agents once per process, then plays jobs. ``ready`` holds agent
    objects for some specs (in-process runs only): an agent under training has no spec to load."""

    def __init__(self, ctx: Context, ready: dict[str, Any] | None = None):
        from engine.registry import load_agent, load_game
        self.ctx = ctx
        game = load_game(ctx.game, **ctx.game_params) if isinstance(ctx.game, str) else ctx.game
        self.game = _remember_legal_moves(game)
        ready = ready or {}
        self.agents = [ready[spec] if spec in ready else load_agent(self.game, spec) for spec in ctx.specs]

    def play(self, job: Job) -> dict[str, Any]:
        return play_job(self.game, self.agents, self.ctx.specs, self.ctx.seed, job, self.ctx.record_moves)


_WORKER: dict[str, Player] = {}


def _worker_init(ctx: Context) -> None:
    one_thread()
    _WORKER["p"] = Player(ctx)


def worker_play(job: Job) -> dict[str, Any]:
    return _WORKER["p"].play(job)


def _ray_play(ctx: Context, key: str, jobs: list[Job]) -> list[dict[str, Any]]:
    p = _WORKER.get(key)
    if p is None:
        _worker_init(ctx)
        p = _WORKER[key] = _WORKER.pop("p")
    return [p.play(j) for j in jobs]


# --- executors ---------------------------------------------------------------------------------------

def run_serial(ctx: Context, jobs: Iterator[Job], on_result: Callable[[dict], bool], player=None) -> None:
    player = player or Player(ctx)
    for job in jobs:
        if on_result(player.play(job)):
            return


def make_pool(ctx: Context, workers: int, mp_context: str = "spawn") -> ProcessPoolExecutor:
    return spawn_pool(workers, _worker_init, (ctx,), mp_context)


def run_local(ctx: Context, jobs: Iterator[Job], on_result: Callable[[dict], bool], workers: int,
               mp_context: str = "spawn", pool: ProcessPoolExecutor | None = None) -> None:
    window = 4 * workers
    ex = pool or make_pool(ctx, workers, mp_context)
    stop = False
    try:
        pending = set()
        for job in itertools.islice(jobs, window):
            pending.add(ex.submit(worker_play, job))
        while pending:
            done, pending = wait(pending, return_when=FIRST_COMPLETED)
            for f in done:
                if on_result(f.result()):
                    stop = True
            if stop:
                break
            for job in itertools.islice(jobs, len(done)):
                pending.add(ex.submit(worker_play, job))
    except BaseException:   # interrupted (Ctrl-C, kill): the games in flight are not waited for
        stop = True
        raise
    finally:
        if pool is None or stop:   # games still running past an SPRT decision or an interrupt are not wanted
            close_pool(ex, now=stop)


def run_ray(ctx: Context, jobs: Iterator[Job], on_result: Callable[[dict], bool], workers: int,
             address: str | None = None, batch: int = 4) -> None:
    try:
        import ray
    except ImportError:
        raise TdplayError("--backend ray needs ray (pip install 'tdplay[ray]')") from None
    started = False
    if not ray.is_initialized():
        kw: dict[str, Any] = {"include_dashboard": False, "log_to_driver": False}
        if address:
            kw["address"] = address
        else:
            kw["num_cpus"] = workers
        ray.init(**kw)
        started = True
    try:
        remote = ray.remote(num_cpus=1)(_ray_play)
        key = hashlib.sha1(repr((ctx.game if isinstance(ctx.game, str) else type(ctx.game).__name__,
                                 ctx.game_params, ctx.specs, ctx.seed, time.time())).encode()).hexdigest()
        ref = ray.put(ctx)
        window = 2 * max(1, workers)

        def submit(n: int) -> list:
            out = []
            for _ in range(n):
                chunk = list(itertools.islice(jobs, batch))
                if chunk:
                    out.append(remote.remote(ref, key, chunk))
            return out

        pending = submit(window)
        stop = False
        while pending and not stop:
            done, pending = ray.wait(pending, num_returns=1)
            for recs in ray.get(done):
                for rec in recs:
                    if on_result(rec):
                        stop = True
            if not stop:
                pending += submit(len(done))
        for r in pending:
            ray.cancel(r, force=True)
    finally:
        if started:
            ray.shutdown()
