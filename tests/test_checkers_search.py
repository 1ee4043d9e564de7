"""Search: agreement with plain minimax, node-count signature, evaluation, encoder, agents."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from engine.encoding import Encoder
from engine.game import TdplayError, play_random_game
from engine.search import Limits
from games.checkers import Checkers, reference
from games.checkers.kernels import reverse32
from games.checkers.encoding import Checkers32V1
from games.checkers.search import MATE, CheckersAlphaBeta, Net, evaluate_material, zobrist

G = Checkers()
SIG = Path(__file__).parent / "data" / "checkers" / "bench_signature.txt"
POSITIONS = ["start", "B:W12,20,22,26,27,31,32,K8:B3,4,5,17,21", "B:W17,21,27,28,29:B2,3,5,10,11,12,K31",
             "B:W21,26,27,32,K2:B1,4,5,8,10,28,K29", "W:W18,22,23,25,26,27,29,30:B5,6,9,10,11,13,K32",
             "B:WK20,K27:BK5,K14"]


def _state(fen):
    return G.new_initial_state() if fen == "start" else G.from_text(fen)


def _minimax(b, w, k, t, quiet, depth, ply, path, limit=80, contempt=0):
    """Plain negamax without pruning, same rules as the kernel, on the reference generator; a draw is
    worth ``-contempt`` to the side to move at the root (even plies), ``+contempt`` to its opponent."""
    h = (b, w, k, t)
    draw = -contempt if ply % 2 == 0 else contempt
    if ply > 0:
        for j in range(4, quiet + 1, 2):          # any repetition since the last irreversible move
            if j < len(path) and path[-1 - j] == h:
                return draw
    moves = reference.legal_moves(b, w, k, t)
    capture = bool(moves) and _is_capture(moves[0][0])
    if not moves:
        return -(MATE - ply)
    if quiet >= limit and ply > 0:
        return draw
    if depth <= 0 and not capture:
        return int(evaluate_material(b, w, k, t))
    best = -10**9
    for after in {a for _, a in moves}:
        nb, nw, nk = after
        cap = (w != nw) if t == 0 else (b != nb)
        man = ((b & ~k) & ~nb) if t == 0 else ((w & ~k) & ~nw)
        nq = 0 if cap or man else quiet + 1
        v = -_minimax(nb, nw, nk, 1 - t, nq, depth - 1, ply + 1, path + [(nb, nw, nk, 1 - t)], limit, contempt)
        best = max(best, v)
    return best


def _is_capture(path):
    a, b = path[0], path[1]
    ra, rb = (a - 1) // 4, (b - 1) // 4
    return abs(ra - rb) == 2


@pytest.mark.parametrize("fen", POSITIONS)
@pytest.mark.parametrize("depth", [1, 2, 3, 4])
def test_search_value_matches_minimax(fen, depth):
    s = _state(fen)
    if depth == 4 and bin(s.b | s.w).count("1") > 20 and s.k == 0 and fen != "start":
        pytest.skip("too slow for plain Python")
    want = _minimax(s.b, s.w, s.k, s.turn, s.quiet, depth, 0, [(s.b, s.w, s.k, s.turn)])
    for pvs, aspiration in ((False, 0), (True, 0), (False, 1), (True, 30)):   # the same values
        r = CheckersAlphaBeta(None, Limits(depth=depth), tt_bits=14, game=G, pvs=pvs,
                              aspiration=aspiration).search(s)
        assert r.value == want, (pvs, aspiration)
        assert r.move in G.legal_moves(s) and r.pv[0] == r.move


@pytest.mark.parametrize("fen,quiet", [("B:WK20,K27:BK5,K14", 0), ("B:WK20,K27:BK5,K14", 77),
                                       ("W:WK18,K30:BK5,K14,K24", 75), ("B:W21,26,27,32,K2:B1,4,5,8,10,28,K29", 0)])
@pytest.mark.parametrize("contempt", [0, 25, 150])
def test_contempt_scores_draws_against_the_searching_side(fen, quiet, contempt):
    """With ``contempt`` c every draw in the search (a repetition, the draw rule) is -c for the side that
    searches and +c for its opponent: the values of plain minimax with that rule, at depths 1-4 (the
    draw rule falls inside the search from quiet 75 on, a repetition from depth 4)."""
    s0 = _state(fen)
    s = type(s0)(s0.b, s0.w, s0.k, s0.turn, quiet, s0.history)
    for depth in (1, 2, 3, 4):
        want = _minimax(s.b, s.w, s.k, s.turn, s.quiet, depth, 0, [(s.b, s.w, s.k, s.turn)], contempt=contempt)
        r = CheckersAlphaBeta(None, Limits(depth=depth), tt_bits=14, game=G, contempt=contempt).search(s)
        assert r.value == want, depth
    if fen.startswith("B:WK20") and quiet == 77:    # two kings each, three plies from the draw rule
        assert r.value == -contempt


def test_aspiration_windows_keep_the_values_of_the_full_window():
    """Aspiration windows (from depth 4, re-searched in full on a fail either way) give the full-window
    values at depth 9 on the bench positions, narrow windows (that fail often) and wide ones alike."""
    for fen in POSITIONS:
        plain = CheckersAlphaBeta(None, Limits(depth=9), tt_bits=16, game=G).search(_state(fen))
        for a in (1, 20, 200):
            r = CheckersAlphaBeta(None, Limits(depth=9), tt_bits=16, game=G, aspiration=a).search(_state(fen))
            assert r.value == plain.value and r.depth == plain.depth, (fen, a)


def test_pvs_finds_the_same_values_in_fewer_nodes():
    """At depth 9 on the bench positions principal-variation search returns alpha-beta's values, and its
    null windows cost fewer nodes in all (about 5-10% fewer on random middle-game positions)."""
    nodes = {False: 0, True: 0}
    for fen in POSITIONS:
        r = {pvs: CheckersAlphaBeta(None, Limits(depth=9), tt_bits=16, game=G, pvs=pvs).search(_state(fen))
             for pvs in (False, True)}
        assert r[True].value == r[False].value, fen
        for pvs in r:
            nodes[pvs] += r[pvs].nodes
    assert nodes[True] < nodes[False]


@pytest.mark.parametrize("fen", POSITIONS)
def test_late_move_reductions_search_fewer_nodes_and_keep_shallow_values(fen):
    """lmr reduces only where 3 or more plies remain below the root: depths 1-3 are minimax's values;
    at depth 10 it finds the same forced win and spends fewer nodes in all."""
    s = _state(fen)
    for depth in (1, 2, 3):
        if depth == 3 and bin(s.b | s.w).count("1") > 20 and s.k == 0 and fen != "start":
            continue
        want = _minimax(s.b, s.w, s.k, s.turn, s.quiet, depth, 0, [(s.b, s.w, s.k, s.turn)])
        assert CheckersAlphaBeta(None, Limits(depth=depth), tt_bits=14, game=G, lmr=2).search(s).value == want
    plain, reduced = (CheckersAlphaBeta(None, Limits(depth=10), tt_bits=16, game=G, lmr=n).search(s) for n in (0, 3))
    assert reduced.move in G.legal_moves(s) and reduced.nodes <= plain.nodes
    if abs(plain.value) > MATE - 1000:
        assert reduced.value == plain.value


def test_reductions_find_forced_wins_and_cut_the_tree():
    s = G.from_text("B:W27:BK23,K32")
    assert CheckersAlphaBeta(None, Limits(depth=12), game=G, lmr=2).search(s).value > MATE - 100
    nodes = [sum(CheckersAlphaBeta(None, Limits(depth=11), tt_bits=16, game=G, lmr=n).search(_state(f)).nodes
                 for f in POSITIONS[:4]) for n in (0, 3)]
    assert nodes[1] < 0.8 * nodes[0]


def _signature():
    total = []
    for fen in POSITIONS:
        r = CheckersAlphaBeta(None, Limits(depth=9), tt_bits=16, game=G).search(_state(fen))
        total.append((fen, r.nodes, str(r.move), r.value))
    return total


def test_bench_signature():
    expected = [line.split(" ; ") for line in SIG.read_text().splitlines() if line and not line.startswith("#")]
    got = [(f, str(n), m, str(v)) for f, n, m, v in _signature()]
    assert got == [tuple(e) for e in expected]


def test_search_finds_a_forced_win_and_respects_limits():
    s = G.from_text("B:W27:BK23,K32")       # kings trap the lone man
    r = CheckersAlphaBeta(None, Limits(depth=12), game=G).search(s)
    assert r.value > MATE - 100
    r = CheckersAlphaBeta(None, Limits(depth=None, nodes=5000), game=G).search(G.new_initial_state())
    assert r.nodes <= 5000 + 50 or r.depth == 1
    r = CheckersAlphaBeta(None, Limits(depth=None, time=0.2), game=G).search(G.new_initial_state())
    assert r.info["seconds"] < 1.0 and r.depth >= 1 and r.move in G.legal_moves(G.new_initial_state())


def test_material_eval_is_colour_symmetric():
    rng = np.random.default_rng(1)
    for s in play_random_game(G, rng)[::5]:
        flipped = evaluate_material(reverse32(s.w), reverse32(s.b), reverse32(s.k), 1 - s.turn)
        assert evaluate_material(s.b, s.w, s.k, s.turn) == flipped
        assert zobrist(s.b, s.w, s.k, s.turn) != zobrist(s.b, s.w, s.k, 1 - s.turn)


def test_encoder_protocol_and_perspective():
    enc = Checkers32V1.for_game(G)
    assert isinstance(enc, Encoder) and enc.name == "checkers32_v1" and enc.size == 134
    rng = np.random.default_rng(2)
    states = play_random_game(G, rng)
    X = enc.encode(states)
    assert X.shape == (len(states), 134) and np.isfinite(X).all()
    s = G.new_initial_state()
    a = G.afterstate(s, G.parse_move(s, "11-15"))
    # the initial position looks the same to both sides
    x0, x1 = enc.encode([s, G.from_text("W:W21-32:B1-12")])
    assert (x0 == x1).all() and x0[:12].sum() == 12 and x0[64 + 20:96].sum() == 12
    xa = enc.encode([a])[0]
    assert xa[64 + 32 - 15] == 1.0                 # Black's man on 15 seen from White: square 18
    assert list(enc.values(np.array([[0.5], [0.5]]), [s, a])) == [0.5, -0.5]
    o = G.outcome(G.from_text("W:W:B1"))
    assert enc.targets(o, G.from_text("W:W:B1"))[0] == -1.0


def test_net_forward_matches_numpy():
    net = Net.random((16, 8), seed=3)
    enc = Checkers32V1()
    X = enc.encode(play_random_game(G, np.random.default_rng(4))[:20])
    h = X.astype(np.float64)
    p, sizes, off = net.params, net.sizes, 0
    for fi, fo in zip(sizes[:-1], sizes[1:]):
        W = p[off:off + fi * fo].reshape(fo, fi)
        bias = p[off + fi * fo: off + fi * fo + fo]
        off += fi * fo + fo
        h = np.tanh(h @ W.T + bias)
    assert np.allclose(net.evaluate(X), h[:, 0], atol=1e-5)
    r = CheckersAlphaBeta(net, Limits(depth=4), game=G).search(G.new_initial_state())
    assert abs(r.value) <= 1000


def test_agents(tmp_path):
    from engine.registry import load_agent
    from games.checkers.agents import expand_ladder, make_alphabeta_agent

    a = load_agent(G, "alphabeta:depth=2")
    a.reset(G, 0, np.random.default_rng(0))
    s = G.new_initial_state()
    assert a.act(s) in G.legal_moves(s)
    p = load_agent(G, "alphabeta:depth=4,pvs=true")
    assert p.searcher.pvs and not a.searcher.pvs and p.name == "alphabeta:depth=4,pvs=true"
    p.reset(G, 0, np.random.default_rng(0))
    assert p.act(s) in G.legal_moves(s)
    with pytest.raises(TdplayError, match="pvs"):
        load_agent(G, "alphabeta:depth=4,pvs=maybe")
    c = load_agent(G, "alphabeta:time=0.1,contempt=20,lmr=3,aspiration=40")
    assert (c.searcher.contempt, c.searcher.lmr, c.searcher.aspiration) == (20, 3, 40)
    assert c.name == "alphabeta:time=0.1,contempt=20,lmr=3,aspiration=40"
    assert (a.searcher.contempt, a.searcher.lmr, a.searcher.aspiration) == (0, 0, 0)
    for bad in ("contempt=-5", "contempt=5000", "lmr=-1", "lmr=x", "aspiration=-2"):
        with pytest.raises(TdplayError, match=bad.split("=")[0]):
            load_agent(G, f"alphabeta:depth=4,{bad}")
    assert expand_ladder("alphabeta:depth=2/4/6/8") == [f"alphabeta:depth={d}" for d in (2, 4, 6, 8)]
    net = Net.random((8,), seed=1)
    path = tmp_path / "net.pt"
    from engine.value import save_model
    from games.checkers.learner import torch_net
    save_model(str(path), torch_net([np.asarray(net.params[:134 * 8]).reshape(8, 134), net.params[134 * 8:134 * 8 + 8],
                                     net.params[134 * 8 + 8:134 * 8 + 16].reshape(1, 8), net.params[-1:]]),
               game="checkers", encoder="checkers32_v1")
    t = load_agent(G, f"alphabeta:depth=2,eval=td:model={path}")
    t.reset(G, 1, np.random.default_rng(0))
    assert t.act(G.afterstate(s, G.legal_moves(s)[0])) is not None
    with pytest.raises(TdplayError):
        make_alphabeta_agent(G, depth="x")
    with pytest.raises(TdplayError):
        make_alphabeta_agent(G, depth="2", eval="td:model=/nonexistent.pt")
    with pytest.raises(TdplayError):
        make_alphabeta_agent(G, depth="2", eval="magic")


def _all_3ply_openings() -> set[tuple[str, ...]]:
    s0 = G.new_initial_state()
    out = set()
    for m1 in G.legal_moves(s0):
        s1 = G.afterstate(s0, m1)
        for m2 in G.legal_moves(s1):
            s2 = G.afterstate(s1, m2)
            for m3 in G.legal_moves(s2):
                out.add((str(m1), str(m2), str(m3)))
    return out


def test_openings_file_lists_every_3ply_opening():
    from games.checkers.openings import load_openings

    ops = load_openings()
    assert len(ops) == 302 and {tuple(m) for m in ops} == _all_3ply_openings()
    assert len(load_openings(max_abs_score=30)) == 246


def test_acf_three_move_deck():
    from games.checkers.openings import acf_ballots

    every = acf_ballots(include_barred=True)
    deck = acf_ballots()
    assert [b.number for b in every] == list(range(1, 175))
    assert len(deck) == 156 and sum(b.status == "deck-2003" for b in deck) == 12
    barred = [b.number for b in every if not b.in_deck]
    assert barred == [3, 13, 26, 35, 44, 45, 48, 52, 77, 88, 94, 109, 114, 137, 145, 156, 168, 171]
    # every ballot is a legal 3-ply opening, and the ACF numbers follow the moves' square numbers
    legal = _all_3ply_openings()
    assert all(b.moves in legal for b in every)
    key = [[tuple(int(x) for x in m.replace("x", "-").split("-")) for m in b.moves] for b in every]
    assert key == sorted(key)
    assert len({G.to_text(G.opening_state(b.moves)) for b in every}) == 174
    by_number = {b.number: b for b in every}
    assert by_number[46].moves == ("9-14", "23-18", "14x23") and by_number[46].in_deck
    assert by_number[153].moves == ("11-16", "23-19", "16x23") and by_number[153].status == "deck-2003"
    assert by_number[171].moves == ("12-16", "23-19", "16x23") and by_number[171].status == "barred"
    # the seven first moves of Black all appear in the deck
    assert {b.moves[0] for b in deck} == {"9-13", "9-14", "10-14", "10-15", "11-15", "11-16", "12-16"}


def test_four_move_ballots_extend_the_deck():
    from games.checkers.openings import acf_ballots, four_move_ballots, generate_four_move

    deck = acf_ballots()
    four = four_move_ballots()
    assert [n for n, _ in four] == [b.number for b in deck]
    for b, (_, moves) in zip(deck, four):
        assert moves[:3] == b.moves
        s = G.opening_state(b.moves)
        assert moves[3] in {str(m) for m in G.legal_moves(s)}
    assert len({G.to_text(G.opening_state(m)) for _, m in four}) == 156
    # the stored file is what the documented generator writes (checked on its first rows)
    head = generate_four_move(seed=1, limit=4)
    assert [(n, tuple(m)) for n, m, _ in head] == four[:4]


def test_game_protocol_and_encoder_hook():
    from engine.game import Game

    assert isinstance(G, Game) and G.encoder().name == "checkers32_v1"
    with pytest.raises(TdplayError):
        G.encoder("nope")


def test_partial_iterations_change_only_stopped_searches():
    """``partial``: at a fixed depth (no iteration stopped) the same moves, values and nodes; under node
    limits that stop an iteration after it finished a root move, the same completed depth and a legal
    move, and on a sweep of limits the stopped iteration's value is reported at least once (so the
    option is not a no-op: the last finished iteration's value differs from the deeper one's)."""
    for fen in POSITIONS:
        a = CheckersAlphaBeta(None, Limits(depth=7), tt_bits=16, game=G).search(_state(fen))
        b = CheckersAlphaBeta(None, Limits(depth=7), tt_bits=16, game=G, partial=True).search(_state(fen))
        assert (a.move, a.value, a.nodes, a.depth) == (b.move, b.value, b.nodes, b.depth), fen
    deeper = 0
    for fen in POSITIONS[:3]:
        s = _state(fen)
        for nodes in range(1000, 60000, 1997):
            a = CheckersAlphaBeta(None, Limits(depth=None, nodes=nodes), tt_bits=16, game=G).search(s)
            b = CheckersAlphaBeta(None, Limits(depth=None, nodes=nodes), tt_bits=16, game=G,
                                  partial=True).search(s)
            assert b.move in G.legal_moves(s) and b.depth == a.depth and a.nodes == b.nodes, (fen, nodes)
            deeper += a.value != b.value
    assert deeper > 0
    from engine.registry import load_agent
    agent = load_agent(G, "alphabeta:time=0.05,partial=true")
    assert agent.name.endswith(",partial=true") and agent.searcher.partial
