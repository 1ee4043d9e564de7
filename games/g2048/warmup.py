"""Compile (or load from the cache) the 2048 kernels once, on tiny inputs: ``tdplay warmup``.

The n-tuple kernels take the network's layout as an argument whose last element marks the preset
(``ntuple.preset_marker``): 4x6patt, the default and shipped network, has its own compiled code (its
marker's type names it); every other pattern set, presets included, shares the generic one, which
picks the preset kernels at run time. So a small custom network and 4x6patt are both compiled here. Each
call takes the path a command takes (``play``, ``hint``, ``train`` with its TD(0), TC, TD(lambda) and
backward variants, ``bench``), with the same argument types; the multi-stage (``stages=``) learners and
search and the preset networks' own learner kernels (``4x6patt``, and ``sj2014_4``, the small preset
the tests use) are compiled here too, so that neither a first command nor the test suite pays for
them; so are the model readers (packed, the shipped model's format, sparse16, and float32: the
lossless sparse tables of ``engine.sparse`` that model files and checkpoints of every n-tuple game use).
"""
from __future__ import annotations

import numpy as np

from engine.game import play_random_game


def warmup(game) -> None:
    from games.g2048 import kernels as B
    from games.g2048.agents import HeuristicAgent, NTupleAgent
    from games.g2048.learner import NTupleLearner, train_td0_reference_kernel
    from engine.search import Limits
    from games.g2048.search import NTupleExpectimax

    rng = np.random.default_rng(0)
    states = play_random_game(game, rng)                             # moves, spawns
    B.random_games_kernel(2, 0, B.TABLES)                            # bench (a)
    variants = (dict(), dict(tc=True), dict(lam=0.5), dict(lam=0.5, backward=True),
                dict(lam=0.5, backward=True, restart=True), dict(workers=2))
    for kw in variants:                                              # tdplay train 2048 --set ...
        learner = NTupleLearner("0123 4567", **kw)
        learner.play_episodes(2, 0)
    net = learner.net
    # multi-stage weights (--set stages=...): their own kernels, for each learner variant and the search
    for kw in (dict(), dict(tc=True), dict(lam=0.5, backward=True), dict(lam=0.5, backward=True, restart=True, tc=True)):
        staged = NTupleLearner("0123 4567", stages="256,512", **kw)
        staged.play_episodes(2, 0)
    # the preset networks' own kernels: TD(0), TC and backward TC (the shipped recipe), one-stage and staged
    for patterns in ("sj2014_4", "4x6patt"):
        for kw in (dict(), dict(tc=True), dict(lam=0.5, backward=True, restart=True, tc=True)):
            preset = NTupleLearner(patterns, **kw)
            preset.play_episodes(1, 0)
    shipped = NTupleLearner("4x6patt", stages="16384,32768", lam=0.5, backward=True, restart=True, tc=True)
    shipped.play_episodes(1, 0)
    # bench (b): the TD(0) kernel as it was before its optimisation
    one = np.zeros(1, np.float32)
    sc, ln, mx = (np.zeros(2, np.int64) for _ in range(3))
    train_td0_reference_kernel(net.weights.copy(), one, one, net.layout(), B.TABLES, 2, 0, 0.1, False, sc, ln, mx)
    default = preset.net                                             # bench times it on 4x6patt, the default net
    train_td0_reference_kernel(default.weights, one, one, default.layout(), B.TABLES, 2, 0, 0.1, False, sc, ln, mx)
    s = next(x for x in states if game.current_player(x) == 0)
    for one_net in (net, default):                                   # NTupleNet's Python API: values, update, indices
        one_net.value(int(s.board))
        one_net.update(int(s.board), 0.0, 0.1)
        one_net.indices(int(s.board))
    for ply in (1, 2, 3):                                            # play / hint / arena / bench (c)
        ex = NTupleExpectimax(net, Limits(depth=ply), cache_bits=8)
        ex.scores(s.board)
    NTupleExpectimax(net, Limits(depth=1), cache_bits=8).play(1, 0)    # bench --scores
    for ply in (1, 2, 3):                                            # a multi-stage net's search
        NTupleExpectimax(staged.net, Limits(depth=ply), cache_bits=8).scores(s.board)
    for four_six in (preset.net, shipped.net):                  # 4x6patt's search: one-stage, staged
        for ply in (1, 2, 3):
            NTupleExpectimax(four_six, Limits(depth=ply), cache_bits=8).scores(s.board)
        NTupleExpectimax(four_six, Limits(depth=1), cache_bits=8).play(1, 0)
    import os
    import tempfile
    from games.g2048.model import load_model, save_model
    with tempfile.TemporaryDirectory() as folder:                    # the shipped model's packed format
        path = os.path.join(folder, "packed.npz")
        save_model(path, staged.net, dtype="packed", step=4.0)
        load_model(path)
        save_model(path, net, dtype="sparse16")                     # and the one-stage sparse reader
        load_model(path)
        save_model(path, net)                                       # float32: engine.sparse, as checkpoints
        load_model(path)
    for agent in (NTupleAgent(net, ply=2, cache_bits=8), HeuristicAgent()):
        agent.reset(game, 0, rng)
        agent.act(s)
