"""Backgammon sub-commands for the ``tdplay`` CLI: ``COMMANDS[name](argv) -> exit code``.

``argv`` is what follows ``tdplay <command> backgammon`` (a leading "backgammon" is also accepted).

    tdplay moves backgammon --position 4HPwATDgc/ABMA --dice 31
    tdplay bench backgammon --quick
    tdplay bench backgammon --search-only --model models/backgammon/model.pt
    tdplay bench backgammon --strength models/backgammon/model.pt --games 10000 --ply 1 --vs pubeval
    tdplay play backgammon --agent td:model=models/backgammon/model.pt,ply=2 --coach
"""
from __future__ import annotations

import argparse
import os
import re
import sys
import time
from typing import Any, Callable

import numpy as np

from engine.agents import QuitGame
from engine.game import TdplayError
from engine.registry import load_agent
from scripts.inputs import COUNT, SEED, Parser, out_dir, side

DEFAULT_MODEL = "models/backgammon/model.pt"
DEFAULT_AGENT = f"td:model={DEFAULT_MODEL},ply=2"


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


def _bench_positions(n_games: int, seed: int):
    from games.backgammon import Backgammon
    from engine.game import CHANCE, TERMINAL

    g = Backgammon()
    rng = np.random.default_rng(seed)
    states = []
    for _ in range(n_games):
        s = g.new_initial_state()
        while g.current_player(s) != TERMINAL:
            if g.current_player(s) == CHANCE:
                s = g.sample_chance(s, rng)
                continue
            states.append(s)
            ms = g.legal_moves(s)
            s = g.afterstate(s, ms[int(rng.integers(len(ms)))], check=False)
    return g, states


def cmd_bench(argv: list[str]) -> int:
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
            return run_strength(args.strength, args.games, args.ply, args.vs, args.seed, args.out, workers=args.workers)
        if args.search_only:
            bench_search(args.model, args.hidden, args.positions, args.quick)
            return 0
        from games.backgammon import kernels as K
        from games.backgammon.learner import BackgammonTDLearner
        from games.backgammon.game import gnubg_board

        g, states = _bench_positions(10 if args.quick else 60, 1)
        boards = np.stack([s.rows() for s in states])
        movers = np.array([s.turn for s in states], np.int64)
        dice = np.array([s.dice for s in states], np.int64)
        ws = K.Workspace()
        wargs = (ws.out_me, ws.out_opp, ws.out_steps, ws.out_nsteps, ws.hk1, ws.hk2, ws.hgen, ws.st,
                 ws.stk_me, ws.stk_opp, ws.src, ws.anych, ws.steps, ws.dice)
        K.count_afterstates(boards[:2], movers[:2], dice[:2], *wargs)  # compile / load
        reps = 3 if args.quick else 10
        t = time.perf_counter()
        for _ in range(reps):
            total = K.count_afterstates(boards, movers, dice, *wargs)
        dt = time.perf_counter() - t
        print(f"movegen (numba)    {len(states)} positions, {total} afterstates: "
              f"{total * reps / dt / 1e6:.2f} M afterstates/s, {len(states) * reps / dt / 1e3:.0f} k positions/s")
        try:
            import gnubg_nn

            gbs = [gnubg_board(s) for s in states]
            t = time.perf_counter()
            gt = 0
            for b, s in zip(gbs, states):
                gt += max(1, len(gnubg_nn.moves(b, s.dice[0], s.dice[1])))
            dt = time.perf_counter() - t
            print(f"movegen (gnubg_nn) same positions, {gt} afterstates: {gt / dt / 1e6:.2f} M afterstates/s "
                  f"(includes Python call overhead)")
        except ImportError:
            print("movegen (gnubg_nn) not installed")
        t = time.perf_counter()
        nl = 0
        for s in states:
            nl += len(g.legal_moves(s))
        dt = time.perf_counter() - t
        print(f"legal_moves (Python API, Move objects): {nl / dt / 1e6:.2f} M moves/s")
        enc = np.empty((len(states), K.N_INPUTS), np.float32)
        turns = movers.astype(np.int8)
        K.encode_batch(boards[:2].astype(np.int8), turns[:2], enc[:2])
        t = time.perf_counter()
        for _ in range(reps * 10):
            K.encode_batch(boards, turns, enc)
        dt = time.perf_counter() - t
        print(f"encode tesauro198  {len(states) * reps * 10 / dt / 1e6:.2f} M rows/s")
        n = 50 if args.quick else 500
        # every mode starts from the same weights (the shipped net if it fits), so the games are alike
        start = args.model or (DEFAULT_MODEL if os.path.isfile(DEFAULT_MODEL) else "")
        try:
            BackgammonTDLearner(hidden=args.hidden, start_from=start)
        except TdplayError:   # another hidden size: start from random weights instead
            start = ""
        print(f"training from {start or 'random weights'}:")
        for label, kw in (("TD(lambda=0.7)", dict(lam=0.7)), ("TD(0)", dict(lam=0.0)),
                          ("TD(0) + mirror", dict(lam=0.0, mirror=True))):
            L = BackgammonTDLearner(hidden=args.hidden, start_from=start, **kw)
            L.play_episodes(1, 0)  # compile / load
            t = time.perf_counter()
            st = L.play_episodes(n, 1)
            dt = time.perf_counter() - t
            print(f"training {label} H={args.hidden}: {n / dt:.0f} games/s, "
                  f"{st.lengths.sum() / dt / 1e3:.1f} k decisions/s ({st.lengths.mean():.1f} decisions/game, one core)")
        bench_search(args.model, args.hidden, 10 if args.quick else args.positions, args.quick)
        return 0
    except TdplayError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2



