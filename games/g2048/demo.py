"""``tdplay demo``'s 2048 part: a fresh 4x6patt network trained by TD(0) for two minutes with the
self-play trainer, then the fresh net, the shipped net, the heuristic and random in the arena on the
same tile streams. The trainer and the arena come from the command line (``engine.commands.Services``)."""
from __future__ import annotations

import os
import sys
import tempfile
import time
from typing import Any

import numpy as np

from engine.commands import Services
from engine.game import TdplayError

DEFAULT_MODEL = "models/2048/model.npz"


def train_fresh(services: Services, seed: int, train_seconds: float, f) -> Any:
    """A fresh 4x6patt learner after ``train_seconds`` of TD(0) self-play (a line every ~15 s)."""
    from games.g2048 import G2048
    from games.g2048.learner import NTupleLearner
    print(f"2048: training a fresh 4x6patt network by TD(0), alpha 0.1, for {train_seconds:.0f} s", file=f, flush=True)
    learner = NTupleLearner("4x6patt", alpha=0.1)
    every = min(15.0, max(train_seconds / 4, 1e-3))
    since = {"games": 0, "n": 0, "score": 0.0, "reached": 0.0, "shown": 0.0}

    def on_chunk(row: dict) -> None:
        k = row["games"] - since["games"]
        since["games"] = row["games"]
        since["n"] += k
        since["score"] += row["mean_return"] * k
        since["reached"] += row.get("rate_2048", 0.0) * k
        now = max(row["seconds"], 1e-9)
        if now - since["shown"] >= every or now >= train_seconds:
            print(f"  {now:5.0f} s  {learner.episodes:6,} games  {learner.moves / now:,.0f} moves/s  "
                  f"last {since['n']} games: mean score {since['score'] / since['n']:8,.0f}, "
                  f"2048 reached {100 * since['reached'] / since['n']:.0f}%", file=f, flush=True)
            since.update(n=0, score=0.0, reached=0.0, shown=now)

    with tempfile.TemporaryDirectory() as out:
        services.trainer(G2048(), learner, on_chunk=on_chunk, seconds=train_seconds, games=10 ** 12, chunk=50,
                         checkpoint_every=10 ** 12, checkpoint_minutes=0, out=out, seed=seed, tensorboard=False,
                         progress=False).run()
    return learner


def demo(games: int | None, seed: int, services: Services, train_seconds: float = 120.0, stdout=None) -> None:
    """Train the fresh net, then ``games`` games (default 20) of each contender on the same tile streams."""
    from games.g2048 import G2048
    f = stdout or sys.stdout
    n = games or 20
    learner = train_fresh(services, seed, train_seconds, f)
    contenders: list[tuple[str, str, Any]] = [(f"fresh net ({learner.episodes:,} games), 1-ply", "fresh",
                                               learner.make_agent(1))]
    if os.path.isfile(DEFAULT_MODEL):
        contenders.append((f"shipped net {DEFAULT_MODEL}, 1-ply", f"ntuple:model={DEFAULT_MODEL},ply=1", None))
    else:
        print(f"  ({DEFAULT_MODEL} is not there: train one with 'tdplay train 2048 --out runs/2048' and save it "
              "with dtype=sparse16 to compare it too)", file=f)
    contenders += [("heuristic", "heuristic", None), ("random", "random", None)]
    print(f"\n{n} games each on the same tile streams (seed {seed}):", file=f, flush=True)
    for name, spec, agent in contenders:
        t = time.perf_counter()
        try:
            summary = services.tournament(G2048(), players={spec: agent} if agent else None, agents=[spec],
                                          games=n, seed=seed, record_moves=False, bootstrap=0).run()
        except TdplayError as e:
            print(f"  {name} not usable: {e}", file=f)
            continue
        solo = summary.solo[0]
        tiles = np.asarray(solo.max_tiles)
        rates = ", ".join(f"≥{t} {100 * float(np.mean(tiles >= t)):.0f}%" for t in (512, 1024, 2048, 4096, 8192))
        print(f"  {name:<44} mean score {solo.mean:8,.0f} ± {solo.ci:7,.0f}  max tile {tiles.max():>5}  {rates}  "
              f"[{time.perf_counter() - t:.1f} s]", file=f, flush=True)
