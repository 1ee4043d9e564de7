"""Backgammon's own subcommands (``Backgammon.commands``): ``COMMANDS[name](argv) -> exit code``.

``argv`` is what follows ``tdplay <command> backgammon`` (a leading "backgammon" is also accepted).

    tdplay moves backgammon --position 4HPwATDgc/ABMA --dice 31
    tdplay bench backgammon --quick
    tdplay bench backgammon --search-only --model models/backgammon/model.pt
    tdplay bench backgammon --strength models/backgammon/model.pt --games 10000 --ply 1 --vs pubeval
    tdplay bearoff backgammon --position 3,2,2,0,0,1
"""
from __future__ import annotations

import argparse
import os
import sys
import time
from typing import Callable

from engine.commands import Services
from engine.game import TdplayError
from engine.inputs import COUNT, SEED, Parser, out_dir, out_file


def _strip(argv: list[str]) -> list[str]:
    argv = list(argv)
    return argv[1:] if argv and argv[0] == "backgammon" else argv


def cmd_moves(argv: list[str]) -> int:
    ap = Parser(
        prog="tdplay moves backgammon",
        description="List every legal play (gnubg notation) and the position it leads to.",
        epilog="example: tdplay moves backgammon --position 4HPwATDgc/ABMA --dice 31")
    ap.add_argument("--position", default="4HPwATDgc/ABMA",
                    help="position text: gnubg ID[:DICE][:PLAYER] (default: the opening position)")
    ap.add_argument("--dice", help="the roll, e.g. 31 (overrides dice in --position)")
    ap.add_argument("--board", action="store_true", help="also print the board")
    ap.add_argument("--seed", type=SEED, default=0, help="accepted like every tdplay command; this result is deterministic")
    try:
        args = ap.parse_args(_strip(argv))
        from games.backgammon import Backgammon

        g = Backgammon()
        s = g.from_text(args.position)
        if args.dice is not None:
            d = args.dice.strip()
            if len(d) != 2 or not all(c in "123456" for c in d):
                raise TdplayError(f"bad dice {args.dice!r}: expected two digits 1-6, e.g. 31")
            if s.turn < 0:
                s = g.from_text(g.position_id(s))
            s = g.state_from_rows(s.rows(), s.turn, (int(d[0]), int(d[1])))
        if s.dice is None:
            raise TdplayError("no dice: give --dice, e.g. --dice 31")
        if g.current_player(s) < 0:
            raise TdplayError("the game is over in this position")
        if args.board:
            print(g.render(s))
        moves = g.legal_moves(s)
        print(f"{len(moves)} legal play(s) for player {s.turn} with {s.dice[0]}{s.dice[1]}:")
        w = max(len(g.format_move(s, m)) for m in moves)
        for m in moves:
            a = g.afterstate(s, m, check=False)
            print(f"  {g.format_move(s, m):<{w}}  ->  {g.to_text(a)}")
        return 0
    except TdplayError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2


def cmd_bench(argv: list[str], services: Services) -> int:
    ap = Parser(
        prog="tdplay bench backgammon",
        description="Move generation afterstates/s (ours vs gnubg_nn.moves on the same positions), "
                    "encoding rows/s and self-play TD(lambda) training games/s on one core.",
        epilog="example: tdplay bench backgammon --quick")
    ap.add_argument("--quick", action="store_true", help="a few seconds instead of ~half a minute")
    ap.add_argument("--hidden", type=COUNT, default=80, help="hidden units for the training and search benches")
    ap.add_argument("--search-only", action="store_true", help="only the 1/2/3-ply search timings")
    ap.add_argument("--model", help="model for the search bench (default: models/backgammon/model.pt if "
                                    "present, else an untrained 198-80-5 net)")
    ap.add_argument("--positions", type=COUNT, default=50, help="mid-game positions for the search bench")
    sg = ap.add_argument_group("strength (instead of the speed benches)")
    sg.add_argument("--strength", metavar="MODEL", help="measure MODEL's strength in an arena")
    sg.add_argument("--games", type=COUNT, default=1000, help="arena games (even: paired dice, seats swapped)")
    sg.add_argument("--ply", type=int, default=1, choices=(1, 2, 3), help="search depth of MODEL")
    sg.add_argument("--vs", default="pubeval", help="opponent spec: pubeval, gnubg:ply=0, td:model=...")
    sg.add_argument("--out", help="results folder (its results.jsonl; rerun to resume)")
    sg.add_argument("--seed", type=SEED, default=0)
    sg.add_argument("--workers", type=COUNT, default=1, help="arena processes")
    try:
        args = ap.parse_args(_strip(argv))
        if args.strength:
            if args.out:
                out_dir(args.out)
            from games.backgammon.strength import run_strength
            return run_strength(args.strength, args.games, args.ply, args.vs, args.seed, args.out, workers=args.workers,
                                services=services)
        if args.search_only:
            from games.backgammon.bench import bench_search
            bench_search(args.model, args.hidden, args.positions, args.quick)
            return 0
        from games.backgammon.bench import speed
        speed(args.model, args.hidden, args.positions, args.quick)
        return 0
    except TdplayError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2


