"""The schedule of a tournament: which agents meet in which seats, and the seeds of every game.

Everything derives from ``SeedSequence(seed)`` by a spawn key that names the game, never the worker:
two-player game ``i`` of pair ``p`` uses ``(p, i // 2, 0)`` for chance and ``(p, i, 1 + seat)`` for
the agents; one-player game ``j`` uses ``(0, j, 0)`` for chance (shared by all agents) and
``(0, j, 1 + agent)`` for agent ``agent``. So the results do not depend on the number of workers, the
backend or the order in which games finish.
"""
from __future__ import annotations

import itertools
from dataclasses import dataclass
from typing import Sequence


from engine.records import seed_rng  # noqa: F401  (the one definition; schedule users import it here)


@dataclass(frozen=True)
class Job:
    id: int                       # position in the schedule (stable for a given agent list)
    pair: int                     # pair index (two-player) or 0 (one-player)
    index: int                    # game index within the pair / the seed index (one-player)
    seats: tuple[int, ...]        # agent index in each seat
    chance_key: tuple[int, ...]
    agent_keys: tuple[tuple[int, ...], ...]
    opening: str | None = None


def pairs_of(n_agents: int, vs: int | None) -> list[tuple[int, int]]:
    """Round robin: every pair (i < j); gauntlet: (i, vs) for every other agent i."""
    if vs is None:
        return list(itertools.combinations(range(n_agents), 2))
    return [(i, vs) for i in range(n_agents) if i != vs]


def job_for(num_players: int, pairs: Sequence[tuple[int, int]], n_agents: int, job_id: int,
            openings: Sequence[str] | None) -> Job:
    """The job with a given id; ids interleave pairs two games at a time so that every match grows evenly."""
    if num_players == 1:
        j, k = divmod(job_id, n_agents)
        return Job(job_id, 0, j, (k,), (0, j, 0), ((0, j, 1 + k),))
    npairs = len(pairs)
    rnd, rest = divmod(job_id, 2 * npairs)
    p, parity = divmod(rest, 2)
    i = 2 * rnd + parity
    a, b = pairs[p]
    seats = (a, b) if parity == 0 else (b, a)
    opening = openings[(i // 2) % len(openings)] if openings else None
    return Job(job_id, p, i, seats, (p, i // 2, 0), ((p, i, 1), (p, i, 2)), opening)


def job_id_of(num_players: int, npairs: int, n_agents: int, pair: int, index: int) -> int:
    if num_players == 1:
        return index * n_agents + pair
    return (index // 2 * npairs + pair) * 2 + index % 2
