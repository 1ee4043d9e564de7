"""2048 subcommands for the ``tdplay`` command line: ``COMMANDS[name](argv) -> exit code``.

- ``moves``: every legal move of a position with its afterstate and reward.
- ``bench``: kernel, training (before/after the kernel optimisation), expectimax and 2-worker speeds;
  ``bench 2048 --scores MODEL --games N --ply P`` measures a model's scores and tile rates instead.
- ``play``: the human plays in the terminal (arrow keys, w/a/s/d, words), with ``hint``; ``--watch``
  lets an agent play.
- ``demo(games, seed)``: a fresh 4x6patt net trained for two minutes, then the shipped net vs the
  heuristic and random agents.

    tdplay play 2048
    tdplay play 2048 --watch --agent ntuple:model=models/2048/model.npz,ply=2 --delay 0.05
    tdplay bench 2048 --scores models/2048/model.npz --games 10000 --ply 1 --out runs/scores-1ply.jsonl

Errors a user can cause (bad board text, bad model file) print one line to stderr and return 2.
"""
from __future__ import annotations

import argparse
import itertools
import json
import math
import os
import re
import sys
import time
from typing import Any, Callable

import numpy as np

from engine.game import TdplayError
from scripts.inputs import COUNT, SEED, Parser, at_least, out_file, seconds

DEFAULT_MODEL = "models/2048/model.npz"
TILES = (2048, 4096, 8192, 16384, 32768)


def default_agent_spec() -> str:
    """``ntuple:model=models/2048/model.npz,ply=2`` when the shipped model exists, else ``heuristic``."""
    return f"ntuple:model={DEFAULT_MODEL},ply=2" if os.path.isfile(DEFAULT_MODEL) else "heuristic"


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


def _rate(n: float, seconds: float) -> str:
    return f"{n / max(seconds, 1e-9):,.0f}"


def _td0_before_after(L, rounds: int, games: int, seed: int):
    """CPU-time moves/s of the optimised and the reference TD(0) kernels on copies of ``L``'s weights,
    alternated round by round so that a loaded machine hurts both alike; returns ((fast, ref), rounds)."""
    from games.g2048.kernels import TABLES
    from games.g2048.learner import train_td0_kernel, train_td0_reference_kernel
    W = L.net.weights.copy()
    Lay = L.net.layout()
    one = np.zeros(1, np.float32)
    rates: dict[str, list[float]] = {"fast": [], "ref": []}
    for r in range(rounds + 1):
        for name, kern in (("fast", train_td0_kernel), ("ref", train_td0_reference_kernel)):
            sc, ln, mx = (np.zeros(games, np.int64) for _ in range(3))
            t = time.process_time()
            kern(W, one, one, Lay, TABLES, games if r else 2, seed + r, 0.1, False, sc, ln, mx)
            dt = time.process_time() - t
            if r:  # round 0 compiles
                rates[name].append(ln.sum() / max(dt, 1e-9))
    return (float(np.median(rates["fast"])), float(np.median(rates["ref"]))), rounds