# --------------------------------------------------------------------------------------------
# agents
# --------------------------------------------------------------------------------------------
def _fast_search(model: str | None, hidden: int, ply: int, **kw):
    """(search, net label) for the bench: a model file, or an untrained net of ``hidden`` units."""
    from games.backgammon.search import BackgammonSearch

    if model is None and os.path.isfile(DEFAULT_MODEL):
        model = DEFAULT_MODEL
    if model is not None:
        from engine.value import load_model
        net, info = load_model(model, game="backgammon")
        label = f"{model} (198-{net.sizes[1]}-5)"
    else:
        from games.backgammon.learner import BackgammonTDLearner
        L = BackgammonTDLearner(hidden=hidden, init_seed=0)
        net = (L.W1, L.b1, L.W2, L.b2)
        label = f"untrained 198-{hidden}-5 net (no {DEFAULT_MODEL})"
    return BackgammonSearch(net, ply, **kw), net, label


def midgame_positions(n: int, seed: int, search) -> list:
    """``n`` decision states from decisions 8-40 of 1-ply self-play games of ``search``'s net."""
    from engine.game import CHANCE, TERMINAL
    from games.backgammon import Backgammon

    g = Backgammon()
    rng = np.random.default_rng(seed)
    out: list = []
    while len(out) < n:
        s, k = g.new_initial_state(), 0
        while g.current_player(s) != TERMINAL and len(out) < n:
            if g.current_player(s) == CHANCE:
                s = g.sample_chance(s, rng)
                continue
            if 8 <= k <= 40 and rng.random() < 0.3:
                out.append(s)
            moves = g.legal_moves(s)
            m = moves[int(rng.integers(len(moves)))] if rng.random() < 0.1 else search.search(s).move
            s = g.afterstate(s, m, check=False)
            k += 1
    return out


