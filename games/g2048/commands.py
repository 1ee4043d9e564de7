"""2048's own subcommands (``G2048.commands``): ``COMMANDS[name](argv) -> exit code``.

- ``moves``: every legal move of a position with its afterstate and reward.
- ``bench``: kernel, training (before/after the kernel optimisation), expectimax and 2-worker speeds
  (games.g2048.bench); ``bench 2048 --scores MODEL --games N --ply P`` measures a model's scores and
  tile rates instead (games.g2048.scores), ``--vs-tdl2048`` side by side with TDL2048.
- ``convert``: an n-tuple net between tdplay's .npz and TDL2048's .w weight file.

    tdplay bench 2048 --scores models/2048/model.npz --games 10000 --ply 1 --out runs/scores-1ply.jsonl

Errors a user can cause (bad board text, bad model file) print one line to stderr and return 2.
"""
from __future__ import annotations

import argparse
import sys
from typing import Callable

from engine.commands import Services
from engine.game import TdplayError
from engine.inputs import COUNT, SEED, Parser, at_least, out_file, positive_number


def _parser(prog: str, description: str) -> argparse.ArgumentParser:
    return Parser(prog=prog, description=description, formatter_class=argparse.RawDescriptionHelpFormatter)


def cmd_moves(argv: list[str]) -> int:
    ap = _parser("tdplay moves 2048", "Print each legal move's afterstate (text and grid) and reward.\n\n"
                 "example:\n  tdplay moves 2048 --board 1100000000000000\n"
                 "  tdplay moves 2048 --board $'2 2 . .\\n. . . .\\n. . . 4\\n. . . .'")
    ap.add_argument("--board", required=True,
                    help="16 hex digits of exponents (row-major from the top-left) or a 4-line grid of tiles")
    ap.add_argument("--seed", type=SEED, default=0, help="accepted like every tdplay command; this result is deterministic")
    args = ap.parse_args(argv)
    try:
        from games.g2048.game import G2048, moves_table
        game = G2048()
        s = game.from_text(args.board)
        if s.chance:
            raise TdplayError("that position is an afterstate (a tile is about to spawn); give a decision node")
        print(game.render(s))
        rows = moves_table(game, s)
        if not rows:
            print("no legal move: the game is over")
        for m, a, r in rows:
            print(f"\n{game.format_move(s, m)}: reward {r}  afterstate {game.to_text(a)}")
            print(game.render(a))
    except TdplayError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    return 0


