"""The arena: plays agents against each other fairly and reports results honestly.

- Seeds: everything derives from one ``SeedSequence(seed)``; game i's agents get their own streams.
- Seats swap every other game; for chance games the two games of a pair replay the same chance
  stream (the same dice / tiles) with seats swapped, which removes most of the luck from the result.
- An agent that returns an illegal move, or raises, forfeits that game (it loses one point) and the
  record says so.
- Each game is appended to a JSONL file as it finishes; running the same match again continues from
  the file instead of starting over.
"""
from __future__ import annotations

import json
import math
import os
import time
from dataclasses import asdict, dataclass, field
from typing import Any, Callable, Sequence

import numpy as np

from engine.game import CHANCE, TERMINAL, Game, IllegalMoveError, TdplayError


@dataclass
class GameRecord:
    index: int
    seats: list[str]                 # agent spec in each seat
    returns: list[float]             # per seat (for one-player games: the score)
    winner: int | None               # seat index or None
    reason: str
    length: int                      # decisions
    forfeit: int | None = None       # seat that forfeited, if any
    error: str | None = None
    moves: list[str] = field(default_factory=list)
    seconds: float = 0.0


def _rng(root: np.random.SeedSequence, *key: int) -> np.random.Generator:
    return np.random.default_rng(np.random.SeedSequence(root.entropy, spawn_key=tuple(key)))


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


@dataclass
class MatchResult:
    game: str
    agents: list[str]                # [a, b] (for one-player games: the agents compared)
    games: int
    wins: int = 0                    # from a's side
    draws: int = 0
    losses: int = 0
    by_seat: dict[str, list[int]] = field(default_factory=dict)   # "a_seat0": [w, d, l], ...
    points: float = float("nan")     # a's mean points per game (score for one-player games)
    points_ci: float = float("nan")  # 95% half-width
    score: float = float("nan")      # a's score share, draws half
    score_ci: tuple[float, float] = (0.0, 1.0)
    mean_length: float = float("nan")
    forfeits: list[str] = field(default_factory=list)
    b_points: float = float("nan")   # one-player games: b's mean score
    b_points_ci: float = float("nan")
    reasons: dict[str, int] = field(default_factory=dict)

    def summary(self) -> str:
        a, b = self.agents[0], self.agents[-1]
        if len(self.agents) == 2 and not math.isnan(self.b_points):
            return (f"{self.game}: {a}: mean score {self.points:,.1f} ± {self.points_ci:,.1f}; "
                    f"{b}: {self.b_points:,.1f} ± {self.b_points_ci:,.1f} ({self.games} games each)")
        lo, hi = self.score_ci
        text = (f"{self.game}: {a} vs {b}: +{self.wins} ={self.draws} -{self.losses} of {self.games}; "
                f"points/game {self.points:+.3f} ± {self.points_ci:.3f}; score {100 * self.score:.1f}% "
                f"[{100 * lo:.1f}, {100 * hi:.1f}]; mean length {self.mean_length:.1f}")
        if self.forfeits:
            text += f"; forfeits: {'; '.join(self.forfeits[:3])}"
        return text


def resume_log(out: str | None, header: dict[str, Any], what: str, kind: str,
               in_order: Callable[[dict[str, Any], int], bool]) -> list[dict[str, Any]]:
    """The rows already in the resumable JSONL log ``out`` (a header line, then one row per finished
    unit), or a new log holding just ``header``. Refuses a file whose header differs (``what`` names
    the file, ``kind`` the run, in the errors); stops at a torn last line (a killed write) or at the
    first row for which ``in_order(row, i)`` is false, and rewrites the file without that tail, so
    that appends continue a valid log. Used by ``Arena.match`` and ``tdplay bench 2048 --scores``."""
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