def _bearoff_counts(text: str) -> list[int]:
    parts = [p.strip() for p in text.split(",")]
    if len(parts) != 6 or not all(p.isascii() and p.isdigit() for p in parts):
        raise TdplayError(f"bad position {text!r}: expected six checker counts for points 1..6, e.g. 3,2,2,0,0,1")
    counts = [int(p) for p in parts]
    if sum(counts) > 15:
        raise TdplayError(f"bad position {text!r}: {sum(counts)} checkers, at most 15")
    return counts


def cmd_bearoff(argv: list[str]) -> int:
    ap = Parser(
        prog="tdplay bearoff backgammon",
        description="The exact one-sided bearoff database (games.backgammon.bearoff): the expected number of\n"
                    "rolls to bear off a home-board position of up to 15 checkers and the distribution of the\n"
                    "number of rolls, playing to minimise the expected rolls.",
        epilog="examples:\n  tdplay bearoff backgammon --position 3,2,2,0,0,1\n"
               "  tdplay bearoff backgammon --build bearoff_os15.npz",
        formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--position", metavar="COUNTS",
                    help="checkers on points 1..6 (point 1 is next to off), six comma-separated counts, e.g. 3,2,2,0,0,1")
    ap.add_argument("--build", metavar="OUT.npz", help="build the full table (54,264 positions) and save it to OUT.npz")
    try:
        args = ap.parse_args(_strip(argv))
        if args.position is None and args.build is None:
            raise TdplayError("nothing to do: give --position COUNTS and/or --build OUT.npz (see --help)")
        counts = _bearoff_counts(args.position) if args.position is not None else None
        from games.backgammon import bearoff

        if args.build is not None:
            out_file(args.build, "--build")
            start = time.perf_counter()
            table = bearoff.build_bearoff()
            built = time.perf_counter() - start
            os.makedirs(os.path.dirname(os.path.abspath(args.build)), exist_ok=True)
            bearoff.save_bearoff(args.build, table)
            print(f"built {len(table.expected):,} positions in {built:.1f} s; wrote {args.build} "
                  f"({os.path.getsize(args.build) / 1e6:.1f} MB)")
        else:
            table = bearoff.bearoff_table()
        if counts is not None:
            dist = bearoff.roll_distribution(counts, table)
            pips = sum((i + 1) * c for i, c in enumerate(counts))
            print(f"position {','.join(map(str, counts))} (points 1..6): {sum(counts)} checker(s), {pips} pips, "
                  f"expected rolls {bearoff.expected_rolls(counts, table):.6f}")
            print("rolls  probability  cumulative")
            total = 0.0
            for n, p in enumerate(dist):
                if p > 0:
                    total += p
                    print(f"{n:>5}  {p:11.9f}  {total:10.9f}")
        return 0
    except TdplayError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2


COMMANDS: dict[str, Callable[..., int]] = {"moves": cmd_moves, "bench": cmd_bench, "bearoff": cmd_bearoff}