def bench_search(model: str | None, hidden: int, positions: int, quick: bool) -> dict:
    """Time per move of the fast numba search and the generic engine Expectimax at 1/2/3-ply
    (root filter 8 within 0.16; 3-ply replies 2 within 0.04 for the fast search, the generic one
    uses one margin everywhere: 8 within 0.16). Returns {label: seconds per move}."""
    from engine.search import Expectimax, Greedy, Limits
    from engine.value import NumbaMLP, make_evaluator
    from games.backgammon import Backgammon
    from games.backgammon.search import weights_of

    g = Backgammon()
    s1, net, label = _fast_search(model, hidden, 1)
    states = midgame_positions(positions, 7, s1)
    W1, b1, W2, b2 = weights_of(net)
    ev = make_evaluator(g.encoder(), NumbaMLP([198, W1.shape[0], 5], "sigmoid", "sigmoid", [W1, b1, W2, b2]))
    print(f"search: time per move on {len(states)} mid-game positions, {label}")
    out = {}
    n_generic = {1: len(states), 2: min(len(states), 5 if quick else 20), 3: 1 if quick else 4}
    for ply in (1, 2, 3):
        fast, _, _ = _fast_search(model, hidden, ply)
        fast.search(states[0])  # compile / load
        t = time.perf_counter()
        nodes = 0
        for s in states:
            nodes += fast.search(s).nodes
        dt = (time.perf_counter() - t) / len(states)
        out[f"fast{ply}"] = dt
        gen = Greedy(g, ev) if ply == 1 else Expectimax(g, ev, Limits(depth=ply), filter_keep=8, filter_margin=0.16)
        sub = states[:n_generic[ply]]
        t = time.perf_counter()
        for s in sub:
            gen.reset()
            gen.search(s)
        dg = (time.perf_counter() - t) / len(sub)
        out[f"generic{ply}"] = dg
        same = dt
        if ply == 3:   # the generic search has one margin for all levels: time ours on its filter too
            wide, _, _ = _fast_search(model, hidden, 3, deep_keep=8, deep_margin=0.16)
            t = time.perf_counter()
            for s in sub:
                wide.search(s)
            same = (time.perf_counter() - t) / len(sub)
            out["fast3_wide"] = same
        print(f"  {ply}-ply  numba {1e3 * dt:9.2f} ms/move ({nodes / len(states):6.0f} evals/move)   "
              f"generic engine search {1e3 * dg:9.1f} ms/move (on {len(sub)})"
              + (f"; numba on its filter {1e3 * same:.1f} ms/move" if ply == 3 else "")
              + f"   x{dg / same:.0f}", flush=True)
    print("  filters: root 8 within 0.16; 3-ply replies 2 within 0.04 (numba default), "
          "8 within 0.16 (generic)")
    return out


# --------------------------------------------------------------------------------------------
# strength
# --------------------------------------------------------------------------------------------
def strength_summary(pair, records, label: str, vs: str) -> str:
    """ppg with its 95% CI (the arena's: pairs of games sharing their dice are the independent units)
    and win / gammon / backgammon rates from ``label``'s side; ``pair`` is the arena's PairStats of
    agent 0 (``label``) against agent 1 and ``records`` its game records."""
    pts = np.asarray([float(r["returns"][r["agents"].index(0)]) for r in records])
    n = len(pts)
    win = float(np.mean(pts > 0)) if n else 0.0
    rate = lambda cond: 100.0 * float(np.mean(cond)) if n else 0.0  # noqa: E731
    text = (f"{label} vs {vs}: {n} games (paired dice, seats swapped)\n"
            f"  points per game {pair.points:+.3f} ± {pair.points_ci:.3f} (95% CI)\n"
            f"  wins {100 * win:.1f}%: single {rate(pts == 1):.1f}%, gammon {rate(pts == 2):.1f}%, "
            f"backgammon {rate(pts == 3):.1f}%\n"
            f"  losses {100 * (1 - win):.1f}%: single {rate(pts == -1):.1f}%, gammon {rate(pts == -2):.1f}%, "
            f"backgammon {rate(pts == -3):.1f}%")
    if pair.forfeits:
        text += f"\n  forfeits: {pair.forfeits}"
    return text


def strength_match(spec: str, vs: str, games: int, seed: int, out: str | None = None, workers: int = 1,
                   progress=None) -> str:
    """Play (or resume from the folder ``out``) ``games`` backgammon games of ``spec`` against ``vs``
    in the arena; returns the strength summary."""
    from eval.tournament import Tournament, TournamentConfig

    cfg = TournamentConfig([spec], games=games, vs=vs, seed=seed, workers=workers, out=out,
                           record_moves=False, bootstrap=0)
    t = Tournament("backgammon", cfg, progress=progress)
    pair = t.run().pairs[0]
    return strength_summary(pair, t.records, spec, vs)


