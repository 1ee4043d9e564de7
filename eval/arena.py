"""The arena's game loop and its statistics: ``play_game`` plays one game between ready agents (every
match, tournament, evaluation and terminal session goes through it), ``mean_ci`` and
``wilson_interval`` give the confidence intervals, and ``resume_log`` reads a resumable JSONL log.
Matches themselves (seats, paired chance, openings, records, resume, workers) are scheduled by
``eval.tournament.Tournament``.

An agent that returns an illegal move, or raises, forfeits that game and the record says why.
"""
from __future__ import annotations

import json
import math
import os
import time
from dataclasses import dataclass
from typing import Any, Callable, Sequence

import numpy as np

from engine.game import CHANCE, TERMINAL, Game, IllegalMoveError, TdplayError


@dataclass
class PlayedGame:
    """What ``play_game`` returns: the final state and how the game went."""

    state: Any
    moves: list[str]                 # formatted moves (empty unless record_moves)
    decisions: int
    score: float                     # sum of move rewards (the score of a one-player game)
    forfeit: int | None = None       # seat that returned an illegal move or crashed
    error: str | None = None         # why it forfeited, or why the game was stopped
    think: float = 0.0               # seconds spent inside the agents' act()


def play_game(game: Game, agents: Sequence[Any], chance_rng: np.random.Generator,
              agent_rngs: Sequence[np.random.Generator], record_moves: bool = True,
              max_decisions: int | None = None, on_move: Callable[[Any, Any, int], None] | None = None,
              start: Any = None) -> PlayedGame:
    """The one game loop of every match, tournament, evaluation and terminal session.

    Starts from ``start`` (an opening) or the game's initial state drawn from ``chance_rng``; chance
    events are drawn from ``chance_rng`` only, so a replayed stream replays the same dice or tiles. An
    agent whose move is illegal, or which raises, forfeits (QuitGame from a human passes through); a
    game longer than ``max_decisions`` (default: the game's bound) is stopped with an error."""
    from engine.agents import QuitGame
    s = game.new_initial_state(chance_rng) if start is None else start
    for seat, agent in enumerate(agents):
        agent.reset(game, seat, agent_rngs[seat])
    out = PlayedGame(s, [], 0, 0.0)
    limit = max_decisions or game.max_game_length
    clock = time.perf_counter
    while True:
        p = game.current_player(s)
        if p == TERMINAL:
            break
        if p == CHANCE:
            s = game.sample_chance(s, chance_rng)
            continue
        if out.decisions >= limit:
            out.error = f"stopped after {limit} decisions"
            break
        t = clock()
        try:
            m = agents[p].act(s)
            out.think += clock() - t
            nxt = game.afterstate(s, m, check=True)
        except QuitGame:
            raise
        except IllegalMoveError as e:
            out.forfeit, out.error = p, f"illegal move: {e}"
            break
        except Exception as e:  # an agent that crashes forfeits; the match goes on and says why
            out.forfeit, out.error = p, f"agent error: {type(e).__name__}: {e}"
            break
        if record_moves:
            out.moves.append(game.format_move(s, m))
        if on_move is not None:
            on_move(s, m, p)
        out.score += game.move_reward(s, m)
        s = nxt
        out.decisions += 1
    out.state = s
    return out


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


def resume_log(out: str | None, header: dict[str, Any], what: str, kind: str,
               in_order: Callable[[dict[str, Any], int], bool]) -> list[dict[str, Any]]:
    """The rows already in the resumable JSONL log ``out`` (a header line, then one row per finished
    unit), or a new log holding just ``header``. Refuses a file whose header differs (``what`` names
    the file, ``kind`` the run, in the errors); stops at a torn last line (a killed write) or at the
    first row for which ``in_order(row, i)`` is false, and rewrites the file without that tail, so
    that appends continue a valid log. Used by ``tdplay bench 2048 --scores``."""
    if not out:
        return []
    if not os.path.exists(out) or os.path.getsize(out) == 0:
        os.makedirs(os.path.dirname(os.path.abspath(out)), exist_ok=True)
        with open(out, "w") as f:
            f.write(json.dumps(header) + "\n")
        return []
    with open(out) as f:
        lines = f.read().splitlines()
    try:
        first = json.loads(lines[0])
    except (json.JSONDecodeError, IndexError):
        raise TdplayError(f"{out}: not a {what}") from None
    differ = [k for k in header if first.get(k) != header[k]]
    if differ:
        raise TdplayError(f"{out}: holds a different {kind} ({', '.join(f'{k}={first.get(k)!r}' for k in differ)}); "
                          "use another --out")
    rows: list[dict[str, Any]] = []
    for line in lines[1:]:
        try:
            row = json.loads(line)
        except json.JSONDecodeError:
            break  # a torn last line from a killed run: drop it and redo that unit
        if not in_order(row, len(rows)):
            break
        rows.append(row)
    if 1 + len(rows) < len(lines):
        with open(out, "w") as f:
            f.write("\n".join(lines[:1 + len(rows)]) + "\n")
    return rows
