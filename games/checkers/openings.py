"""Openings for checkers matches and self-play.

* ``acf_ballots()`` — the ACF three-move list (``data/acf_3move.txt``): 174 numbered openings, 156 of
  them the official tournament deck, 18 barred. This is what matches are played from.
* ``four_move_ballots()`` — each deck ballot followed by one of White's replies
  (``data/acf_4move.txt``): a second, disjoint set of 156 balanced openings, so that a match can
  exceed the deck's 312 games without replaying a game (the searches are deterministic).
* ``load_openings()`` — every distinct 3-ply opening (``data/openings_3ply.txt``, perft(3) = 302) with
  a depth-10 score; the self-play learner draws its starting positions from the balanced ones.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from engine.game import TdplayError

DATA_DIR = Path(__file__).parent / "data"
DATA = DATA_DIR / "openings_3ply.txt"
ACF_DATA = DATA_DIR / "acf_3move.txt"
FOUR_MOVE_DATA = DATA_DIR / "acf_4move.txt"
DECK_STATUSES = ("deck", "deck-2003")


@dataclass(frozen=True)
class Ballot:
    """One opening of the ACF list: its number, moves (Black, White, Black) and status."""

    number: int
    moves: tuple[str, ...]
    status: str          # "deck", "deck-2003" (admitted in 2003) or "barred"
    score: int           # our depth-10 material score for White, for information

    @property
    def in_deck(self) -> bool:
        return self.status in DECK_STATUSES


def _rows(path: Path) -> list[list[str]]:
    rows = []
    for line in path.read_text().splitlines():
        if line.strip() and not line.startswith("#"):
            rows.append([f.strip() for f in line.split(";")])
    return rows


def acf_ballots(include_barred: bool = False) -> list[Ballot]:
    """The ACF three-move ballots in ACF order: the 156 of the deck, or all 174 with the barred."""
    out = []
    for number, moves, status, score in _rows(ACF_DATA):
        b = Ballot(int(number), tuple(moves.split()), status, int(score))
        if include_barred or b.in_deck:
            out.append(b)
    return out


def four_move_ballots() -> list[tuple[int, tuple[str, ...]]]:
    """(ACF number, four moves) for each deck ballot: the ballot and White's stored reply."""
    return [(int(number), tuple(moves.split())) for number, moves, _score in _rows(FOUR_MOVE_DATA)]


def match_openings() -> list[list[str]]:
    """The openings of a checkers match, as move lists: the 156 deck ballots in ACF order, then
    their 156 four-move extensions. A match plays opening k in games 2k and 2k+1 with colours
    swapped, so 312 games are exactly the deck and 624 add the four-move set."""
    return [list(b.moves) for b in acf_ballots()] + [list(m) for _, m in four_move_ballots()]


def load_openings(max_abs_score: int | None = None) -> list[list[str]]:
    """Each distinct 3-ply opening as its three moves, e.g. ``["11-15", "23-19", "8-11"]``.

    ``max_abs_score`` keeps only openings whose stored depth-10 material search score (side to
    move after the opening, i.e. White) is within that bound.
    """
    out = []
    for moves_s, score_s in _rows(DATA):
        if max_abs_score is not None and abs(int(score_s)) > max_abs_score:
            continue
        out.append(moves_s.split())
    return out


def generate(depth: int = 10) -> list[tuple[list[str], int]]:
    """Every distinct 3-ply opening from the start with its alpha-beta score (for the data file)."""
    from engine.search import Limits
    from games.checkers import Checkers
    from games.checkers.search import CheckersAlphaBeta

    g = Checkers()
    s0 = g.new_initial_state()
    rows = []
    ab = CheckersAlphaBeta(None, Limits(depth=depth), tt_bits=18, game=g)
    for m1 in g.legal_moves(s0):
        s1 = g.afterstate(s0, m1)
        for m2 in g.legal_moves(s1):
            s2 = g.afterstate(s1, m2)
            for m3 in g.legal_moves(s2):
                s3 = g.afterstate(s2, m3)
                ab.reset()
                r = ab.search(s3)
                rows.append(([str(m1), str(m2), str(m3)], r.value))
    return rows


def generate_four_move(seed: int = 1, depth: int = 10, max_abs_score: int = 30,
                       limit: int | None = None) -> list[tuple[int, list[str], int]]:
    """For each deck ballot, one White reply drawn uniformly (numpy ``default_rng(seed)``, in ACF
    order) among the replies whose depth-``depth`` material score for Black stays within
    ``max_abs_score`` (no reply that simply drops a man) and whose position no earlier row reached
    (ballots transpose); rows (ACF number, moves, score).
    ``limit`` stops after that many ballots (the rows are those of the full run's start)."""
    import numpy as np

    from engine.search import Limits
    from games.checkers import Checkers
    from games.checkers.search import CheckersAlphaBeta

    g = Checkers()
    ab = CheckersAlphaBeta(None, Limits(depth=depth), tt_bits=18, game=g)
    rng = np.random.default_rng(seed)
    rows = []
    seen: set[str] = set()
    for b in acf_ballots()[:limit]:
        s = g.opening_state(b.moves)
        cands = []
        for m in g.legal_moves(s):
            t = g.afterstate(s, m)
            if g.to_text(t) in seen:   # a transposition of an earlier row's position
                continue
            ab.reset()
            v = ab.search(t).value
            if abs(v) <= max_abs_score:
                cands.append((str(m), v))
        if not cands:
            raise TdplayError(f"ACF ballot {b.number}: no reply within {max_abs_score}")
        m, v = cands[int(rng.integers(len(cands)))]
        seen.add(g.to_text(g.afterstate(s, g.parse_move(s, m))))
        rows.append((b.number, list(b.moves) + [m], v))
    return rows


def default_openings(game: Any) -> list[str]:
    """The game's ``default_openings`` capability, match openings as FEN: the 156 ACF three-move ballots
    in ACF order, then their 156 four-move extensions (``match_openings``). ``tdplay arena checkers``
    plays opening k in both games of pair k, colours swapped: 312 games are the ACF deck."""
    return [game.to_text(game.opening_state(moves)) for moves in match_openings()]
