"""Shared helpers for the backgammon tests (positions from random games, self-play and random boards)."""
from __future__ import annotations

import os
import shutil

import numpy as np

from games.backgammon import Backgammon
from games.backgammon.game import rows_of

G = Backgammon()

# the GNU Backgammon program (Debian installs it in /usr/games), for the slow checks against it
GNUBG = shutil.which("gnubg") or ("/usr/games/gnubg" if os.path.exists("/usr/games/gnubg") else None)


def pos(me: dict, opp: dict, dice=(3, 1), turn: int = 0):
    """A decision state: ``me`` / ``opp`` map points (mover's numbering, 25 = bar) to counts; ``opp``
    points are given in the *mover's* numbering too, as on a printed board."""
    rows = np.zeros((2, 25), np.int8)
    for q, n in me.items():
        rows[turn][24 if q in (25, "bar") else q - 1] = n
    for q, n in opp.items():
        rows[1 - turn][24 if q in (0, "bar") else 24 - q] = n
    return G.state_from_rows(rows, turn, dice)


def random_game_states(rng, games: int):
    """Decision states of uniformly random games."""
    from engine.game import play_random_game
    return [s for _ in range(games) for s in play_random_game(G, rng) if G.current_player(s) >= 0]


def pubeval_game_states(rng, games: int):
    """Decision states of pubeval-vs-pubeval games (realistic self-play positions)."""
    from eval.arena import play_game
    from games.backgammon.agents import make_pubeval_agent

    agent = make_pubeval_agent(G)
    out = []
    for _ in range(games):
        play_game(G, [agent, agent], rng, [rng, rng], record_moves=False,
                  on_move=lambda state, move, player: out.append(state))
    return out


def random_board_states(rng, n: int):
    """Random legal boards, biased towards races, bear-offs and checkers on the bar."""
    out = []
    while len(out) < n:
        rows = np.zeros((2, 25), np.int8)
        occupied = set()  # player-0 point indices taken
        for p in range(2):
            k = int(rng.integers(1, 16))
            home = rng.random() < 0.4
            for _ in range(k):
                if rng.random() < 0.08:
                    rows[p][24] += 1
                    continue
                for _try in range(10):
                    i = int(rng.integers(0, 6 if home else 24))
                    absi = i if p == 0 else 23 - i
                    if absi in occupied and rows[p][i] == 0:
                        continue
                    rows[p][i] += 1
                    break
            occupied |= {i if p == 0 else 23 - i for i in range(24) if rows[p][i]}
        if rows[0].sum() == 0 or rows[1].sum() == 0:
            continue
        turn = int(rng.integers(2))
        d = (int(rng.integers(1, 7)), int(rng.integers(1, 7)))
        out.append(G.state_from_rows(rows, turn, d))
    return out


def gnubg_result_boards(state):
    """Resulting positions of gnubg_nn.moves as our 50-byte boards (empty set = no legal play)."""
    import gnubg_nn

    from games.backgammon.game import gnubg_board

    m = state.turn
    keys = gnubg_nn.moves(gnubg_board(state), state.dice[0], state.dice[1])
    res = set()
    for k in keys:
        opp, me = gnubg_nn.board_from_position_key(k)
        r = np.zeros((2, 25), np.int8)
        r[m], r[1 - m] = me, opp
        res.add(r.tobytes())
    return res


def our_result_boards(state):
    return {mv.board for mv in G.legal_moves(state)}


def cross_check(states):
    """Return the list of mismatching states (gnubg's empty tuple = our single pass)."""
    bad = []
    for s in states:
        mine = G.legal_moves(s)
        ours = {mv.board for mv in mine}
        theirs = gnubg_result_boards(s)
        if not theirs:
            ok = len(mine) == 1 and not mine[0].steps and mine[0].board == s.board
        else:
            ok = ours == theirs and len(ours) == len(mine)
        if not ok:
            bad.append(s)
    return bad


def rows_key(board):
    return rows_of(board)