def cmd_bench(argv: list[str], services: Services) -> int:
    ap = _parser("tdplay bench 2048", "Measure 2048 speeds: (a) raw move kernel, (b) TD(0) 4x6patt training on one\n"
                 "core, (c) expectimax at ply 2 and 3 on a briefly trained net, (d) the 2-worker training speed-up.\n"
                 "Times are CPU seconds of this process for (a)-(c) and wall seconds for (d).\n"
                 "With --scores MODEL: play --games games at --ply in numba and report the average score (95% CI),\n"
                 "the max score and the rates of reaching 2048 ... 32768.\n\n"
                 "examples:\n  tdplay bench 2048 --quick\n"
                 "  tdplay bench 2048 --scores models/2048/model.npz --games 10000 --ply 1 --out runs/scores-1.jsonl\n"
                 "  tdplay bench 2048 --scores models/2048/model.npz --games 1000 --ply 2 --seed 1\n"
                 "  tdplay bench 2048 --scores runs/2048/model.npz --games 2000 --ply 1 --vs-tdl2048 build/tdl2048\n"
                 "  tdplay bench 2048 --vs-tdl2048 build/tdl2048 --training --games 20000 --rounds 7\n"
                 "  tdplay bench 2048 --scores models/2048/model.npz --move-times --ply 5")
    ap.add_argument("--quick", action="store_true", help="a short run (a few seconds after compilation)")
    ap.add_argument("--patterns", default="4x6patt", help="n-tuple network for (b)-(d) (default 4x6patt)")
    ap.add_argument("--seed", type=SEED, default=1)
    ap.add_argument("--skip-workers", action="store_true", help="leave out (d)")
    sg = ap.add_argument_group("scores (instead of the speed benches)")
    sg.add_argument("--scores", metavar="MODEL", help="play --games games with MODEL at --ply and report scores")
    sg.add_argument("--games", type=COUNT, default=1000)
    sg.add_argument("--ply", type=int, default=1, choices=range(1, 7), metavar="1..6")
    sg.add_argument("--limit", metavar="DEPTHS", help="depth by number of empty cells, e.g. 555544443 (TDL2048's limit=)")
    sg.add_argument("--downgrade", type=at_least(0), default=0, metavar="SUM",
                    help="tile-downgrading from this tile sum on (32768; default 0: off)")
    sg.add_argument("--out", metavar="FILE", help="append each chunk of games to FILE (JSONL); rerun to resume")
    sg.add_argument("--chunk", type=at_least(0), default=0, help="games per kernel call (default 100/10/2 at ply 1/2/3)")
    sg.add_argument("--workers", type=COUNT, default=1, help="processes playing chunks side by side")
    sg.add_argument("--vs-tdl2048", metavar="BINARY", help="with --scores: run TDL2048's BINARY on the same weights "
                    "and games count, alternating --rounds times, and print the CPU-time ratio of the whole processes")
    sg.add_argument("--training", action="store_true", help="with --vs-tdl2048 (no --scores): train 4x6patt by "
                    "TD(0), alpha 0.1, from scratch for --games games (a multiple of 1000) in both programs instead")
    sg.add_argument("--rounds", type=COUNT, default=3, help="rounds of --vs-tdl2048 (default 3)")
    sg.add_argument("--move-times", action="store_true", help="with --scores: time one search at --ply on every "
                    "--every-th board of a 1-ply and a 3-ply game (mean, 99th percentile, slowest) instead of playing")
    sg.add_argument("--every", type=COUNT, default=100, help="--move-times: board sampling step (default 100)")
    args = ap.parse_args(argv)
    try:
        if args.move_times:
            if not args.scores:
                raise TdplayError("--move-times needs --scores MODEL")
            from games.g2048.bench import move_times
            from games.g2048.search import depth_limits
            depth_limits(args.limit, args.ply)
            move_times(args.scores, args.ply, args.limit, args.downgrade, args.seed, args.every)
            return 0
        if args.training:
            if not args.vs_tdl2048 or args.scores:
                raise TdplayError("--training goes with --vs-tdl2048 BINARY and without --scores")
            from games.g2048.versus_tdl2048 import training_side_by_side
            training_side_by_side(args.vs_tdl2048, args.games, args.seed, args.rounds, [sys.executable, "-m", "scripts.cli"])
            return 0
        if args.vs_tdl2048:
            if not args.scores:
                raise TdplayError("--vs-tdl2048 needs --scores MODEL (or --training)")
            from games.g2048.versus_tdl2048 import side_by_side
            side_by_side(args.scores, args.vs_tdl2048, args.games, args.ply, args.seed, args.rounds,
                         [sys.executable, "-m", "scripts.cli"])
            return 0
        if args.scores:
            from games.g2048.scores import run_scores
            return run_scores(args.scores, args.games, args.ply, args.seed, args.out, args.chunk,
                              workers=args.workers, limit=args.limit, downgrade=args.downgrade, services=services)
        from games.g2048.bench import speed
        speed(args.quick, args.patterns, args.seed, args.skip_workers)
    except TdplayError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    return 0


def cmd_convert(argv: list[str]) -> int:
    from games.g2048.model import DTYPES
    ap = _parser("tdplay convert 2048", "Convert an n-tuple net between tdplay's .npz model and TDL2048's .w weight\n"
                 "file (either way, by OUT's extension; the weights are copied exactly, float32, unless --dtype\n"
                 "says otherwise). A .w file also\n"
                 "plays as it is: ntuple:model=FILE.w.\n\n"
                 "examples:\n  tdplay convert 2048 runs/2048/model.npz runs/model.w\n"
                 "  tdplay convert 2048 runs/model.w runs/model.npz\n"
                 "  tdplay convert 2048 runs/2048/model.npz runs/2048/shipped.npz --dtype sparse16\n"
                 "  tdplay convert 2048 runs/2048/model.npz runs/2048/packed.npz --dtype packed --step 4")
    ap.add_argument("model", help="a tdplay .npz model or a TDL2048 .w file")
    ap.add_argument("out", type=out_file, help="the file to write: .w for TDL2048, .npz for tdplay")
    ap.add_argument("--dtype", choices=DTYPES, default="float32",
                    help="a .npz's weights: float32 (exact, the default), float16, sparse16 (only the weights "
                         "training touched, float16, compressed), or packed (rounded to multiples of --step, "
                         "later stages as differences: how the multi-stage shipped model is stored)")
    ap.add_argument("--step", type=positive_number, default=1.0,
                    help="packed: the rounding step in points of score (default 1; a weight moves by at most "
                         "half of it)")
    ap.add_argument("--seed", type=SEED, default=0, help="accepted like every tdplay command; conversion is deterministic")
    args = ap.parse_args(argv)
    try:
        from games.g2048.model import convert_model
        net = convert_model(args.model, args.out, dtype=args.dtype, step=args.step)
        print(f"{args.model} -> {args.out}: {len(net.patterns)} tuples ({net.pattern_string}), {net.size:,} weights")
    except TdplayError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    return 0


COMMANDS: dict[str, Callable[..., int]] = {"moves": cmd_moves, "bench": cmd_bench, "convert": cmd_convert}