def cmd_bench(argv: list[str]) -> int:
    ap = _parser("tdplay bench 2048", "Measure 2048 speeds: (a) raw move kernel, (b) TD(0) 4x6patt training on one\n"
                 "core, (c) expectimax at ply 2 and 3 on a briefly trained net, (d) the 2-worker training speed-up.\n"
                 "Times are CPU seconds of this process for (a)-(c) and wall seconds for (d).\n"
                 "With --scores MODEL: play --games games at --ply in numba and report the average score (95% CI),\n"
                 "the max score and the rates of reaching 2048 ... 32768.\n\n"
                 "examples:\n  tdplay bench 2048 --quick\n"
                 "  tdplay bench 2048 --scores models/2048/model.npz --games 10000 --ply 1 --out runs/scores-1.jsonl\n"
                 "  tdplay bench 2048 --scores models/2048/model.npz --games 1000 --ply 2 --seed 1\n"
                 "  tdplay bench 2048 --scores models/2048/model.npz --games 2000 --ply 1 --vs-tdl2048 build/tdl2048")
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
    sg.add_argument("--rounds", type=COUNT, default=3, help="rounds of --vs-tdl2048 (default 3)")
    args = ap.parse_args(argv)
    try:
        if args.vs_tdl2048:
            if not args.scores:
                raise TdplayError("--vs-tdl2048 needs --scores MODEL")
            from games.g2048.tdl2048 import side_by_side
            side_by_side(args.scores, args.vs_tdl2048, args.games, args.ply, args.seed, args.rounds,
                         [sys.executable, "-m", "scripts.cli"])
            return 0
        if args.scores:
            return run_scores(args.scores, args.games, args.ply, args.seed, args.out, args.chunk,
                              workers=args.workers, limit=args.limit, downgrade=args.downgrade)
        from games.g2048 import kernels as B
        from games.g2048.learner import NTupleLearner
        from games.g2048.search import Expectimax
        q = args.quick
        B.random_games_kernel(2, 0, B.TABLES)
        n = 2000 if q else 20000
        t = time.process_time()
        moves, _ = B.random_games_kernel(n, args.seed, B.TABLES)
        dt = time.process_time() - t
        # each random-game move is: legal mask (4 slides) + 1 slide + 1 spawn
        print(f"(a) random play, legal mask + move + spawn: {_rate(moves, dt)} moves/s "
              f"({_rate(5 * moves, dt)} slides/s)")

        L = NTupleLearner(args.patterns, alpha=0.1)
        L.play_episodes(2, args.seed)
        warm = 500 if q else 5000
        L.play_episodes(warm, args.seed + 1)
        n = 1000 if q else 10000
        t = time.process_time()
        st = L.play_episodes(n, args.seed + 2)
        dt = time.process_time() - t
        print(f"(b) TD(0) {args.patterns} training, 1 core: {_rate(st.lengths.sum(), dt)} moves/s "
              f"(after {warm} warm-up games; {n} games, mean score {st.returns.mean():.0f})")
        (fast, ref), rounds = _td0_before_after(L, 3 if q else 5, 60 if q else 200, args.seed + 7)
        print(f"    before/after the kernel optimisation (same weights and seeds, alternated): reference "
              f"{ref:,.0f}, optimised {fast:,.0f} moves/s (medians of {rounds} rounds; x{fast / ref:.2f})")

        for ply, games in ((2, 2 if q else 10), (3, 1 if q else 2)):
            ex = Expectimax(L.net, ply=ply)
            ex.play(1, 0) if ply == 2 else None
            ex.reset()
            t = time.process_time()
            scores, mv, _ = ex.play(games, args.seed + 3)
            dt = time.process_time() - t
            print(f"(c) expectimax ply {ply}: {_rate(mv.sum(), dt)} moves/s over {games} game(s), "
                  f"mean score {scores.mean():.0f}, cache hits {ex.stats[1]:,} of {ex.stats.sum():,} chance nodes")

        if not args.skip_workers:
            n = 1000 if q else 6000
            rates = []
            for w in (1, 2):
                L.workers = w
                L.play_episodes(4, args.seed)  # compile / warm
                t = time.perf_counter()
                st = L.play_episodes(n, args.seed + 5)
                rates.append(st.lengths.sum() / (time.perf_counter() - t))
            print(f"(d) Hogwild 2 threads: {rates[1]:,.0f} moves/s vs {rates[0]:,.0f} with 1 "
                  f"(speed-up x{rates[1] / rates[0]:.2f}, wall clock; depends on free cores)")
    except TdplayError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    return 0


# --------------------------------------------------------------------------------------------
# scores: a model's score distribution (numba batch player)
# --------------------------------------------------------------------------------------------
def scores_summary(scores, maxexp, label: str) -> str:
    sc = np.asarray(scores, np.float64)
    me = np.asarray(maxexp, np.int64)
    n = sc.size
    from eval.arena import mean_ci
    mean, ci = mean_ci(sc)
    rates = "  ".join(f"{t}: {100 * float(np.mean(me >= t.bit_length() - 1)):.1f}%" for t in TILES)
    return (f"{label}: {n} games\n  average score {mean:,.0f} ± {ci:,.0f} (95% CI)   max score {sc.max():,.0f}"
            f"   median {np.median(sc):,.0f}\n  reached {rates}")


_SCORER: dict[str, Any] = {}


