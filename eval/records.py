"""Recorded games of an arena: reading a results file, replaying a game and exporting records in the
game's own formats (``Game.record_exports``).

Replaying is game-agnostic and lives in ``engine.records`` (re-exported here); the formats (PDN,
Jellyfish .mat) live with their games.
"""
from __future__ import annotations

from typing import Any, Sequence

from engine.game import Game, TdplayError
from engine.records import Replay, Step, describe, replay, replay_verified, seed_rng  # noqa: F401
from eval.summary import read_results


def load_record(path: str, game_no: int) -> tuple[dict[str, Any], dict[str, Any]]:
    """(header, record) of game number ``game_no`` (its ``id``) in a results file."""
    header, records = read_results(path)
    if header is None:
        raise TdplayError(f"{path}: empty results file")
    if any(r.get("type") == "batch" for r in records):
        raise TdplayError(f"{path}: a scores run's results (batches of games with their scores and lengths, "
                          "no moves): there is no game to replay")
    for r in records:
        if r["id"] == game_no:
            return header, r
    ids = sorted(r["id"] for r in records)
    span = f"{ids[0]}..{ids[-1]}" if ids else "none"
    raise TdplayError(f"{path}: no game {game_no} (recorded games: {len(ids)}, numbers {span})")


def export_formats(game: Game) -> list[str]:
    """The names of the formats the game's records export to."""
    return sorted(game.record_exports())


def export_records(game: Game, fmt: str, records: Sequence[dict[str, Any]]) -> str:
    """``records`` written in the game's format ``fmt`` (each one replayed and verified first)."""
    exports = game.record_exports()
    if fmt not in exports:
        have = ", ".join(sorted(exports)) or "none"
        raise TdplayError(f"{game.name} records do not export as {fmt!r} (its formats: {have})")
    return exports[fmt].write(game, list(records))
