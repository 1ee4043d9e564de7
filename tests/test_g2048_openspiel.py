"""Cross-check against OpenSpiel's ``2048`` (used only as an oracle).

OpenSpiel cannot be set to an arbitrary board (its state serialises as a move history), so both
games are driven in lockstep: random games are played in OpenSpiel, every chance outcome it applies
(action ``2*cell + (0 for a 2, 1 for a 4)``) is mirrored into ours, and at every decision node all 4
directions (OpenSpiel ids 0..3 = up, right, down, left, the same as ours) are compared: legality,
the afterstate board (``observation_tensor`` = the 16 tile values row-major) and the reward.
``max_tile=131072`` keeps OpenSpiel from ending the game at 2048; OpenSpiel also ends a game at
that tile, which no random game reaches. Boards from random play hold small tiles only; the
kernel-vs-reference test covers big tiles and the cap.

Known OpenSpiel discrepancy: its ``legal_actions`` sometimes omits a move that its own
``apply_action`` shows to change the board (e.g. a column ``2 8 8 2`` moving up merges the 8s, yet
"up" is not listed), and it can then end a game that still has a move. The afterstates and rewards
of all four directions are therefore compared through OpenSpiel's transitions, and its legal list
is only required to be a subset of ours.
"""
from __future__ import annotations

import numpy as np
import pytest

from games.g2048 import kernels as B
from games.g2048.game import G2048

pyspiel = pytest.importorskip("pyspiel")


def _os_board(state) -> int:
    vals = [int(v) for v in state.observation_tensor(0)]
    return B.from_cells(v.bit_length() - 1 if v else 0 for v in vals)


def _cross_check(n_boards: int, seed: int) -> dict[str, int]:
    os_game = pyspiel.load_game("2048", {"max_tile": 131072})
    ours = G2048()
    rng = np.random.default_rng(seed)
    checked = 0
    games = 0
    stats = {"missed": 0, "early_end": 0}
    while checked < n_boards:
        games += 1
        st = os_game.new_initial_state()
        s = ours.state(0, chance=True)
        while not st.is_terminal():
            if st.is_chance_node():
                if not s.chance:  # OpenSpiel's start is two chance nodes in a row; ours spawns both at once
                    assert s.score == 0 and len([c for c in B.cells(s.board) if c]) == 1
                    s = s._replace(chance=True)
                actions, probs = zip(*st.chance_outcomes())
                # OpenSpiel's chance distribution equals ours
                mine = {(c[0] * 2 + c[1] - 1): p for c, p in ours.chance_outcomes(s)}
                assert mine.keys() == set(actions)
                assert all(abs(mine[a] - p) < 1e-9 for a, p in zip(actions, probs))
                a = int(rng.choice(actions, p=np.asarray(probs) / sum(probs)))
                st.apply_action(a)
                s = ours.apply_chance(s, (a // 2, a % 2 + 1))
                assert _os_board(st) == s.board
                continue
            assert _os_board(st) == s.board
            os_legal = set(st.legal_actions())
            ours_legal = set(ours.legal_moves(s))
            for d in range(4):
                a, r = B.move_int(s.board, d)
                child = st.clone()
                child.apply_action(d)  # OpenSpiel's own transition, whether or not it lists d as legal
                assert _os_board(child) == a, (hex(s.board), d)
                if a != s.board:
                    assert child.rewards()[0] == r, (hex(s.board), d)
                assert (a != s.board) == (d in ours_legal)
            # OpenSpiel's legal list can miss a move that does change the board (seen: column
            # 2,8,8,2 moving up); it never lists a no-op move
            assert os_legal <= ours_legal, (hex(s.board), os_legal)
            stats["missed"] += len(ours_legal - os_legal)
            checked += 1
            d = int(rng.choice(sorted(os_legal)))
            st.apply_action(d)
            s = ours.afterstate(s, d)
        if ours.current_player(s) != -2:
            stats["early_end"] += 1  # OpenSpiel ended the game on its (incomplete) legal list
        assert st.returns()[0] == s.score
    stats["games"] = games
    return stats


def test_openspiel_cross_check_10k_boards():
    stats = _cross_check(10_000, seed=2048)
    assert stats["games"] > 10


@pytest.mark.slow
def test_openspiel_cross_check_100k_boards():
    _cross_check(100_000, seed=99)
