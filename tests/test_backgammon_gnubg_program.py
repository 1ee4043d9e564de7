"""Position and match IDs against the GNU Backgammon program (``gnubg``, 1.07.001).

``tests/data/backgammon/gnubg_ids.txt`` holds 480 ``POSITIONID:MATCHID`` texts of random states of this
project's cubeful games (money play; 3-, 5-, 7- and 11-point matches with their Crawford and
post-Crawford games) and the IDs the program shows after ``set gnubgid`` and ``show board``: it reads
every one and writes it back unchanged, except that ``set gnubgid`` does not restore a pending
double (it shows the player on roll to act, with no double offered): those differ only in those two
fields. The default run checks the recorded answers against this project's codec; where the program
is installed, a slow test asks it again on fresh states.
"""
from __future__ import annotations

import dataclasses
import os
import re
import subprocess

import numpy as np
import pytest

from engine.game import CHANCE, TERMINAL
from engine.registry import load_game
from backgammon_helpers import GNUBG
from games.backgammon.matchid import decode_match_id

DATA = os.path.join(os.path.dirname(__file__), "data", "backgammon", "gnubg_ids.txt")


def _pairs() -> list[tuple[str, str]]:
    with open(DATA) as f:
        return [tuple(ln.split()) for ln in f if ln.strip() and not ln.startswith("#")]


def _differing(ours: str, theirs: str) -> set[str]:
    a, b = decode_match_id(ours.split(":")[1]), decode_match_id(theirs.split(":")[1])
    return {f.name for f in dataclasses.fields(a) if getattr(a, f.name) != getattr(b, f.name)}


def _check(pairs: list[tuple[str, str]]) -> dict[str, int]:
    """Every pair agrees, or differs by gnubg's dropped pending double alone; our codec reads ours back."""
    counts = {"same": 0, "offered": 0, "crawford": 0, "post": 0}
    games: dict[int, object] = {}
    for ours, theirs in pairs:
        pid, mid = ours.split(":")
        info = decode_match_id(mid)
        L = info.match_length
        g = games.setdefault(L, load_game("backgammon", match=L) if L else load_game("backgammon", cube="money"))
        s = g.from_text(ours)
        assert ":".join(g.to_text(s).split(":")[:2]) == ours
        if ours == theirs:
            counts["same"] += 1
        else:
            assert theirs.split(":")[0] == pid and info.double_offered, (ours, theirs)
            assert _differing(ours, theirs) == {"double_offered", "turn"}, (ours, theirs)
            counts["offered"] += 1
        counts["crawford"] += bool(info.crawford)
        counts["post"] += bool(L and not info.crawford and L - 1 in info.score)
    return counts


def test_the_program_reads_our_ids_as_we_write_them():
    counts = _check(_pairs())
    assert counts["same"] + counts["offered"] == 480 and counts["same"] >= 400
    assert counts["crawford"] >= 50 and counts["post"] >= 50


def _random_ids(seed: int, per_kind: int = 40) -> list[str]:
    """IDs of states of random games (money play and matches), the kinds of state mixed."""
    rng = np.random.default_rng(seed)
    pool: dict[tuple[int, str], list[str]] = {}
    for L, games in ((0, 8), (3, 10), (5, 6), (7, 4)):
        g = load_game("backgammon", match=L) if L else load_game("backgammon", cube="money")
        for _ in range(games):
            s, n = g.new_initial_state(), 0
            while g.current_player(s) != TERMINAL and n < 3000:
                n += 1
                parts = g.to_text(s).split(":")
                if len(parts) >= 2 and len(parts[1]) == 12:
                    kind = "post" if L and g.post_crawford(s) else "crawford" if s.crawford else "plain"
                    pool.setdefault((L, kind), []).append(parts[0] + ":" + parts[1])
                if g.current_player(s) == CHANCE:
                    s = g.sample_chance(s, rng)
                else:
                    ms = g.legal_moves(s)
                    s = g.afterstate(s, ms[rng.integers(len(ms))])
    out = []
    for key in sorted(pool):
        ids = sorted(set(pool[key]))
        out += [ids[i] for i in sorted(rng.choice(len(ids), min(len(ids), per_kind), replace=False))]
    return out


def ask_gnubg(ids: list[str], binary: str) -> list[tuple[str, str]]:
    """(ID, the program's Position ID:Match ID after ``set gnubgid ID``) for each ID."""
    script = "".join(f"set gnubgid {i}\nshow board\n" for i in ids)
    out = subprocess.run([binary, "-t", "-q"], input=script, capture_output=True, text=True, timeout=300).stdout
    lines, res, k = out.splitlines(), [], 0
    while k < len(lines):
        m = re.match(r"Setting GNUbg ID (\S+)", lines[k])
        if not m:
            k += 1
            continue
        j = k + 1
        while "Position ID" not in lines[j]:
            j += 1
        res.append((m.group(1), lines[j].split(":", 1)[1].strip() + ":" + lines[j + 1].split(":", 1)[1].strip()))
        k = j + 2
    return res


@pytest.mark.slow
@pytest.mark.skipif(GNUBG is None, reason="the GNU Backgammon program is not installed")
def test_the_program_reads_fresh_ids_as_we_write_them():
    ids = _random_ids(seed=11)
    pairs = ask_gnubg(ids, GNUBG)
    assert [a for a, _ in pairs] == ids
    counts = _check(pairs)
    assert counts["same"] >= 0.8 * len(ids) and counts["post"] >= 20
