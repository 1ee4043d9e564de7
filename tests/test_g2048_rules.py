"""2048 rules: kernels vs the pure-Python reference, ASCII scenarios, the Game API, text."""
from __future__ import annotations

import numpy as np
import pytest

from engine.game import CHANCE, TERMINAL, IllegalMoveError, InvalidPositionError, TdplayError, play_random_game
from engine.registry import load_game
from games.g2048 import kernels as B
from games.g2048 import reference as R
from games.g2048.game import G2048, G2048State

UP, RIGHT, DOWN, LEFT = 0, 1, 2, 3


@pytest.fixture(scope="module")
def game() -> G2048:
    return load_game("2048")


def grid(text: str) -> int:
    """ASCII grid -> board (4 lines of 4 tiles, '.' empty)."""
    return G2048().from_text(text).board


def show(board: int) -> str:
    return G2048().render(G2048State(board)).rsplit("\n", 1)[0]


def row_move(tiles: str, d: int) -> tuple[str, int]:
    """Move a single top row, e.g. row_move('2 2 2 .', LEFT) -> ('4 2 . .', 4)."""
    b = grid(tiles + "\n. . . .\n. . . .\n. . . .")
    a, r = B.move_int(b, d)
    toks = [str(1 << e) if e else "." for e in B.cells(a)[:4]]
    return " ".join(toks), r


# ------------------------------------------------------------------------------------------------
# kernels against the reference
# ------------------------------------------------------------------------------------------------
def test_kernel_matches_reference_on_random_boards():
    rng = np.random.default_rng(12)
    uniform = [int(hi) << 32 | int(lo) for hi, lo in rng.integers(0, 2**32, (3000, 2))]
    sparse = []  # boards with few distinct exponents, so merges (and 32768 pairs) are frequent
    for _ in range(3000):
        vals = rng.choice([0, 0, 1, 2, 14, 15], 16) if rng.random() < 0.5 else rng.integers(0, 4, 16)
        sparse.append(B.from_cells(vals))
    played = [int(b) for b in B.random_boards_kernel(4000, 3, B.TABLES)]
    boards = uniform + sparse + played
    dirs = np.tile(np.arange(4), len(boards))
    arr = np.repeat(np.array(boards, np.uint64), 4)
    out_a = np.zeros_like(arr)
    out_r = np.zeros(arr.shape[0], np.int64)
    B.move_many(arr, dirs, B.TABLES, out_a, out_r)
    for i in range(arr.shape[0]):
        ref = R.ref_move(int(arr[i]), int(dirs[i]))
        assert (int(out_a[i]), int(out_r[i])) == ref, (hex(int(arr[i])), int(dirs[i]))
    # legal masks agree with "the move changes the board"
    for b in boards[:2000]:
        want = sum(1 << d for d in range(4) if R.ref_move(b, d)[0] != b)
        assert B.legal_mask_int(b) == want


def test_row_tables_cover_every_row():
    t = B.TABLES
    rng = np.random.default_rng(0)
    for row in rng.integers(0, 65536, 3000):
        line = [1 << e if e else 0 for e in ((int(row) >> (4 * j)) & 15 for j in range(4))]
        left, rl = R.slide_line_towards_start(line)
        right, rr = R.slide_line_towards_start(line[::-1])
        enc = lambda vals: sum((v.bit_length() - 1 if v else 0) << (4 * j) for j, v in enumerate(vals))  # noqa: E731
        assert int(t[0, row]) == enc(left) and int(t[2, row]) == rl
        assert int(t[1, row]) == enc(right[::-1]) and int(t[3, row]) == rr


