"""Backgammon records as Jellyfish .mat match files, which GNU Backgammon imports (``import mat FILE``),
cubeless or with the cube's actions (``Doubles => 2``, ``Takes``, ``Drops``) from ``backgammon:cube=money``.

Declared as the game's ``records`` capability (``engine.game.RecordExport``): one file per pair of
agents, a money session of their games.
"""
from __future__ import annotations

import re
from typing import Any, Callable, Sequence

from engine.game import Game, RecordExport, TdplayError
from engine.records import replay_verified


_POINT = {"bar": "25", "off": "0"}


def mat_move(text: str, steps: Sequence[tuple[int, int]] | None = None) -> str:
    """gnubg notation → Jellyfish single-die steps: ``bar/22 6/off 8/4(2) 24/18*/13`` →
    ``25/22 6/0 8/4 8/4 24/18* 18/13``; ``pass`` → empty. With the move's ``steps`` (from, to) in the
    mover's numbering (25 bar, 0 off) a combined ``24/15`` is split into the dice actually played."""
    t = text.strip().lower()
    if t in ("", "pass"):
        return ""
    if steps:
        hits = {p for p in re.findall(r"(\d+)\*", t)}
        out = []
        for a, b in steps:
            star = str(b) in hits
            hits.discard(str(b))
            out.append(f"{a}/{b}{'*' if star else ''}")
        return " ".join(out)
    out = []
    for tok in t.split():
        m = re.fullmatch(r"(.+?)(?:\((\d)\))?", tok)
        path, n = m.group(1), int(m.group(2) or 1)
        pts = path.split("/")
        steps = []
        for a, b in zip(pts, pts[1:]):
            a0 = _POINT.get(a.rstrip("*"), a.rstrip("*"))
            b0 = _POINT.get(b.rstrip("*"), b.rstrip("*"))
            steps.append(f"{a0}/{b0}{'*' if b.endswith('*') else ''}")
        out += steps * n
    return " ".join(out)


def _cube_cell(step: Any) -> str | None:
    """The Jellyfish cell of a cube decision (``Doubles => 4``, ``Takes``, ``Drops``; ``""`` for a
    roll without a double), None for a checker play."""
    name = getattr(step.move, "name", None)
    if name is None or getattr(step.move, "steps", None) is not None:
        return None
    if name == "double":
        return f"Doubles => {2 * step.before.cube}"
    return {"take": "Takes", "pass": "Drops", "roll": ""}[name]


def _mat_name(spec: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.=,+-]", "_", spec)[:24] or "player"


def _game_block(number: int, names: tuple[str, str], scores: tuple[int, int], steps: Sequence[Any],
                col_of_seat: Sequence[int], winner_col: int | None, points: int, dice: Callable[[Any], Any],
                and_match: bool = False) -> list[str]:
    """One `` Game N`` of a Jellyfish file: the players with their scores, the numbered rows of the
    two columns, and the unnumbered ``Wins`` line in the winner's column."""
    lines = [f" Game {number}", f" {_mat_name(names[0]) + ' : ' + str(scores[0]):<32} "
                                f"{_mat_name(names[1])} : {scores[1]}"]
    rows: list[list[str]] = []
    for st in steps:
        col = col_of_seat[st.player]
        cell = _cube_cell(st)
        if cell == "":
            continue            # "roll": no double, nothing to write
        if cell is None:
            d = dice(st.before)
            cell = f"{d[0]}{d[1]}: {mat_move(st.text, getattr(st.move, 'steps', None))}".rstrip()
        if not rows or col == 0 or rows[-1][1]:
            rows.append(["", ""])
        rows[-1][col] = cell
    win = f"Wins {points} point{'s' if points != 1 else ''}{' and the match' if and_match else ''}"
    if winner_col == 1 and rows and rows[-1] == ["Drops", ""]:
        # the right column's win after a left "Drops" goes on the same row, as GNU Backgammon writes
        # it: its import misreads a lone "Drops" row followed by the "Wins" line (the next game is lost)
        rows[-1][1], winner_col = win, None
    for n, (a, b) in enumerate(rows, 1):
        # two spaces at least between the cells: GNU Backgammon's import reads a long left roll and a
        # "Doubles => N" one space after it as one unrecognised move (and drops the double)
        lines.append(f"{n:3d}) {a:<28}{'  ' if len(a) >= 28 and b else ' '}{b}".rstrip())
    if winner_col is not None:  # unnumbered, in the winner's column
        lines.append(" " * (5 if winner_col == 0 else 34) + win)
    lines.append("")
    return lines


def export_mat(game: Game, records: Sequence[dict[str, Any]], dice: Callable[[Any], tuple[int, int]] | None = None,
               match_length: int = 0) -> str:
    """Records of one pair of agents as a Jellyfish match file (``0 point match`` = money session).

    The first record's seat-0 agent stays in the left column in every game; the running score
    counts the points each agent won. ``dice(state)`` gives the roll of a decision state (default:
    ``state.dice``). A match (``backgammon:match=N``) is one record holding all its games: it is
    written as ``N point match`` with a `` Game K`` per game and the match's scores."""
    dice = dice or (lambda s: s.dice)
    records = list(records)
    if not records:
        return ""
    if getattr(game, "match_length", 0):
        return "".join(_export_match(game, rec, dice) for rec in records)
    left, right = records[0]["seats"]
    score = {left: 0, right: 0}
    lines = [f" {match_length} point match", ""]
    for g, rec in enumerate(records, 1):
        if set(rec["seats"]) != {left, right}:
            raise TdplayError("export_mat: all records must be games between the same two agents")
        rp = replay_verified(game, rec)
        col_of_seat = [0 if rec["seats"][seat] == left else 1 for seat in (0, 1)]
        w = rec["winner"]
        pts = int(abs(rec["returns"][w])) if w is not None else 0
        lines += _game_block(g, (left, right), (score[left], score[right]), rp.decisions(), col_of_seat,
                             col_of_seat[w] if w is not None else None, pts, dice)
        if w is not None:
            score[rec["seats"][w]] += pts
    return "\n".join(lines) + "\n"


def _export_match(game: Any, rec: dict[str, Any], dice: Callable[[Any], Any]) -> str:
    """One match record as a Jellyfish file: seat 0 in the left column, a game per opening roll."""
    rp = replay_verified(game, rec)
    games: list[list[Any]] = []            # the decision steps of each game
    starts: list[Any] = []                 # each game's first state (its score)
    for st in rp.steps:
        if st.player < 0 and st.before.pos.turn < 0:        # an opening roll: a game begins
            games.append([])
            starts.append(st.before)
        elif st.player >= 0:
            games[-1].append(st)
    L = game.match_length
    lines = [f" {L} point match", ""]
    for k, (steps, first) in enumerate(zip(games, starts)):
        if k + 1 < len(starts):
            nxt = starts[k + 1].score
            won = [nxt[p] - first.score[p] for p in (0, 1)]
            w = 0 if won[0] > 0 else 1
            pts, last = won[w], False
        else:
            end = rp.final
            w = rec["winner"]
            pts = end.cube if end.dropped >= 0 else int(abs(game.base.outcome(end.pos).returns[0])) * end.cube
            last = True
        lines += _game_block(k + 1, tuple(rec["seats"]), first.score, steps, (0, 1), w, pts, dice, and_match=last)
    return "\n".join(lines) + "\n"


EXPORTS = {"mat": RecordExport(write=export_mat, suffix=".mat", per_pair=True)}
MATCH_EXPORTS = {"mat": RecordExport(write=export_mat, suffix=".mat", per_record=True)}   # a match per file