def _scorer_init(model: str, ply: int, cache_bits: int, net: Any = None, limit: str | None = None,
                 downgrade: int = 0) -> None:
    """A scores worker process (or this one, given the loaded ``net``): load the model once and
    compile the search outside the timing."""
    from games.g2048.model import load_model
    from games.g2048.search import Expectimax
    if net is None:
        net, _ = load_model(model)
    ex = Expectimax(net, ply=ply, cache_bits=cache_bits, limit=limit, downgrade=downgrade)
    ex.play(1 if ply <= 3 else 0, 12345)   # deeper: compile only (one game would take minutes)
    ex.reset()
    _SCORER["ex"] = ex


def _scorer_ready() -> int:
    time.sleep(0.2)  # long enough that every worker gets one, after its initializer has run
    return os.getpid()


def _score_chunk(k: int, chunk_seed: int) -> tuple[list, list, list, float]:
    t = time.process_time()
    s, m, e = _SCORER["ex"].play(k, chunk_seed)
    return s.tolist(), m.tolist(), e.tolist(), time.process_time() - t


def _in_order(pool, todo, window: int):
    """``(chunk, result)`` in chunk order, with at most ``window`` chunks submitted at a time (a long
    run neither queues every chunk up front nor waits for all of them when it is interrupted)."""
    from collections import deque
    todo = iter(todo)
    queue = deque((t, pool.submit(_score_chunk, *t[1:])) for t in itertools.islice(todo, window))
    while queue:
        t, fut = queue.popleft()
        result = fut.result()
        for nxt in itertools.islice(todo, 1):
            queue.append((nxt, pool.submit(_score_chunk, *nxt[1:])))
        yield t, result


def run_scores(model: str, games: int, ply: int, seed: int = 0, out: str | None = None, chunk: int = 0,
               cache_bits: int = 22, stdout=None, workers: int = 1, limit: str | None = None,
               downgrade: int = 0) -> int:
    """``tdplay bench 2048 --scores MODEL --games N --ply P``: N games inside numba, in chunks of ``chunk``
    games seeded ``seed * 1_000_003 + chunk number``; with ``out`` each chunk is appended to a JSONL file
    and a rerun continues from it (the same seed, ply and chunk size give the same games). ``workers``
    processes play chunks side by side; the chunks are recorded in order, so the games, the file and
    the figures do not depend on the number of workers."""
    from eval.arena import resume_log
    from games.g2048.model import load_model

    f = stdout or sys.stdout
    if games < 1:
        raise TdplayError("--games must be at least 1")
    from games.g2048.search import MAX_PLY, depth_limits
    if not 1 <= ply <= MAX_PLY:
        raise TdplayError(f"--ply must be 1..{MAX_PLY}, got {ply}")
    depth_limits(limit, ply)
    if workers < 1:
        raise TdplayError(f"--workers must be at least 1, got {workers}")
    if chunk < 0:
        raise TdplayError(f"--chunk must be at least 0 (0: the default), got {chunk}")
    if out:
        out_file(out)   # a folder, or a file in the way of its folder, before any work
    chunk = chunk or {1: 100, 2: 10, 3: 2}.get(ply, 1)
    net, meta = load_model(model)        # refuse a bad file before starting any worker
    header = {"type": "header", "model": os.path.abspath(model), "ply": ply, "seed": seed, "chunk": chunk}
    if limit or downgrade:               # files of plain fixed-depth runs keep their old header
        header.update(limit=limit or "", downgrade=downgrade)
    rows = resume_log(out, header, "scores file", "run", lambda row, i: row.get("chunk") == i)
    if rows:
        print(f"resuming {out}: {sum(len(r['scores']) for r in rows)} games already played", file=f)
    done = sum(len(r["scores"]) for r in rows)
    starts = range(done, games, chunk)   # the first game of each chunk still to play
    todo = ((c, min(chunk, games - first), (seed * 1_000_003 + c) % (2 ** 32))   # (chunk, games, seed)
            for c, first in enumerate(starts, start=len(rows)))
    pool = None
    if workers > 1 and len(starts) > 1:
        net = None                       # each worker loads its own copy
        from eval.tournament import spawn_pool
        pool = spawn_pool(workers, _scorer_init, (model, ply, cache_bits, None, limit, downgrade))
        [x.result() for x in [pool.submit(_scorer_ready) for _ in range(2 * workers)]]  # warm-ups done
    else:
        _scorer_init(model, ply, cache_bits, net, limit, downgrade)
    t_wall, cpu, moves = time.perf_counter(), 0.0, 0
    last = t_wall
    interrupted = False
    try:
        results = _in_order(pool, todo, 4 * workers) if pool else ((t, _score_chunk(*t[1:])) for t in todo)
        for (c, k, _), (s, m, e, dt) in results:   # in chunk order, whatever finished first
            row = {"chunk": c, "scores": s, "moves": m, "maxexp": e}
            rows.append(row)
            done += k
            moves += int(sum(m))
            cpu += dt
            if out:
                with open(out, "a") as fh:
                    fh.write(json.dumps(row) + "\n")
            if time.perf_counter() - last > 15 and done < games:
                last = time.perf_counter()
                sc = np.concatenate([r["scores"] for r in rows])
                print(f"  {done}/{games} games, mean {sc.mean():,.0f}, {last - t_wall:.0f} s", file=f, flush=True)
    except BaseException as e:           # interrupted or failed: the chunks in flight are not waited for
        interrupted = True
        if out and isinstance(e, KeyboardInterrupt):
            print(f"\ninterrupted: {done} games are in {out}; run the same command again to continue", file=f)
        raise
    finally:
        if pool:
            from eval.tournament import close_pool
            close_pool(pool, now=interrupted)
    dw = time.perf_counter() - t_wall
    sc = np.concatenate([r["scores"] for r in rows])[:games]
    me = np.concatenate([r["maxexp"] for r in rows])[:games]
    label = f"{os.path.basename(model)} ({meta.get('encoder', '?')}) at {ply}-ply" + (
        f", limit {limit}" if limit else "") + (f", downgrade from {downgrade}" if downgrade else "")
    print(scores_summary(sc, me, label), file=f)
    speed = (f"{moves / max(dw, 1e-9):,.0f} moves/s wall ({workers} worker{'s' * (workers > 1)}), "
             f"{moves / max(cpu, 1e-9):,.0f} per CPU second" if moves else "no new games played")
    print(f"  {speed}; {dw:.1f} s; seed {seed}" + (f"; games in {out}" if out else ""), file=f)
    return 0