def test_transpose_and_mirrors():
    rng = np.random.default_rng(1)
    for hi, lo in rng.integers(0, 2**32, (200, 2)):
        b = int(hi) << 32 | int(lo)
        c = B.cells(b)
        tr = [c[4 * (i % 4) + i // 4] for i in range(16)]
        assert B.cells(int(B.transpose(np.uint64(b)))) == tr
        assert B.cells(int(B.mirror_cols(np.uint64(b)))) == [c[4 * (i // 4) + 3 - i % 4] for i in range(16)]
        assert B.cells(int(B.mirror_rows(np.uint64(b)))) == [c[4 * (3 - i // 4) + i % 4] for i in range(16)]


# ------------------------------------------------------------------------------------------------
# scenarios
# ------------------------------------------------------------------------------------------------
def test_scenarios_rows():
    assert row_move("2 2 2 2", LEFT) == ("4 4 . .", 8)
    assert row_move("2 2 2 2", RIGHT) == (". . 4 4", 8)
    assert row_move("4 4 8 .", LEFT) == ("8 8 . .", 8)
    assert row_move("2 2 4 .", LEFT) == ("4 4 . .", 4)          # no chain merge into 8
    assert row_move("2 2 2 .", LEFT) == ("4 2 . .", 4)          # far side resolves first
    assert row_move("2 2 2 .", RIGHT) == (". . 2 4", 4)
    assert row_move(". 2 . 2", LEFT) == ("4 . . .", 4)          # merge across a gap
    assert row_move("2 4 8 16", LEFT) == ("2 4 8 16", 0)         # nothing moves
    assert row_move("8 8 16 16", LEFT) == ("16 32 . .", 48)


def test_scenario_columns():
    b = grid("2 . . 4\n2 . . .\n4 . . 4\n4 . . 8")
    a, r = B.move_int(b, UP)
    assert a == grid("4 . . 8\n8 . . 8\n. . . .\n. . . .") and r == 4 + 8 + 8
    a, r = B.move_int(b, DOWN)
    assert a == grid(". . . .\n. . . .\n4 . . 8\n8 . . 8") and r == 20


def test_illegal_noop_move(game):
    s = game.from_text("2 4 8 16\n. . . .\n. . . .\n. . . .")
    assert game.legal_moves(s) == [DOWN]
    with pytest.raises(IllegalMoveError, match="legal moves: down"):
        game.afterstate(s, LEFT)
    with pytest.raises(IllegalMoveError, match="changes nothing; legal moves: down"):
        game.parse_move(s, "left")


def test_game_end(game):
    full = game.from_text("2 4 2 4\n4 2 4 2\n2 4 2 4\n4 2 4 2")
    assert game.legal_moves(full) == [] and game.current_player(full) == TERMINAL
    o = game.outcome(full._replace(score=1234))
    assert o.returns == (1234.0,) and o.winner is None and o.reason == "no legal move"
    almost = game.from_text("2 4 2 4\n4 2 4 2\n2 4 2 4\n4 2 4 4")
    assert game.current_player(almost) == 0 and game.outcome(almost) is None
    assert game.legal_moves(almost) == [UP, RIGHT, DOWN, LEFT]
    # 2048 does not end the game
    s = game.from_text("2048 . . .\n. . . .\n. . . .\n. . . 2")
    assert game.current_player(s) == 0


def test_cap_32768_pairs_do_not_merge(game):
    assert row_move("32768 32768 . .", LEFT) == ("32768 32768 . .", 0)
    assert row_move("32768 32768 . .", RIGHT) == (". . 32768 32768", 0)
    assert row_move("16384 16384 32768 .", LEFT) == ("32768 32768 . .", 32768)
    assert row_move("32768 32768 2 2", LEFT) == ("32768 32768 4 .", 4)
    s = game.from_text("32768 32768 . .\n. . . .\n. . . .\n. . . .")
    assert game.legal_moves(s) == [RIGHT, DOWN]
    # a board that is all 32768 has no move: the game is over, nothing overflows
    capped = game.from_text("\n".join(["32768 32768 32768 32768"] * 4))
    assert game.current_player(capped) == TERMINAL
    assert game.to_text(capped) == "f" * 16


# ------------------------------------------------------------------------------------------------
# chance
# ------------------------------------------------------------------------------------------------
def test_chance_outcomes(game):
    s = game.from_text("2 . . .\n. 4 . .\n. . . .\n. . . 8")
    a = game.afterstate(s, LEFT)
    assert game.current_player(a) == CHANCE and a.chance
    outs = game.chance_outcomes(a)
    n_empty = B.cells(a.board).count(0)
    assert len(outs) == 2 * n_empty
    assert abs(sum(p for _, p in outs) - 1.0) < 1e-12
    dist = {}
    for c, p in outs:
        nxt = game.apply_chance(a, c)
        assert nxt.chance is False and nxt.score == a.score
        dist[nxt.board] = dist.get(nxt.board, 0.0) + p
    ref = R.ref_spawn_distribution(a.board)
    assert dist.keys() == ref.keys() and all(abs(dist[k] - ref[k]) < 1e-12 for k in ref)
    with pytest.raises(TdplayError):
        game.apply_chance(a, (0, 1))   # cell 0 is occupied
    with pytest.raises(TdplayError):
        game.chance_outcomes(s)        # not a chance node


def test_spawn_probabilities(game):
    a = game.from_text("2 4 2 4\n4 2 4 2\n2 4 . .\n4 2 4 2 chance")
    rng = np.random.default_rng(7)
    n = 20000
    counts: dict[tuple[int, int], int] = {}
    for _ in range(n):
        nxt = game.sample_chance(a, rng)
        diff = nxt.board ^ a.board
        cell = (diff.bit_length() - 1) // 4
        counts[(cell, diff >> (4 * cell))] = counts.get((cell, diff >> (4 * cell)), 0) + 1
    assert set(counts) == {(10, 1), (10, 2), (11, 1), (11, 2)}
    for (cell, e), k in counts.items():
        p = (0.9 if e == 1 else 0.1) / 2
        assert abs(k / n - p) < 4 * (p * (1 - p) / n) ** 0.5 + 1e-3


def test_numba_spawn_distribution():
    starts = [int(B.random_boards_kernel(1, seed, B.TABLES)[0]) for seed in range(3000)]
    cells = [c for b in starts for c in B.cells(b) if c]
    assert all(len([c for c in B.cells(b) if c]) == 2 for b in starts)  # two spawned tiles
    frac4 = cells.count(2) / len(cells)
    assert abs(frac4 - 0.1) < 0.02
    pos = np.zeros(16)
    for b in starts:
        for i, c in enumerate(B.cells(b)):
            pos[i] += c > 0
    assert pos.min() > 0.5 * pos.mean()


def test_initial_state_and_random_game(game):
    s = game.new_initial_state(np.random.default_rng(3))
    assert not s.chance and s.score == 0 and len([c for c in B.cells(s.board) if c]) == 2
    assert game.new_initial_state(np.random.default_rng(3)) == s
    states = play_random_game(game, np.random.default_rng(4))
    end = states[-1]
    assert game.current_player(end) == TERMINAL
    # the score carried in the state is the sum of the move rewards along the game
    total = 0
    for prev, nxt in zip(states, states[1:]):
        if not prev.chance:
            m = [d for d in game.legal_moves(prev) if game.afterstate(prev, d, check=False).board == nxt.board][0]
            total += game.move_reward(prev, m)
    assert game.outcome(end).returns == (float(total),) == (float(end.score),)
    assert len([s for s in states if not s.chance]) - 1 <= game.max_game_length


def test_afterstate_purity_and_key(game):
    s = game.from_text("2 2 . .\n. . . .\n. . . .\n. . . 4")
    before = (s.board, s.score, s.chance)
    a = game.afterstate(s, LEFT)
    assert (s.board, s.score, s.chance) == before
    assert a.score == 4 and game.move_reward(s, LEFT) == 4.0
    assert game.key(a) == game.key(a._replace(score=999)) != game.key(a._replace(chance=False))


# ------------------------------------------------------------------------------------------------
# moves and text
# ------------------------------------------------------------------------------------------------
def test_format_and_parse_moves(game):
    s = game.from_text("2 . . .\n. . . .\n. . . .\n. . . .")
    assert game.legal_moves(s) == [RIGHT, DOWN]
    for m in game.legal_moves(s):
        assert game.parse_move(s, game.format_move(s, m)) == m
    assert game.parse_move(s, "R") == RIGHT and game.parse_move(s, " Down ") == DOWN
    assert game.parse_move(s, "s") == DOWN and game.parse_move(s, "d") == DOWN
    t = game.from_text(". . . .\n. . . .\n. . . .\n. . . 2")
    assert game.parse_move(t, "w") == UP and game.parse_move(t, "a") == LEFT and game.parse_move(t, "u") == UP
    with pytest.raises(IllegalMoveError, match="legal moves: right, down"):
        game.parse_move(s, "sideways")
    with pytest.raises(IllegalMoveError, match="legal moves: right, down"):
        game.parse_move(s, "up")


def test_text_round_trip(game):
    states = play_random_game(game, np.random.default_rng(5))
    for s in states[::7] + [states[-1]]:
        assert game.from_text(game.to_text(s)) == s
        grid_text = game.render(s).rsplit("\n", 1)[0]
        assert game.from_text(grid_text).board == s.board
    s = game.from_text("0123456789abcdef")
    assert B.cells(s.board) == list(range(16)) and game.to_text(s) == "0123456789abcdef"
    assert game.from_text("1100000000000000 score=4 chance") == G2048State(0x11, 4, True)
    g = game.from_text("2 4 . .\n0 . . .\n. . . 32768\n. . . .\nscore=12")
    assert g.score == 12 and B.cells(g.board)[:2] == [1, 2] and B.cells(g.board)[11] == 15


@pytest.mark.parametrize("text, match", [
    ("", "empty"),
    ("123", "16 hex digits"),
    ("0123456789abcdeg", "16 hex digits"),
    ("2 2 2\n. . . .\n. . . .\n. . . .", "row 1 .* 3 tiles"),
    ("2 2 2 2\n. . . .\n. . . .", "4 rows"),
    ("3 . . .\n. . . .\n. . . .\n. . . .", "3 is not a tile"),
    ("65536 . . .\n. . . .\n. . . .\n. . . .", "not a tile"),
    ("x . . .\n. . . .\n. . . .\n. . . .", "'x' is not a tile value"),
    ("1100000000000000 score=abc", "bad 2048 score"),
    ("1100000000000000 banana", "unexpected 'banana'"),
    ("1111111111111111 chance", "at least one empty cell"),
])
def test_malformed_text(game, text, match):
    with pytest.raises(InvalidPositionError, match=match):
        game.from_text(text)


def test_preset_kernels_file_is_current():
    from pathlib import Path

    from games.g2048.ntuple import generate_preset_kernels
    path = Path(__file__).resolve().parents[1] / "games" / "g2048" / "_preset_kernels.py"
    assert path.read_text() == generate_preset_kernels(), "regenerate games/g2048/_preset_kernels.py"
