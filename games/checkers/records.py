"""Checkers records as PDN (Portable Draughts Notation), the format draughts programs read.

Declared as the game's ``records`` capability (``engine.game.RecordExport``); the writer works for any
two-player record whose moves are in the game's notation.
"""
from __future__ import annotations

from typing import Any, Iterable, Sequence

from engine.game import Game, RecordExport
from engine.records import seat_names, replay_verified



def _pdn_tag(value: Any) -> str:
    return str(value).replace("\\", "\\\\").replace('"', "'")


def export_pdn(game: Game, records: Iterable[dict[str, Any]], event: str = "tdplay arena",
               side_names: Sequence[str] = ("Black", "White"), verify: bool = True) -> str:
    """Records as PDN (Portable Draughts Notation); seat 0 is ``side_names[0]`` (Black moves first)."""
    out = []
    for rec in records:
        rp = replay_verified(game, rec) if verify else None
        names = seat_names(rec)
        w = rec["winner"]
        result = "1/2-1/2" if w is None else ("1-0" if w == 0 else "0-1")
        tags = [("Event", event), ("Round", rec["id"]), (side_names[0], names[0]), (side_names[1], names[1]),
                ("Result", result), ("Termination", rec["reason"])]
        if rec.get("opening") is not None:
            tags += [("SetUp", "1"), ("FEN", rec["opening"])]
        lines = [f'[{k} "{_pdn_tag(v)}"]' for k, v in tags]
        first = game.current_player(rp.initial) if rp is not None else 0
        body, ply = [], 0 if first != 1 else 1
        for text in rec["moves"]:
            num = ply // 2 + 1
            if ply % 2 == 0:
                body.append(f"{num}. {text}")
            elif not body:
                body.append(f"{num}... {text}")
            else:
                body.append(text)
            ply += 1
        body.append(result)
        text, line = [], ""
        for tok in body:  # wrap at 80 columns
            if line and len(line) + 1 + len(tok) > 79:
                text.append(line)
                line = tok
            else:
                line = f"{line} {tok}" if line else tok
        text.append(line)
        out.append("\n".join(lines) + "\n\n" + "\n".join(text) + "\n")
    return "\n".join(out)


EXPORTS = {"pdn": RecordExport(write=export_pdn, suffix=".pdn")}