# --------------------------------------------------------------------------------------------
# terminal play
# --------------------------------------------------------------------------------------------
class QuitPlay(Exception):
    """quit, or the end of input."""


# WASD first (d = right, as in every 2048 clone), then the u/l/r letters and the words; "down" or "s" is down.
KEYS = {"w": 0, "up": 0, "u": 0, "↑": 0,
        "d": 1, "right": 1, "r": 1, "→": 1,
        "s": 2, "down": 2, "↓": 2,
        "a": 3, "left": 3, "l": 3, "←": 3}
ESCAPES = {"\x1b[A": "up", "\x1b[B": "down", "\x1b[C": "right", "\x1b[D": "left",
           "\x1bOA": "up", "\x1bOB": "down", "\x1bOC": "right", "\x1bOD": "left"}
_ESC = re.compile("|".join(re.escape(k) for k in ESCAPES))

HELP = """keys: arrow keys or w/a/s/d (d is right), or type up/down/left/right, u/l/r (several per line
  are played in turn, e.g. 'w w a');
  hint   the agent's move and the value of every move;   board   show the board again
  help   this text;   quit   stop (end of input quits too)"""


def agent_values(agent, board: int) -> list[float]:
    """The agent's value of each direction (up, right, down, left; -inf if illegal)."""
    from games.g2048 import kernels as B
    from games.g2048.agents import HeuristicAgent, heuristic_score
    if hasattr(agent, "search") and hasattr(agent.search, "scores"):
        return agent.search.scores(board)
    vals = [-math.inf] * 4
    if isinstance(agent, HeuristicAgent):
        mask = B.legal_mask_int(board)
        for d in range(4):
            if (mask >> d) & 1:
                a, r = B.move_int(board, d)
                vals[d] = heuristic_score(a, r, agent.empty, agent.corner, agent.mono)
    return vals


