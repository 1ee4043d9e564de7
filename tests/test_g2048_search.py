"""2048 expectimax, agents (through engine.registry.load_agent) and the 2048 commands."""
from __future__ import annotations

import numpy as np
import pytest

from engine.game import TERMINAL, IllegalMoveError, TdplayError
from engine.registry import load_agent, load_game
from games.g2048 import kernels as B
from games.g2048.learner import NTupleLearner
from games.g2048.ntuple import NTupleNet
from engine.search import Limits
from games.g2048.search import NTupleExpectimax
from scripts.cli import game_commands

COMMANDS = game_commands("2048")

SMALL = "0123 4567 0145"


@pytest.fixture(scope="module")
def game():
    return load_game("2048")


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    L = NTupleLearner(SMALL)
    L.play_episodes(300, seed=1)
    path = tmp_path_factory.mktemp("m") / "small.npz"
    L.save_model(str(path))
    return L, str(path)


def slow_expectimax(game, net, s, ply):
    """Obvious recursive expectimax over the Game API (values: expected future reward)."""
    def decision(state, depth):
        moves = game.legal_moves(state)
        if not moves:
            return 0.0
        return max(move_value(state, m, depth) for m in moves)

    def move_value(state, m, depth):
        a = game.afterstate(state, m)
        r = game.move_reward(state, m)
        if depth == 1:
            return r + net.value(a.board)
        return r + sum(p * decision(game.apply_chance(a, c), depth - 1) for c, p in game.chance_outcomes(a))

    return {m: move_value(s, m, ply) for m in game.legal_moves(s)}


def test_expectimax_matches_slow_python(game, trained):
    L, _ = trained
    boards = [int(b) for b in B.random_boards_kernel(400, 8, B.TABLES)]
    picks = [b for b in boards if 6 <= B.cells(b).count(0) <= 11][:6]  # a mix of open and crowded boards
    picks.append(int(game.from_text("2 4 2 4\n4 2 4 2\n2 4 2 4\n4 2 . 8").board))  # near the end
    for ply in (1, 2):
        ex = NTupleExpectimax(L.net, Limits(depth=ply))
        for b in picks:
            s = game.state(b)
            want = slow_expectimax(game, L.net, s, ply)
            got = ex.scores(b)
            for m in range(4):
                if m in want:
                    assert got[m] == pytest.approx(want[m], rel=1e-9, abs=1e-6), (ply, hex(b), m)
                else:
                    assert got[m] == -np.inf
            best = ex.best_move(b)
            assert best in game.legal_moves(s) and want[best] == pytest.approx(max(want.values()), rel=1e-12)


def test_expectimax_ply3_on_one_board(game, trained):
    L, _ = trained
    s = game.from_text("2 4 8 16\n4 8 16 2\n2 . 4 .\n. . 2 .")
    want = slow_expectimax(game, L.net, s, 3)
    ex = NTupleExpectimax(L.net, Limits(depth=3))
    got = ex.scores(s.board)
    for m, v in want.items():
        assert got[m] == pytest.approx(v, rel=1e-9, abs=1e-6)
    # a second call is answered from the cache and agrees
    assert ex.scores(s.board) == got and ex.stats[1] > 0


def test_expectimax_bad_params(trained):
    with pytest.raises(TdplayError, match="ply"):
        NTupleExpectimax(trained[0].net, Limits(depth=7))


def test_ntuple_agent_via_registry_plays_legal_moves(game, trained):
    _, path = trained
    for ply in (1, 2):
        agent = load_agent(game, f"ntuple:model={path},ply={ply}")
        rng = np.random.default_rng(ply)
        agent.reset(game, 0, rng)
        s = game.new_initial_state(rng)
        for _ in range(40):
            if game.current_player(s) == TERMINAL:
                break
            m = agent.act(s)
            assert m in game.legal_moves(s)
            s = game.sample_chance(game.afterstate(s, m), rng)
    with pytest.raises(IllegalMoveError):
        agent.act(game.afterstate(game.from_text("2 2 . .\n. . . .\n. . . .\n. . . ."), 3))