class Arena:
    """Runs matches between agents on one game, all seeded from one ``SeedSequence``."""

    def __init__(self, game: Game, seed: int = 0, load: Callable[[str], Any] | None = None):
        from engine.registry import load_agent
        self.game, self.seed = game, int(seed)
        self.root = np.random.SeedSequence(self.seed)
        self.load = load or (lambda spec: load_agent(game, spec))

    def _agent(self, a: Any) -> tuple[Any, str]:
        if isinstance(a, str):
            return self.load(a), a
        return a, getattr(a, "spec", getattr(a, "name", type(a).__name__))

    def match(self, a: Any, b: Any, n_games: int, out: str | None = None,
              progress: Callable[[GameRecord], None] | None = None, record_moves: bool = True) -> MatchResult:
        agent_a, spec_a = self._agent(a)
        agent_b, spec_b = self._agent(b)
        header = {"type": "header", "game": self.game.name, "agents": [spec_a, spec_b], "seed": self.seed}
        records = self._resume(out, header)
        g = self.game
        solo = g.num_players == 1
        for i in range(len(records), n_games):
            t0 = time.perf_counter()
            if solo:  # both agents play the same chance stream; "seats" are the two agents
                recs = []
                for j, (agent, spec) in enumerate(((agent_a, spec_a), (agent_b, spec_b))):
                    r = play_game(g, [agent], _rng(self.root, i, 0), [_rng(self.root, i, 1 + j)], record_moves)
                    recs.append((r.score, r.decisions, r.forfeit, r.error, r.moves, g.outcome(r.state)))
                rec = GameRecord(i, [spec_a, spec_b], [r[0] for r in recs], None,
                                 "/".join(r[5].reason if r[5] else "forfeit" for r in recs),
                                 int(sum(r[1] for r in recs)),
                                 next((j for j, r in enumerate(recs) if r[2] is not None), None),
                                 next((r[3] for r in recs if r[3]), None), recs[0][4] if record_moves else [])
            else:
                a_seat = i % 2
                seats = [agent_b, agent_b]
                seats[a_seat] = agent_a
                specs = [spec_b, spec_b]
                specs[a_seat] = spec_a
                r = play_game(g, seats, _rng(self.root, i // 2, 0), [_rng(self.root, i, 1), _rng(self.root, i, 2)],
                              record_moves)
                if r.forfeit is not None:
                    returns = [1.0] * g.num_players
                    returns[r.forfeit] = -1.0
                    rec = GameRecord(i, specs, returns, 1 - r.forfeit, "forfeit", r.decisions, r.forfeit, r.error,
                                     r.moves)
                elif r.error is not None:
                    rec = GameRecord(i, specs, [0.0] * g.num_players, None, "decision limit", r.decisions, None,
                                     r.error, r.moves)
                else:
                    o = g.outcome(r.state)
                    rec = GameRecord(i, specs, list(o.returns), o.winner, o.reason, r.decisions, None, None, r.moves)
            rec.seconds = round(time.perf_counter() - t0, 4)
            records.append(rec)
            if out:
                with open(out, "a") as f:
                    f.write(json.dumps({"type": "game", **asdict(rec)}) + "\n")
            if progress:
                progress(rec)
        return self.summarise(records[:n_games], [spec_a, spec_b])

    def _resume(self, out: str | None, header: dict[str, Any]) -> list[GameRecord]:
        rows = resume_log(out, header, "arena results file", "match", lambda row, i: row.get("index") == i)
        return [GameRecord(**{k: v for k, v in row.items() if k != "type"}) for row in rows]

    def summarise(self, records: Sequence[GameRecord], specs: list[str]) -> MatchResult:
        r = MatchResult(self.game.name, specs, len(records))
        if not records:
            return r
        r.mean_length = float(np.mean([x.length for x in records]))
        for x in records:
            r.reasons[x.reason] = r.reasons.get(x.reason, 0) + 1
            if x.forfeit is not None:
                r.forfeits.append(f"game {x.index}: {x.seats[x.forfeit]} {x.error}")
        if self.game.num_players == 1:
            r.points, r.points_ci = mean_ci([x.returns[0] for x in records])
            r.b_points, r.b_points_ci = mean_ci([x.returns[1] for x in records])
            return r
        pts = []
        for x in records:
            a_seat = x.index % 2
            v = x.returns[a_seat]
            pts.append(v)
            key = f"seat{a_seat}"
            wdl = r.by_seat.setdefault(key, [0, 0, 0])
            if x.winner is None:
                r.draws += 1
                wdl[1] += 1
            elif x.winner == a_seat:
                r.wins += 1
                wdl[0] += 1
            else:
                r.losses += 1
                wdl[2] += 1
        # paired games share their chance stream: use pair means as the independent samples
        if self.game.stochastic and len(pts) >= 4:
            even = len(pts) - len(pts) % 2
            units = list(np.asarray(pts[:even]).reshape(-1, 2).mean(axis=1))
            r.points = float(np.mean(pts))
            r.points_ci = mean_ci(units)[1]
        else:
            r.points, r.points_ci = mean_ci(pts)
        r.score = (r.wins + 0.5 * r.draws) / len(records)
        r.score_ci = wilson_interval(r.wins + 0.5 * r.draws, len(records))
        return r
