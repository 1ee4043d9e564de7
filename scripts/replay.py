"""``tdplay replay FILE GAME_NO``: show a recorded arena game move by move and verify it."""
from __future__ import annotations

import sys
import time

from engine.game import CHANCE, TdplayError


def run_replay(path: str, game_no: int, boards: bool = True, delay: float = 0.0, export: str | None = None,
               stream=None) -> int:
    from engine.registry import load_game
    from eval.records import describe, export_formats, export_records, load_record, replay
    out = stream or sys.stdout
    if delay < 0 or delay != delay:
        raise TdplayError(f"--delay must be a number of seconds >= 0, got {delay}")
    header, rec = load_record(path, game_no)
    game = load_game(header["game"], **header.get("game_params", {}))
    formats = export_formats(game)
    if export and export not in formats:
        have = (f"its format{'s' * (len(formats) > 1)}: {', '.join(formats)}" if formats
                else "it has no export format")
        raise TdplayError(f"--export {export}: {header['game']} records do not export as {export} ({have})")
    rp = replay(game, rec)
    if export:
        text = export_records(game, export, [rec])
        out.write(text)
        return 0 if rp.ok else 1
    print(describe(rec), file=out)
    if rec.get("opening") is not None:
        print(f"opening: {rec['opening']}", file=out)
    if boards:
        print(game.render(rp.initial), file=out)
    n = 0
    for st in rp.steps:
        if st.player == CHANCE:
            continue
        n += 1
        seat = rec["seats"][st.player] if len(rec["seats"]) > st.player else "?"
        print(f"\n{n:3d}. seat {st.player} ({seat}): {st.text}", file=out)
        if boards:
            print(game.render(st.after), file=out)
        if delay:
            out.flush()
            time.sleep(delay)
    o = game.outcome(rp.final)
    if o is not None:
        print(f"\nend: {o.reason}; returns {list(o.returns)}", file=out)
    if rec.get("error"):
        print(f"\nend: {rec['error']}", file=out)
    if rp.ok:
        print("replay verified: it reaches the recorded outcome", file=out)
        return 0
    raise TdplayError(f"replay of game {game_no} does not match its record: {'; '.join(rp.problems)}")
