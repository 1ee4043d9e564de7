"""Recorded games replayed on the game's own rules: what an arena record is, game-agnostically.

A record (one line of an arena's ``results.jsonl``) holds the seed and spawn key of its chance
stream, the opening text if any, and the moves in the game's own notation. Replaying re-creates the
chance generator, rebuilds the initial state, re-parses every move with ``game.parse_move`` and
re-samples every chance event, and checks that it reaches the recorded outcome. Games export records
in their own formats from these replays (``Game.record_exports``: PDN, Jellyfish .mat).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Sequence

import numpy as np

from engine.game import CHANCE, TERMINAL, Game, TdplayError


def seed_rng(seed: int, key: Sequence[int]) -> np.random.Generator:
    """The generator for one spawn key of the root ``SeedSequence(seed)`` (an arena game's chance stream)."""
    return np.random.default_rng(np.random.SeedSequence(int(seed), spawn_key=tuple(int(k) for k in key)))


@dataclass
class Step:
    player: int          # the mover, or CHANCE
    before: Any          # state before the step
    after: Any           # state after it
    text: str | None     # the move as recorded (None for chance)
    move: Any = None


@dataclass
class Replay:
    record: dict[str, Any]
    initial: Any
    steps: list[Step] = field(default_factory=list)
    final: Any = None
    problems: list[str] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        return not self.problems

    def decisions(self) -> list[Step]:
        return [s for s in self.steps if s.player >= 0]


def replay(game: Game, rec: dict[str, Any]) -> Replay:
    """Rebuild every state of a recorded game; ``problems`` lists any mismatch with the record."""
    if rec["length"] and not rec["moves"]:
        raise TdplayError(f"game {rec['id']} was recorded without its moves; it cannot be replayed")
    chance = seed_rng(rec["seed"], rec["chance_key"])
    s = game.from_text(rec["opening"]) if rec.get("opening") is not None else game.new_initial_state(chance)
    rp = Replay(rec, s)
    moves = list(rec["moves"])
    k = 0
    while True:
        p = game.current_player(s)
        if p == TERMINAL:
            break
        if p == CHANCE:
            nxt = game.sample_chance(s, chance)
            rp.steps.append(Step(CHANCE, s, nxt, None))
            s = nxt
            continue
        if k == len(moves):
            break
        m = game.parse_move(s, moves[k])
        nxt = game.afterstate(s, m, check=False)     # parse_move returns legal moves only (the protocol)
        rp.steps.append(Step(p, s, nxt, moves[k], m))
        s = nxt
        k += 1
    rp.final = s
    if k < len(moves):
        rp.problems.append(f"the game ended after {k} of {len(moves)} recorded moves")
    if rec["reason"] in ("forfeit", "decision limit"):
        return rp
    o = game.outcome(s)
    if o is None:
        rp.problems.append("the replay did not reach the end of the game")
    else:
        if [float(x) for x in o.returns] != [float(x) for x in rec["returns"]] or o.reason != rec["reason"]:
            rp.problems.append(f"replayed outcome {list(o.returns)} {o.reason!r} differs from the recorded "
                               f"{rec['returns']} {rec['reason']!r}")
    if rec.get("final") is not None and game.to_text(s) != rec["final"]:
        rp.problems.append("the replayed final position differs from the recorded one")
    return rp


def replay_verified(game: Game, rec: dict[str, Any]) -> Replay:
    """The replay of a record, or one line naming what does not match."""
    rp = replay(game, rec)
    if not rp.ok:
        raise TdplayError(f"game {rec['id']}: {'; '.join(rp.problems)}")
    return rp


def describe(rec: dict[str, Any]) -> str:
    seats = " vs ".join(f"[{i}] {s}" for i, s in enumerate(rec["seats"]))
    if len(rec["seats"]) == 1:
        res = f"score {rec['returns'][0]:g}"
    elif rec["winner"] is None:
        res = f"draw ({rec['reason']})"
    else:
        res = f"seat {rec['winner']} wins {abs(rec['returns'][rec['winner']]):g} ({rec['reason']})"
    extra = "".join(f", {k} {v}" for k, v in rec.get("summary", {}).items())
    err = f"; {rec['error']}" if rec.get("error") else ""
    return f"game {rec['id']} (pair {rec['pair']}, game {rec['index']}): {seats}: {res}{extra}, {rec['length']} moves{err}"


def seat_names(rec: dict[str, Any]) -> list[str]:
    return list(rec["seats"])