class G2048Terminal:
    """One game of 2048 on injected stdin / stdout: the human plays (line by line, or single keys on a
    TTY with ``raw=True``), or with ``watch`` the agent plays with ``delay`` seconds between moves."""

    def __init__(self, agent_spec: str | None = None, watch: bool = False, delay: float = 0.2,
                 seed: int | None = None, stdin=None, stdout=None, raw: bool | None = None):
        from games.g2048 import G2048
        self.g = G2048()
        self.spec = agent_spec or default_agent_spec()
        self.watch, self.delay = watch, max(0.0, float(delay))
        self.stdin, self.stdout = stdin or sys.stdin, stdout or sys.stdout
        self.rng = np.random.default_rng(seed)
        isatty = getattr(self.stdin, "isatty", lambda: False)()
        self.raw = isatty if raw is None else raw
        self._agent = None
        self.pending: list[str] = []

    @property
    def agent(self):
        if self._agent is None:
            from engine.registry import load_agent
            self._agent = load_agent(self.g, self.spec)
            self._agent.reset(self.g, 0, np.random.default_rng(self.rng.integers(2 ** 63)))
        return self._agent

    def say(self, text: str = "") -> None:
        print(text, file=self.stdout, flush=True)

    # --- input ---------------------------------------------------------------------------------
    def _read_key(self) -> str:
        """One key press in cbreak mode (arrow keys arrive as 3-character escape sequences)."""
        import termios
        import tty
        fd = self.stdin.fileno()
        old = termios.tcgetattr(fd)
        try:
            tty.setcbreak(fd)
            ch = os.read(fd, 1).decode("utf-8", "replace")
            if ch == "\x1b":
                ch += os.read(fd, 2).decode("utf-8", "replace")
        finally:
            termios.tcsetattr(fd, termios.TCSADRAIN, old)
        if ch in ("", "\x04", "\x03"):
            raise QuitPlay("end of input")
        return {"q": "quit", "?": "help", "h": "hint", "b": "board"}.get(ch, ESCAPES.get(ch, ch))

    def next_token(self, prompt: str) -> str:
        while not self.pending:
            if self.raw:
                print(prompt, end="", file=self.stdout, flush=True)
                key = self._read_key()
                self.say(key if key.isprintable() else repr(key))
                return key
            print(prompt, end="", file=self.stdout, flush=True)
            line = self.stdin.readline()
            if line == "":
                self.say("")
                raise QuitPlay("end of input")
            line = _ESC.sub(lambda m: f" {ESCAPES[m.group(0)]} ", line)
            self.pending = line.split()
        return self.pending.pop(0)

    # --- hint ----------------------------------------------------------------------------------
    def hint_text(self, s) -> str:
        try:
            agent = self.agent
        except TdplayError as e:
            return f"no hint: {e}"
        vals = agent_values(agent, s.board)
        best = agent.act(s)
        name = getattr(agent, "name", self.spec)
        parts = [f"{self.g.format_move(s, d)} {v:,.1f}" for d, v in enumerate(vals) if v > -math.inf]
        text = f"hint ({name}): {self.g.format_move(s, best)}"
        if parts:
            text += "   values: " + ", ".join(parts)
        return text

    # --- the game ------------------------------------------------------------------------------
    def human_move(self, s) -> int:
        from engine.game import IllegalMoveError
        while True:
            tok = self.next_token("your move (arrows/wasd, hint, help, quit)> ")
            low = tok.lower().strip()
            if not low:
                continue
            if low in ("quit", "exit", "q"):
                raise QuitPlay("quit")
            if low in ("help", "?"):
                self.say(HELP)
                continue
            if low == "hint":
                self.say(self.hint_text(s))
                continue
            if low == "board":
                self.say(self.g.render(s))
                continue
            d = KEYS.get(low)
            if d is None:
                self.pending.clear()
                shown = tok if tok.isprintable() else repr(tok)
                self.say(f"not accepted: {shown!s} is not a move; use the arrow keys, w/a/s/d (d = right), "
                         f"up/down/left/right, or type 'help'")
                continue
            if d not in self.g.legal_moves(s):
                self.pending.clear()
                legal = ", ".join(self.g.format_move(s, m) for m in self.g.legal_moves(s))
                self.say(f"not accepted: {self.g.format_move(s, d)} changes nothing; legal moves: {legal}")
                continue
            return d

    def run(self) -> int:
        from engine.agents import QuitGame
        from engine.game import TERMINAL
        g = self.g
        who = f"{self.spec} plays" if self.watch else "you play"
        self.say(f"2048: {who}. Reach 2048 (and beyond); the game ends when no move is left."
                 + ("" if self.watch else " Type 'help' for keys."))
        s = g.new_initial_state(self.rng)
        moves = 0
        reason = "no move left"
        try:
            if self.watch:
                _ = self.agent  # load before the first board
            while g.current_player(s) != TERMINAL:
                self.say(g.render(s))
                if self.watch:
                    d = self.agent.act(s)
                    self.say(f"{getattr(self.agent, 'name', self.spec)} plays {g.format_move(s, d)}")
                    if self.delay:
                        time.sleep(self.delay)
                else:
                    d = self.human_move(s)
                s = g.sample_chance(g.afterstate(s, d), self.rng)
                moves += 1
        except QuitPlay as e:
            reason = str(e)
        except QuitGame as e:            # --watch --agent human: the human at the keyboard quit
            reason = str(e)
        except KeyboardInterrupt:
            reason = "interrupted"
        self.say(g.render(s))
        self.say(f"game over ({reason}) after {moves} moves: final score {s.score:,}, max tile {g.max_tile(s):,}")
        return 0