def run_strength(model: str, games: int, ply: int, vs: str, seed: int = 0, out: str | None = None,
                 stdout=None, workers: int = 1) -> int:
    """``tdplay bench backgammon --strength MODEL --games N --ply P --vs SPEC``."""
    out_f = stdout or sys.stdout
    if games < 2:
        raise TdplayError("--games must be at least 2 (pairs of games share their dice)")
    t0 = time.perf_counter()
    text = strength_match(f"td:model={model},ply={ply}", vs, games, seed, out, workers,
                          progress=lambda line: print(f"  {line}", file=out_f, flush=True))
    dt = time.perf_counter() - t0
    print(text, file=out_f)
    print(f"  {dt:.0f} s ({dt / max(1, games):.2f} s/game), seed {seed}", file=out_f)
    return 0


# --------------------------------------------------------------------------------------------
# demo
# --------------------------------------------------------------------------------------------
def demo(games: int | None = None, seed: int = 0) -> None:
    """The shipped net at 1-ply vs pubeval (200 games by default), then a few games at 2-ply."""
    n = games or 200
    if not os.path.isfile(DEFAULT_MODEL):
        print(f"backgammon: {DEFAULT_MODEL} is missing; train one with "
              f"'tdplay train backgammon --out runs/backgammon' and copy runs/backgammon/model.pt there")
        return
    try:
        for ply, k in ((1, n), (2, max(2, min(20, n // 10)))):
            t = time.perf_counter()
            text = strength_match(f"td:model={DEFAULT_MODEL},ply={ply}", "pubeval", k - k % 2, seed)
            print(f"{text}\n  [{time.perf_counter() - t:.0f} s]", flush=True)
    except TdplayError as e:
        print(f"backgammon demo: {e}")


# --------------------------------------------------------------------------------------------
# terminal play
# --------------------------------------------------------------------------------------------
class QuitMatch(Exception):
    """quit, or the end of input."""


_DICE = re.compile(r"^\s*([1-6])\s*[-/,x ]?\s*([1-6])\s*$")


def parse_dice(text: str) -> tuple[int, int]:
    """``31``, ``3 1``, ``3-1``, ``3,1``, ``3/1`` -> (3, 1); TdplayError with the reason otherwise."""
    m = _DICE.match(text)
    if not m:
        raise TdplayError(f"{text.strip()!r} is not a roll: type two dice 1-6, e.g. 31, 3 1 or 3-1")
    return int(m.group(1)), int(m.group(2))


HELP = """commands:
  a move in gnubg notation, e.g. 24/18 13/11, bar/22, 6/off, 8/4(2), 13/7*  (pass if no play)
  N          the N-th play of the 'moves' list
  moves      list every legal play
  hint       the engine's top five plays with their equities
  board      show the board again
  help       this text
  quit       stop (end of input quits too)"""


class BackgammonTerminal:
    """A match of ``games`` games between a human and ``agent`` on injected stdin / stdout."""

    def __init__(self, agent, seat: int = 0, dice: str = "auto", coach: bool = False, games: int = 1,
                 seed: int | None = None, stdin=None, stdout=None, analyst=None):
        from games.backgammon import Backgammon

        if dice not in ("auto", "manual"):
            raise TdplayError(f"--dice must be auto or manual, not {dice!r}")
        if seat not in (0, 1):
            raise TdplayError(f"--seat must be 0 or 1, not {seat}")
        self.g = Backgammon()
        self.agent, self.seat, self.manual, self.coach, self.games = agent, seat, dice == "manual", coach, games
        self.analyst = analyst if analyst is not None else (agent if hasattr(agent, "analyse") else None)
        self.stdin, self.stdout = stdin or sys.stdin, stdout or sys.stdout
        self.rng = np.random.default_rng(seed)
        self.agent_name = getattr(agent, "name", "agent")
        self.names = ["you", self.agent_name] if seat == 0 else [self.agent_name, "you"]
        self.score = [0, 0]   # human, agent

    # --- io ------------------------------------------------------------------------------------
    def say(self, text: str = "") -> None:
        print(text, file=self.stdout, flush=True)

    def ask(self, prompt: str) -> str:
        print(prompt, end="", file=self.stdout, flush=True)
        line = self.stdin.readline()
        if line == "":
            self.say("")
            raise QuitMatch("end of input")
        return line.strip()

    # --- chance --------------------------------------------------------------------------------
    def roll(self, s):
        g = self.g
        if not self.manual:
            return g.sample_chance(s, self.rng)
        opening = s.turn < 0
        while True:
            if opening:
                text = self.ask("opening roll: your die then the engine's die (e.g. 31)> ")
            else:
                who = "your" if s.turn == self.seat else f"{self.agent_name}'s"
                text = self.ask(f"dice for {who} roll (e.g. 31, 3 1, 3-1)> ")
            low = text.lower()
            if low in ("quit", "exit", "q"):
                raise QuitMatch("quit")
            if low in ("help", "?"):
                self.say("type the two dice as rolled on your board, e.g. 31, 3 1 or 3-1; 'quit' to stop")
                continue
            if low == "board":
                self.say(g.render(s, player=self.seat, names=self.names))
                continue
            try:
                a, b = parse_dice(text)
            except TdplayError as e:
                self.say(f"not accepted: {e}")
                continue
            if opening:
                if a == b:
                    self.say("a tie: both dice are rolled again")
                    continue
                return g.apply_chance(s, (a, b) if self.seat == 0 else (b, a))
            return g.apply_chance(s, (a, b))

    # --- analysis ------------------------------------------------------------------------------
    def _analysis(self, s):
        if self.analyst is None or not hasattr(self.analyst, "analyse"):
            return None
        return self.analyst.analyse(s)

    def _choice(self, s):
        """The play of an analyst that only chooses (pubeval, gnubg, random): (its name, its play), or None."""
        if self.analyst is None or hasattr(self.analyst, "analyse"):
            return None
        return getattr(self.analyst, "name", "the hint agent"), self.analyst.act(s)

    def hint_text(self, s) -> str:
        choice = self._choice(s)
        if choice is not None:
            name, m = choice
            return f"{name} plays {self.g.format_move(s, m)} (it ranks no other plays, so no equities)"
        res = self._analysis(s)
        if res is None:
            return f"no hint: {self.agent_name} cannot analyse positions (use a td:... agent)"
        g = self.g
        rows = list(res.scores[:5])
        depth = getattr(res, "depth", 1)
        seen = {m for m, _ in rows}
        extra = [(m, v) for m, v in getattr(res, "shallow", []) if m not in seen][:5 - len(rows)]
        best = rows[0][1]
        lines = [f"{self.agent_name}'s top plays (equity for you, cubeless):"]
        for i, (m, v) in enumerate(rows):
            lines.append(f"  {i + 1}. {g.format_move(s, m):<26} {v:+.3f}  ({depth}-ply)"
                         + ("" if i == 0 else f"  {v - best:+.3f}"))
        for j, (m, v) in enumerate(extra):
            lines.append(f"  {len(rows) + j + 1}. {g.format_move(s, m):<26} {v:+.3f}  (1-ply; dropped by the filter)")
        return "\n".join(lines)

    def coach_text(self, s, move) -> str:
        choice = self._choice(s)
        if choice is not None:
            name, m = choice
            if m == move:
                return f"coach: {self.g.format_move(s, move)} is {name}'s play too"
            return f"coach: you played {self.g.format_move(s, move)}; {name} plays {self.g.format_move(s, m)}"
        res = self._analysis(s)
        if res is None:
            return f"coach: {self.agent_name} cannot analyse positions (use a td:... agent)"
        g = self.g
        best_m, best_v = res.scores[0]
        values = dict(res.scores)
        mine = values.get(move)
        if mine is None and hasattr(getattr(self.analyst, "search", None), "evaluate_moves"):
            mine = float(self.analyst.search.evaluate_moves(s, [move])[0])
        depth = getattr(res, "depth", 1)
        if mine is None:
            return (f"coach: your play is outside {self.agent_name}'s candidates; its best is "
                    f"{g.format_move(s, best_m)} ({best_v:+.3f})")
        lost = max(0.0, best_v - mine)
        if move == best_m or lost < 1e-9:
            return f"coach: {g.format_move(s, move)} is the engine's best play ({mine:+.3f}, {depth}-ply)"
        return (f"coach: you played {g.format_move(s, move)} ({mine:+.3f}); best was "
                f"{g.format_move(s, best_m)} ({best_v:+.3f}): equity lost {lost:.3f} ({depth}-ply)")

    # --- the human's turn ----------------------------------------------------------------------
    def moves_text(self, s, moves) -> str:
        g = self.g
        return "legal plays:\n" + "\n".join(f"  {i + 1:>3}. {g.format_move(s, m)}" for i, m in enumerate(moves))

    def human_move(self, s):
        from engine.game import IllegalMoveError

        g = self.g
        self.say(g.render(s, player=self.seat, names=self.names))
        moves = g.legal_moves(s)
        if len(moves) == 1:
            text = g.format_move(s, moves[0])
            self.say(f"you rolled {s.dice[0]}-{s.dice[1]}: "
                     + ("no legal play, you pass" if text == "pass" else f"the only legal play is {text}, played"))
            return moves[0]
        while True:
            text = self.ask(f"your move with {s.dice[0]}-{s.dice[1]} (or moves, hint, help, quit)> ")
            low = text.lower()
            if not text:
                continue
            if low in ("quit", "exit", "q"):
                raise QuitMatch("quit")
            if low in ("help", "?", "h"):
                self.say(HELP)
                continue
            if low in ("moves", "list", "m"):
                self.say(self.moves_text(s, moves))
                continue
            if low == "hint":
                self.say(self.hint_text(s))
                continue
            if low == "board":
                self.say(g.render(s, player=self.seat, names=self.names))
                continue
            if text.isdigit():
                k = int(text)
                if 1 <= k <= len(moves):
                    return moves[k - 1]
                self.say(f"not accepted: there are {len(moves)} legal plays; pick 1-{len(moves)} or type the move")
                continue
            try:
                return g.parse_move(s, text)
            except IllegalMoveError as e:
                msg = str(e)
                if "legal moves:" in msg and len(moves) > 8:
                    msg = msg.split("; legal moves:")[0] + " (type 'moves' to list the legal plays)"
                self.say(f"not accepted: {msg}")
            except Exception as e:  # noqa: BLE001 - any string must re-prompt, never crash
                self.say(f"not accepted: could not read {text!r} ({type(e).__name__}); type 'help'")

    # --- a game and a match ----------------------------------------------------------------------
    def play_game(self) -> tuple[int, str]:
        """Play one game; returns (points won by the human, signed, and the result's reason)."""
        from engine.game import CHANCE, TERMINAL

        g = self.g
        s = g.new_initial_state()
        self.agent.reset(g, 1 - self.seat, np.random.default_rng(self.rng.integers(2 ** 63)))
        if self.analyst is not None and self.analyst is not self.agent:
            self.analyst.reset(g, self.seat, np.random.default_rng(0))
        while True:
            p = g.current_player(s)
            if p == TERMINAL:
                self.final = s
                o = g.outcome(s)
                return int(o.returns[self.seat]), o.reason
            if p == CHANCE:
                opening = s.turn < 0
                s = self.roll(s)
                if opening:
                    who = "you" if s.turn == self.seat else self.agent_name
                    self.say(f"opening roll {s.dice[0]}-{s.dice[1]}: {who} move{'' if who == 'you' else 's'} first")
                continue
            if p == self.seat:
                m = self.human_move(s)
                if self.coach:
                    self.say(self.coach_text(s, m))
            else:
                m = self.agent.act(s)
                self.say(f"{self.agent_name} rolls {s.dice[0]}-{s.dice[1]} and plays {g.format_move(s, m)}")
            s = g.afterstate(s, m, check=True)

    def run(self) -> int:
        g = self.g
        self.say(f"backgammon: you ({'X' if self.seat == 0 else 'O'}, player {self.seat}) vs "
                 f"{self.agent_name}; {self.games} game(s); dice {'entered by you' if self.manual else 'rolled by the computer'}"
                 f"{'; coach on' if self.coach else ''}. Type 'help' for commands.")
        try:
            for k in range(self.games):
                self.say(f"\n=== game {k + 1} of {self.games}")
                pts, reason = self.play_game()
                reason = {"single": "single game"}.get(reason, reason)
                self.say(g.render(self.final, player=self.seat, names=self.names))
                if pts > 0:
                    self.score[0] += pts
                    self.say(f"you win a {reason} ({pts} point{'s' if pts > 1 else ''})")
                else:
                    self.score[1] += -pts
                    self.say(f"{self.agent_name} wins a {reason} ({-pts} point{'s' if -pts > 1 else ''})")
                self.say(f"score after {k + 1} of {self.games}: you {self.score[0]}, {self.agent_name} {self.score[1]}")
        except (QuitMatch, QuitGame) as e:   # QuitGame: a human opponent (--agent human) quit
            self.say(f"match stopped ({e}); score: you {self.score[0]}, {self.agent_name} {self.score[1]}")
        return 0


def cmd_play(argv: list[str], stdin=None, stdout=None) -> int:
    ap = Parser(
        prog="tdplay play backgammon",
        description="Play backgammon against an agent in the terminal: type moves in gnubg notation "
                    "(24/18 13/11, bar/22, 6/off, 8/4(2)), or 'hint', 'moves', 'help', 'quit'.",
        epilog="examples:\n  tdplay play backgammon --coach\n"
               "  tdplay play backgammon --agent td:model=models/backgammon/model.pt,ply=1 --seat O --games 3\n"
               "  tdplay play backgammon --agent pubeval --dice manual",
        formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--agent", default=DEFAULT_AGENT, help=f"the opponent (default {DEFAULT_AGENT})")
    ap.add_argument("--seat", type=side(("x",), ("o",)), default=0,
                    help="your side: 0 or X (the computer's opening die is the second), 1 or O")
    ap.add_argument("--dice", choices=("auto", "manual"), default="auto",
                    help="auto: the computer rolls; manual: type the dice rolled on a real board, for both sides")
    ap.add_argument("--coach", action="store_true", help="after each of your moves, show the equity lost vs the best play")
    ap.add_argument("--hint", metavar="SPEC", help="engine for hint / coach (default: the opponent, if it is a td agent)")
    ap.add_argument("--games", type=COUNT, default=1, help="games in the match (running score)")
    ap.add_argument("--seed", type=SEED, default=None, help="dice seed (auto dice)")
    out = stdout or sys.stdout
    try:
        args = ap.parse_args(_strip(argv))
        if args.games < 1:
            raise TdplayError("--games must be at least 1")
        from games.backgammon import Backgammon

        g = Backgammon()
        if args.agent == DEFAULT_AGENT and not os.path.isfile(DEFAULT_MODEL):
            raise TdplayError(f"no trained model at {DEFAULT_MODEL}; pass an opponent with --agent, e.g. "
                              f"--agent pubeval or --agent td:model=runs/backgammon/model.pt,ply=2")
        agent = load_agent(g, args.agent)
        agent.name = getattr(agent, "name", args.agent)
        analyst = load_agent(g, args.hint) if args.hint else None
        from engine.agents import HumanAgent
        for other in (agent, analyst):   # a second human at this terminal reads and writes where we do
            if isinstance(other, HumanAgent):
                other.stdin, other.stdout = stdin or sys.stdin, out
        return BackgammonTerminal(agent, args.seat, args.dice, args.coach, args.games, args.seed,
                                  stdin=stdin, stdout=out, analyst=analyst).run()
    except TdplayError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2


COMMANDS: dict[str, Callable[[list[str]], int]] = {"moves": cmd_moves, "bench": cmd_bench, "play": cmd_play}