def test_agent_spec_errors(game, trained, tmp_path):
    with pytest.raises(TdplayError, match="model"):
        load_agent(game, "ntuple")
    with pytest.raises(TdplayError, match="ply"):
        load_agent(game, f"ntuple:model={trained[1]},ply=7")
    with pytest.raises(TdplayError, match="not an integer"):
        load_agent(game, f"ntuple:model={trained[1]},ply=two")
    with pytest.raises(TdplayError, match="unknown parameter"):
        load_agent(game, f"ntuple:model={trained[1]},depth=2")
    bad = tmp_path / "bad.npz"
    bad.write_bytes(b"PK\x03\x04 truncated")
    with pytest.raises(TdplayError):
        load_agent(game, f"ntuple:model={bad}")


def test_heuristic_agent_beats_random(game):
    h = load_agent(game, "heuristic")
    tuned = load_agent(game, "heuristic:empty=20,corner=0")
    assert "empty=20" in tuned.name
    scores = []
    for seed in range(4):
        rng = np.random.default_rng(seed)
        h.reset(game, 0, rng)
        s = game.new_initial_state(rng)
        while game.current_player(s) != TERMINAL:
            m = h.act(s)
            assert m in game.legal_moves(s)
            s = game.sample_chance(game.afterstate(s, m), rng)
        scores.append(s.score)
    # uniformly random play averages about 1,100 points
    assert np.mean(scores) > 2000
    with pytest.raises(TdplayError, match="unknown parameter"):
        load_agent(game, "heuristic:depth=3")


def test_learner_make_agent_is_greedy(game, trained):
    L, _ = trained
    agent = L.make_agent()
    s = game.from_text("2 2 4 8\n. . . .\n. . . .\n. . . 2")
    scores = {m: game.move_reward(s, m) + L.net.value(game.afterstate(s, m).board) for m in game.legal_moves(s)}
    assert agent.act(s) == max(scores, key=lambda m: (scores[m], -m))