def cmd_play(argv: list[str], stdin=None, stdout=None) -> int:
    ap = _parser("tdplay play 2048", "Play 2048 in the terminal: arrow keys or w/a/s/d (single keys on a terminal,\n"
                 "one or more per line when the input is piped), 'hint' for the agent's move and values, 'help',\n"
                 "'quit'. --watch lets the agent play.\n\n"
                 "examples:\n  tdplay play 2048\n  tdplay play 2048 --watch --delay 0.05\n"
                 "  tdplay play 2048 --agent ntuple:model=models/2048/model.npz,ply=1 --watch\n"
                 "  printf 'w\\na\\nhint\\nquit\\n' | tdplay play 2048 --seed 1")
    ap.add_argument("--agent", metavar="SPEC", help=f"agent for hint and --watch (default {default_agent_spec()})")
    ap.add_argument("--watch", action="store_true", help="the agent plays; you watch")
    ap.add_argument("--delay", type=seconds(), default=0.2, help="seconds between the agent's moves with --watch")
    ap.add_argument("--seed", type=SEED, default=None, help="tile seed")
    ap.add_argument("--lines", action="store_true", help="read whole lines even on a terminal")
    out = stdout or sys.stdout
    try:
        args = ap.parse_args(argv)
        if args.delay < 0:
            raise TdplayError("--delay must be >= 0")
        if args.agent:
            from engine.registry import load_agent
            from games.g2048 import G2048
            load_agent(G2048(), args.agent)  # fail early on a bad spec
        return G2048Terminal(args.agent, args.watch, args.delay, args.seed, stdin=stdin, stdout=out,
                             raw=False if args.lines else None).run()
    except TdplayError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2


