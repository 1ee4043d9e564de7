"""Cross-check against OpenSpiel's ``checkers`` (test oracle only).

OpenSpiel splits a jump chain into one action per jump; a full move is the sequence of actions
until the player changes. Its board has player 0 ('o', it calls them White) at the bottom moving
up, ours has player 0 (Black) at the top moving down: OpenSpiel (row, col) is our (7-row, 7-col),
a 180-degree rotation, and OpenSpiel's player 0 is our player 0. We compare, at every position of
random games, the set of full-move paths (every path, duplicates included), the board after each
move, and the end of the game with ``Checkers(rules="openspiel")`` (draw after 40 plies without
a capture).
"""
from __future__ import annotations

import functools

import numpy as np
import pytest

pyspiel = pytest.importorskip("pyspiel")

from games.checkers import Checkers  # noqa: E402

G = Checkers(rules="openspiel")
OS = pyspiel.load_game("checkers")


def _sq(alg: str) -> int:
    """OpenSpiel square name such as 'a3' -> our square 1-32."""
    col, row = ord(alg[0]) - ord("a"), 8 - int(alg[1:])
    r, c = 7 - row, 7 - col
    return 4 * r + c // 2 + 1


def _full_moves(st, player, prefix, out):
    for a in st.legal_actions():
        text = st.action_to_string(player, a)
        path = prefix + ((_sq(text[:2]),) if not prefix else ()) + (_sq(text[2:]),)
        child = st.child(a)
        if not child.is_terminal() and child.current_player() == player:
            _full_moves(child, player, path, out)
        else:
            out[path] = child


def _masks(st) -> tuple[int, int, int]:
    """OpenSpiel's board as our (black, white, kings) masks: the adapter's one mapping of its
    orientation, so the cross-check below also checks the adapter."""
    return _bridge().board_key(st)


@functools.lru_cache(maxsize=1)
def _bridge():
    from games.checkers.openspiel_bridge import CheckersBridge
    return CheckersBridge()


def _check_games(n_games: int, seed: int) -> int:
    rng = np.random.default_rng(seed)
    positions = 0
    for _ in range(n_games):
        s, st = G.new_initial_state(), OS.new_initial_state()
        while True:
            assert (s.b, s.w, s.k) == _masks(st)
            o = G.outcome(s)
            if st.is_terminal():
                assert o is not None and list(o.returns) == st.returns(), G.to_text(s)
                break
            assert o is None and s.turn == st.current_player(), G.to_text(s)
            theirs: dict = {}
            _full_moves(st, st.current_player(), (), theirs)
            ours = {m.path: m for m in G.all_paths(s)}
            assert set(ours) == set(theirs), G.to_text(s)
            positions += 1
            paths = sorted(ours)
            path = paths[int(rng.integers(len(paths)))]
            s, st = G.afterstate(s, ours[path]), theirs[path]
    return positions


def test_openspiel_agrees_on_1000_random_games():
    assert _check_games(1000, seed=2024) > 30_000


@pytest.mark.slow
def test_openspiel_agrees_on_more_games():
    _check_games(5000, seed=99)
