"""The arena's game loop and its logs: ``play_game`` plays one game between ready agents (every
match, tournament, evaluation and terminal session goes through it), and ``read_log`` / ``resume_log``
read the resumable JSONL logs (the confidence intervals ``mean_ci`` and ``wilson_interval`` live in
``eval.stats``); ``native_match`` plays a tdplay agent against OpenSpiel's MCTS in OpenSpiel's own game.
Matches themselves (seats, paired chance, openings, records, resume, workers) are scheduled by
``eval.tournament.Tournament``.

An agent that returns an illegal move, or raises, forfeits that game and the record says why; an
interrupt (Ctrl-C, a kill turned into KeyboardInterrupt, or an error it caused) is never a forfeit: it
stops the match.
"""
from __future__ import annotations

import hashlib
import json
import math
import os
import time
from dataclasses import dataclass
from typing import Any, Callable, Sequence

import numpy as np

from engine.game import CHANCE, TERMINAL, Game, IllegalMoveError, TdplayError, caused_by_interrupt
from eval.stats import mean_ci, wilson_interval  # noqa: F401  (here for older imports)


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
            if caused_by_interrupt(e):   # the user's Ctrl-C or kill, surfacing through numba: stop, record nothing
                raise KeyboardInterrupt from None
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


def read_log(path: str, what: str, repair: bool = False) -> tuple[dict[str, Any] | None, list[dict[str, Any]]]:
    """(header, rows) of a JSONL log: a ``{"type": "header", ...}`` line, then one JSON object per
    finished unit, each line written whole. A torn last line (a killed write) is skipped, and with
    ``repair`` cut off the file so that appends start on a clean line; anything else that is not JSON,
    or a file without a header line, is refused as not being a ``what``. The one reader of the
    project's resumable logs (arena results, 2048 score runs). A complete line (one that ends in a
    newline) that is not a JSON object is never taken for a torn write: such a file is someone else's."""
    a_what = f"{'an' if what[:1].lower() in 'aeiou' else 'a'} {what}"
    if not os.path.exists(path):
        raise TdplayError(f"no such {what}: {path}")
    with open(path, "rb") as f:
        data = f.read()
    if not data.strip():
        return None, []
    lines = data.split(b"\n")
    good_end = 0
    header, rows = None, []
    pos = 0
    for n, raw in enumerate(lines):
        end = pos + len(raw) + 1
        last = n == len(lines) - 1
        if raw.strip():
            if last and raw.lstrip().startswith(b"{"):   # no newline: a write that was cut off (torn)
                break
            try:
                row = json.loads(raw)
            except ValueError:
                raise TdplayError(f"{path}: line {n + 1} is not valid JSON (not {a_what}?)") from None
            if last or not isinstance(row, dict):
                raise TdplayError(f"{path}: line {n + 1} is not a JSON object line (not {a_what}?)")
            if header is None:
                if row.get("type") != "header":
                    raise TdplayError(f"{path}: not {a_what} (no header line)")
                header = row
            else:
                rows.append(row)
        good_end = min(end, len(data))
        pos = end
    if repair and good_end < len(data):
        with open(path, "r+b") as f:
            f.truncate(good_end)
    return header, rows


def resume_log(out: str | None, header: dict[str, Any], what: str, kind: str,
               in_order: Callable[[dict[str, Any], int], bool]) -> list[dict[str, Any]]:
    """The rows already in the resumable JSONL log ``out`` (read by ``read_log``), or a new log
    holding just ``header``. Refuses a file whose header differs (``what`` names the file, ``kind``
    the run, in the errors); keeps the rows up to the first for which ``in_order(row, i)`` is false
    and rewrites the file without the rest, so that appends continue a valid log. Used by
    ``native_match``."""
    if not out:
        return []
    first, rows = read_log(out, what, repair=True) if os.path.exists(out) else (None, [])
    if first is None:  # no file, or only blank lines: start the log
        os.makedirs(os.path.dirname(os.path.abspath(out)), exist_ok=True)
        with open(out, "w") as f:
            f.write(json.dumps(header) + "\n")
        return []
    differ = [k for k in header if first.get(k) != header[k]]
    if differ:
        raise TdplayError(f"{out}: holds a different {kind} ({', '.join(f'{k}={first.get(k)!r}' for k in differ)}); "
                          "use another --out")
    keep = 0
    while keep < len(rows) and in_order(rows[keep], keep):
        keep += 1
    if keep < len(rows):
        with open(out, "w") as f:
            f.write("".join(json.dumps(r) + "\n" for r in [first] + rows[:keep]))
    return rows[:keep]


def native_match(spec: str, os_game_name: str, games: int = 20, sims: int = 100,
                 seed: int = 0, uct_c: float = 2.0, progress: Callable[[int, float], None] | None = None,
                 openings: Sequence[str] | None = None, out: str | None = None) -> dict:
    """A tdplay agent (``spec``) against OpenSpiel's MCTS bot (random rollouts, ``sims`` simulations)
    in OpenSpiel's own game; seats alternate, and with ``openings`` (position texts) games 2k and
    2k+1 start from opening k (cycled), one with each colour, as the arena pairs them. With ``out``
    each game is appended to that JSONL log as it ends and a rerun continues it (every game has its
    own seed, so a resumed match plays what an unbroken one would). Returns the tdplay agent's
    record and score with a 95% Wilson interval (draws count half)."""
    import pyspiel

    from engine.adapters.openspiel_agents import mcts_bot, native_bridge, play_native
    from engine.registry import load_agent
    bridge = native_bridge(os_game_name)
    os_game = pyspiel.load_game(os_game_name)
    agent = load_agent(bridge.game, spec)
    starts = [bridge.game.from_text(text) for text in openings] if openings else None
    header = {"type": "header", "kind": "native_match", "agent": spec, "game": os_game_name, "sims": sims,
              "uct_c": uct_c, "seed": seed,
              "openings": hashlib.sha1("\n".join(openings).encode()).hexdigest()[:16] if openings else None}
    done = resume_log(out, header, "native match log", "match", lambda row, i: row.get("game") == i)
    returns_of = [row["return"] for row in done[:games]]
    root = np.random.SeedSequence(seed)
    t0 = time.perf_counter()
    for i in range(len(returns_of), games):
        rng = np.random.default_rng(np.random.SeedSequence(root.entropy, spawn_key=(i,)))
        rs = np.random.RandomState(int(rng.integers(2 ** 31)))
        bot = mcts_bot(os_game, sims, uct_c, 1, rs)
        seat = i % 2
        seats = [bot, bot]
        seats[seat] = agent
        start = starts[(i // 2) % len(starts)] if starts else None
        returns, _ = play_native(bridge, seats, os_game, rng, start=start)
        r = returns[seat]
        returns_of.append(r)
        if out:
            with open(out, "a") as f:
                f.write(json.dumps({"game": i, "seat": seat, "return": r}) + "\n")
        if progress:
            progress(i, r)
    w = sum(r > 0 for r in returns_of)
    d = sum(r == 0 for r in returns_of)
    l = sum(r < 0 for r in returns_of)
    n = w + d + l
    score = (w + 0.5 * d) / n if n else math.nan
    return {"game": os_game_name, "agent": spec, "opponent": f"open_spiel MCTSBot(sims={sims}, uct_c={uct_c}, "
            "random rollouts)", "games": n, "wins": w, "draws": d, "losses": l, "score": score,
            "score_ci": wilson_interval(w + 0.5 * d, n), "openings": len(openings) if openings else 0,
            "seconds": round(time.perf_counter() - t0, 1)}