# --------------------------------------------------------------------------------------------
# demo
# --------------------------------------------------------------------------------------------
def demo(games: int | None = None, seed: int = 0, train_seconds: float = 120.0, stdout=None) -> None:
    """Train a fresh 4x6patt net by TD(0) for ``train_seconds`` (a line every ~15 s), then compare agents
    over ``games`` games (default 20) on the same tile streams: the fresh net, the shipped net at 1-ply
    (if models/2048/model.npz exists), the heuristic and random."""
    from engine.registry import load_agent
    from eval.arena import mean_ci, play_game
    from games.g2048 import G2048
    from games.g2048.learner import NTupleLearner

    f = stdout or sys.stdout
    n = games or 20
    g = G2048()
    print(f"2048: training a fresh 4x6patt network by TD(0), alpha 0.1, for {train_seconds:.0f} s", file=f, flush=True)
    L = NTupleLearner("4x6patt", alpha=0.1)
    t0 = time.perf_counter()
    last = t0
    chunk_scores, chunk_tiles = [], []
    k = 0
    every = min(15.0, max(train_seconds / 4, 1e-3))
    while True:
        st = L.play_episodes(50, seed * 7919 + k)
        k += 1
        chunk_scores.append(st.returns)
        chunk_tiles.append(st.extra["rate_2048"] * len(st.returns))
        now = time.perf_counter()
        done = now - t0 >= train_seconds
        if now - last >= every or done:
            sc = np.concatenate(chunk_scores)
            print(f"  {now - t0:5.0f} s  {L.episodes:6,} games  {L.moves / (now - t0):,.0f} moves/s  "
                  f"last {len(sc)} games: mean score {sc.mean():8,.0f}, 2048 reached {100 * sum(chunk_tiles) / len(sc):.0f}%",
                  file=f, flush=True)
            chunk_scores, chunk_tiles, last = [], [], now
        if done:
            break
    contenders: list[tuple[str, Any]] = [(f"fresh net ({L.episodes:,} games), 1-ply", L.make_agent(1))]
    if os.path.isfile(DEFAULT_MODEL):
        try:
            contenders.append((f"shipped net {DEFAULT_MODEL}, 1-ply", load_agent(g, f"ntuple:model={DEFAULT_MODEL},ply=1")))
        except TdplayError as e:
            print(f"  shipped model not usable: {e}", file=f)
    else:
        print(f"  ({DEFAULT_MODEL} is not there: train one with 'tdplay train 2048 --out runs/2048' and save it "
              "with dtype=sparse16 to compare it too)", file=f)
    contenders += [("heuristic", load_agent(g, "heuristic")), ("random", load_agent(g, "random"))]
    print(f"\n{n} games each on the same tile streams (seed {seed}):", file=f, flush=True)
    root = np.random.SeedSequence(seed)
    for name, agent in contenders:
        t = time.perf_counter()
        scores, tiles = [], []
        for i in range(n):
            chance = np.random.default_rng(np.random.SeedSequence(root.entropy, spawn_key=(i, 0)))
            arng = np.random.default_rng(np.random.SeedSequence(root.entropy, spawn_key=(i, 1)))
            played = play_game(g, [agent], chance, [arng], record_moves=False)
            scores.append(played.score)
            tiles.append(g.max_tile(played.state))
        mean, ci = mean_ci(scores)
        tl = np.asarray(tiles)
        rates = ", ".join(f"≥{t} {100 * float(np.mean(tl >= t)):.0f}%" for t in (512, 1024, 2048, 4096, 8192))
        print(f"  {name:<44} mean score {mean:8,.0f} ± {ci:7,.0f}  max tile {tl.max():>5}  {rates}  "
              f"[{time.perf_counter() - t:.1f} s]", file=f, flush=True)


def cmd_convert(argv: list[str]) -> int:
    ap = _parser("tdplay convert 2048", "Convert an n-tuple net between tdplay's .npz model and TDL2048's .w weight\n"
                 "file (either way, by OUT's extension; the weights are copied exactly, float32). A .w file also\n"
                 "plays as it is: ntuple:model=FILE.w.\n\n"
                 "examples:\n  tdplay convert 2048 models/2048/model.npz runs/model.w\n"
                 "  tdplay convert 2048 runs/model.w runs/model.npz")
    ap.add_argument("model", help="a tdplay .npz model or a TDL2048 .w file")
    ap.add_argument("out", type=out_file, help="the file to write: .w for TDL2048, .npz for tdplay")
    ap.add_argument("--seed", type=SEED, default=0, help="accepted like every tdplay command; conversion is exact")
    args = ap.parse_args(argv)
    try:
        from games.g2048.model import load_model, save_model
        from games.g2048.tdl2048 import save_net
        net, meta = load_model(args.model)
        if args.out.endswith(".w"):
            save_net(net, args.out)
        elif args.out.endswith(".npz"):
            save_model(args.out, net, config=meta.get("config") or {"converted_from": os.path.abspath(args.model)})
        else:
            raise TdplayError(f"{args.out!r}: the output must end in .w (TDL2048) or .npz (tdplay)")
        print(f"{args.model} -> {args.out}: {len(net.patterns)} tuples ({net.pattern_string}), {net.size:,} weights")
    except TdplayError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    return 0


COMMANDS: dict[str, Callable[[list[str]], int]] = {"moves": cmd_moves, "bench": cmd_bench, "play": cmd_play,
                                                   "convert": cmd_convert}


if __name__ == "__main__":
    sys.exit(COMMANDS[sys.argv[1]](sys.argv[2:]))