def test_moves_command(capsys):
    assert COMMANDS["moves"](["--board", "2202000000000001"]) == 0
    out = capsys.readouterr().out
    assert "right: reward 8  afterstate 0023000000000001 score=8 chance" in out
    assert "left: reward 8" in out and "up: reward 0" in out
    assert COMMANDS["moves"](["--board", "2 4 2 4\n4 2 4 2\n2 4 2 4\n4 2 4 2"]) == 0
    assert "no legal move" in capsys.readouterr().out
    assert COMMANDS["moves"](["--board", "xyz"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("error: bad 2048 position")
    with pytest.raises(SystemExit):
        COMMANDS["moves"](["--help"])
    assert "example" in capsys.readouterr().out


def test_bench_command_help(capsys):
    with pytest.raises(SystemExit):
        COMMANDS["bench"](["--help"])
    out = capsys.readouterr().out
    assert "--quick" in out and "example" in out


@pytest.mark.slow
def test_bench_command_quick(capsys):
    assert COMMANDS["bench"](["--quick", "--patterns", SMALL]) == 0
    out = capsys.readouterr().out
    assert out.count("moves/s") >= 5


def test_net_refuses_wrong_weight_shape():
    with pytest.raises(TdplayError, match="shape"):
        NTupleNet(SMALL, weights=np.zeros(5, np.float32))


def test_deeper_plies_match_slow_python_on_a_crowded_board(game, trained):
    """Ply 4 (one generated layer more than the old search had) against the obvious recursion."""
    L, _ = trained
    s = game.from_text("2 4 8 16\n4 8 16 32\n8 16 32 . \n4 2 . 2")
    want = slow_expectimax(game, L.net, s, 4)
    got = NTupleExpectimax(L.net, Limits(depth=4)).scores(s.board)
    for m, v in want.items():
        assert got[m] == pytest.approx(v, rel=1e-9, abs=1e-6)


def test_the_search_layers_file_is_current():
    from pathlib import Path

    from games.g2048.search import generate_search_layers
    path = Path(__file__).resolve().parents[1] / "games" / "g2048" / "_search_layers.py"
    assert path.read_text() == generate_search_layers(), "regenerate games/g2048/_search_layers.py"


def test_depth_by_empty_cells_picks_the_depth_of_the_roots_empty_count(game, trained):
    from games.g2048.search import depth_limits
    L, _ = trained
    s = game.from_text("2 4 8 16\n4 8 16 2\n2 . 4 .\n. . 2 .")     # 5 empty cells
    assert list(depth_limits("333332", 1)[:7]) == [3, 3, 3, 3, 3, 2, 2]
    assert list(depth_limits("3/3/2", 1)) == [3, 3] + [2] * 14
    deep = NTupleExpectimax(L.net, Limits(depth=1), limit="333333").scores(s.board)     # 5 empty -> 3 plies
    assert deep == NTupleExpectimax(L.net, Limits(depth=3)).scores(s.board)
    shallow = NTupleExpectimax(L.net, Limits(depth=3), limit="333332").scores(s.board)  # 5 empty -> 2 plies
    assert shallow == NTupleExpectimax(L.net, Limits(depth=2)).scores(s.board) and shallow != deep
    for bad in ("7", "x", "", "3" * 17):
        if bad:
            with pytest.raises(TdplayError, match="limit"):
                depth_limits(bad, 1)


def test_downgrading_halves_the_tiles_above_the_highest_gap():
    from games.g2048.search import downgrade
    board = lambda exps: sum(e << (4 * i) for i, e in enumerate(exps))
    # 32768 (15), 16384 (14), 4096 (12): 8192 (13) is missing, so 14 and 15 come down by one
    b = board([15, 14, 12, 3, 1, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0])
    assert downgrade(np.uint64(b), 32768) == board([14, 13, 12, 3, 1] + [0] * 11)
    assert downgrade(np.uint64(b), 0) == b                      # off
    assert downgrade(np.uint64(b), 1 << 17) == b                # below the threshold
    full = board(list(range(15, 0, -1)) + [0])                  # every exponent present: nothing to do
    assert downgrade(np.uint64(full), 32768) == full


def test_timed_search_deepens_within_its_time(trained):
    import time
    L, _ = trained
    ex = NTupleExpectimax(L.net, Limits(depth=6))
    b = int(B.random_boards_kernel(50, 3, B.TABLES)[-1])
    ex.best_move_timed(b, 0.01)                                  # compiled outside the timing
    t = time.perf_counter()
    m, depth = ex.best_move_timed(b, 0.2)
    assert time.perf_counter() - t < 1.5 and 1 <= depth <= 6 and 0 <= m < 4
    ex.reset()
    assert ex.best_move_timed(b, 5.0)[1] >= depth


def test_ntuple_agent_takes_limit_downgrade_and_time(game, trained):
    _, path = trained
    agent = load_agent(game, f"ntuple:model={path},ply=4,limit=4443,downgrade=32768,time=0.05")
    assert agent.time_s == 0.05 and agent.search.downgrade == 32768 and list(agent.search.limit[:4]) == [4, 4, 4, 3]
    rng = np.random.default_rng(0)
    agent.reset(game, 0, rng)
    s = game.new_initial_state(rng)
    assert agent.act(s) in game.legal_moves(s) and agent.depths
    for spec in (f"ntuple:model={path},ply=7", f"ntuple:model={path},limit=9", f"ntuple:model={path},time=-1"):
        with pytest.raises(TdplayError):
            load_agent(game, spec)


def test_preset_search_equals_the_generic_path_bit_for_bit():
    """4x6patt runs its own compiled root and leaf kernels (its layout's marker type names it), the other
    presets theirs chosen at run time; on the same weights the generic array-driven path gives the same
    scores to the last bit, at every depth, one-stage and multi-stage."""
    from games.g2048.ntuple import preset_id
    boards = [int(b) for b in B.random_boards_kernel(40, 3, B.TABLES)[::4]]
    boards += [B.hex_to_board(h) for h in ("8700000000000012", "9830000000000121", "9812345600000000")]
    for patterns, pid in (("4x6patt", 1), ("sj2014_4", 4)):
        size = NTupleNet(patterns).size
        w = ((np.arange(size, dtype=np.uint32) * np.uint32(2654435761)) % np.uint32(2001)).astype(np.float32) / 8 - 125
        # multi-stage: stages 0 and 1 promoted, stage 2 valued on stage 1's table
        for stages, weights in (("", w), ("256,512", np.stack([w, w[::-1]]))):
            fast = NTupleNet(patterns, weights, stages=stages)
            slow = NTupleNet(patterns, weights, stages=stages, generic=True)
            assert preset_id(fast.layout()) == pid and preset_id(slow.layout()) == 0
            for ply in (1, 2, 3):
                a = NTupleExpectimax(fast, Limits(depth=ply), cache_bits=10)
                b = NTupleExpectimax(slow, Limits(depth=ply), cache_bits=10)
                for board in boards:
                    assert a.scores(board) == b.scores(board), (patterns, stages, ply)


def test_greedy_decision_returns_the_afterstate_and_reward_of_its_move():
    """The greedy game loop plays the afterstate the decision returns instead of moving the board again:
    it must be ``move(b, best)``'s, tiles of 256 and more in the top cells included (the board's high
    bits pass through an int64 scratch), for 4x6patt's own kernel, the generic path and a staged net."""
    from games.g2048.ntuple import nt_best_move, nt_best_move_staged
    boards = [int(b) for b in B.random_boards_kernel(60, 5, B.TABLES)]
    boards += [B.hex_to_board(h) for h in ("8700000000000012", "9830000000000121", "fedcba9876543210",
                                           "f000000000000001", "1212121212121212")]
    size = NTupleNet("4x6patt").size
    w = ((np.arange(size, dtype=np.uint32) * np.uint32(2654435761)) % np.uint32(2001)).astype(np.float32) / 8 - 125
    nets = [NTupleNet("4x6patt", w), NTupleNet("4x6patt", w, generic=True),
            NTupleNet("4x6patt", np.stack([w, w[::-1]]), stages="256,512")]
    sc = np.zeros(4)
    buf = np.zeros(64 * 4 + 16, np.uint64)
    for net in nets:
        for board in boards:
            b = np.uint64(board)
            if net.stages:
                d, v, a, r = nt_best_move_staged(net.weights, net.layout(), *net.stage_args(), B.TABLES, b, buf, sc)
            else:
                d, v, a, r = nt_best_move(net.weights, net.layout(), B.TABLES, b, buf, sc)
            if d < 0:
                assert a == b and r == 0 and all(np.isinf(sc))
                continue
            want_a, want_r = B.move(b, d, B.TABLES)
            assert (a, r) == (want_a, want_r) and v == sc[d] == max(sc)


def test_greedy_game_loop_plays_the_games_of_the_general_loop(trained):
    """A 1-ply run without downgrading plays in a loop of its own around the root's greedy decision; a
    downgrade threshold no board reaches sends the same games through the general root: the same
    scores, lengths and top tiles, one-stage and multi-stage."""
    L, _ = trained
    for net in (L.net, NTupleNet(SMALL, np.stack([L.net.weights, L.net.weights * 0.5]), stages="1024")):
        greedy = NTupleExpectimax(net, Limits(depth=1), cache_bits=10).play(12, 7)
        general = NTupleExpectimax(net, Limits(depth=1), cache_bits=10, downgrade=1 << 40).play(12, 7)
        for x, y in zip(greedy, general):
            np.testing.assert_array_equal(x, y)
        assert greedy[1].sum() > 12 * 50                       # real games were played


def test_the_cache_is_sized_by_the_depth_and_its_size_changes_no_game(trained):
    """The chance-node cache holds one move's tree (``cache_bits_for``); its size changes the speed only:
    the same games at 2 and 3 plies with 2^8, the depth's default and 2^22 entries."""
    from games.g2048.search import cache_bits_for
    L, _ = trained
    assert [cache_bits_for(p) for p in range(1, 7)] == [8, 12, 12, 14, 16, 16]
    assert NTupleExpectimax(L.net, Limits(depth=3)).ck.size == 1 << 12
    assert NTupleExpectimax(L.net, Limits(depth=1, time=0.1)).ck.size == 1 << 16
    for ply in (2, 3):
        runs = [NTupleExpectimax(L.net, Limits(depth=ply), cache_bits=bits).play(2, 5) for bits in (8, 0, 22)]
        for other in runs[1:]:
            for a, b in zip(runs[0], other):
                np.testing.assert_array_equal(a, b)
    with pytest.raises(TdplayError, match="0: sized by the depth"):
        NTupleExpectimax(L.net, Limits(depth=2), cache_bits=4)
