"""The one self-play trainer: any game, any learner (engine.learner.Learner), any exploration.

It asks the learner for chunks of episodes (chunk k is seeded by SeedSequence(seed, k)), and around
them: a progress bar (games/s, recent mean return, TD error), metrics to CSV and TensorBoard, a
learning-curve PNG, periodic evaluation by the ``evaluation`` it is handed (the command line hands it
``eval.evaluation.evaluate_agent``), and atomic checkpoints every N games and
every M minutes. ``resume=True`` continues a killed run from its last checkpoint; because chunks are
seeded by index, a resumed run reproduces the uninterrupted run's weights exactly.

Interrupts (Ctrl-C, and SIGTERM where the command turns it into KeyboardInterrupt): a checkpoint can
only describe a chunk boundary (chunk k is seeded by k, and a learner interrupted inside its call may
hold half-updated weights and counters). So an interrupt that lands inside a chunk is held until the
chunk ends; the chunk is then counted and logged, a checkpoint is saved, and the run stops. One that
lands between chunks (evaluation, logging, saving) saves the state at once; an evaluation it cut short
is recorded as due in the checkpoint and played first on resume, with the same seed and weights. A
second interrupt during a chunk stops at once, and that chunk is dropped: the checkpoint on disk is then
the last one saved (``checkpoint_games`` says which, None if there is none).
"""
from __future__ import annotations

import csv
import json
import os
import signal
import sys
import threading
import time
from dataclasses import asdict, dataclass, field
from typing import Any, Callable

import numpy as np

from engine.game import Game, TdplayError
from engine.learner import Evaluation, EvaluationRequest, Learner
from engine.params import current_names
from engine.checkpoint import load_checkpoint, save_checkpoint


class ScalarWriter:
    """TensorBoard scalars written with the tensorboard package's own event writer: torch is not imported
    for it (a numpy learner's run never loads torch; its import alone took 1.3 s). ``purge_step`` is
    written as a session start at that step, so a resumed run's TensorBoard drops the steps logged
    after the checkpoint it resumed from, as torch's ``SummaryWriter(purge_step=)`` does."""

    def __init__(self, folder: str, purge_step: int = 0):
        from tensorboard.compat.proto.event_pb2 import Event, SessionLog
        from tensorboard.compat.proto.summary_pb2 import Summary
        from tensorboard.summary.writer.event_file_writer import EventFileWriter
        os.makedirs(folder, exist_ok=True)
        self._events = EventFileWriter(folder)
        self._Event, self._Summary = Event, Summary
        self._events.add_event(Event(step=int(purge_step), wall_time=time.time(),
                                     session_log=SessionLog(status=SessionLog.START)))

    def add_scalar(self, tag: str, value: float, step: int) -> None:
        summary = self._Summary(value=[self._Summary.Value(tag=tag, simple_value=float(value))])
        self._events.add_event(self._Event(step=int(step), wall_time=time.time(), summary=summary))

    def close(self) -> None:
        self._events.close()


@dataclass
class TrainConfig:
    games: int = 1000
    chunk: int = 50                    # games per learner call; checkpoints fall on chunk boundaries
    checkpoint_every: int = 500        # games
    checkpoint_minutes: float = 5.0    # also checkpoint at the first chunk end this long after the last; 0 = off
    eval_every: int = 0                # games; 0 = no periodic evaluation
    eval_games: int = 100
    eval_opponent: str | None = None   # agent spec; None = score the learner alone (one-player games)
    out: str = "runs/train"
    seed: int = 0
    tensorboard: bool = True
    plot: bool = True                  # learning_curve.png at the end (matplotlib's import alone is about 1 s)
    progress: bool = True
    extra: dict[str, Any] = field(default_factory=dict)


def chunk_cuts(cfg: TrainConfig) -> list[int]:
    """The evaluation and checkpoint periods that are not multiples of ``chunk``: they cut chunks short."""
    return sorted({e for e in (cfg.eval_every, cfg.checkpoint_every) if e > 0 and e % cfg.chunk})


def chunk_end(played: int, cfg: TrainConfig) -> int:
    """Games played at the end of the chunk that starts after ``played``: the next multiple of
    ``chunk``, ``eval_every`` or ``checkpoint_every`` (counted from the run's start), or ``games``,
    whichever comes first. Evaluations and checkpoints so fall exactly on their multiples, and a run's
    chunks, and so its seeds and weights, depend on these settings alone, not on where it was resumed."""
    return min([cfg.games] + [(played // e + 1) * e for e in (cfg.chunk, cfg.eval_every, cfg.checkpoint_every)
                              if e > 0])


def chunk_seed(seed: int, chunk_index: int) -> int:
    """The seed of chunk ``chunk_index`` of a run seeded by ``seed`` (independent of resumes)."""
    return int(np.random.SeedSequence(seed, spawn_key=(chunk_index,)).generate_state(1, dtype=np.uint32)[0])


class SelfPlayTrainer:
    """Trains ``learner`` on ``game`` as ``config`` says; ``evaluation`` plays the periodic evaluations
    (needed when ``config.eval_every`` is set)."""

    def __init__(self, game: Game, learner: Learner, config: TrainConfig, evaluation: Evaluation | None = None,
                 on_chunk: Callable[[dict[str, Any]], None] | None = None, seconds: float | None = None):
        """``on_chunk`` is handed each chunk's metrics row as it is logged (a demo's own progress lines);
        ``seconds`` also ends the run at the first chunk end after that much training time."""
        if min(config.games, config.chunk, config.checkpoint_every, config.eval_games) < 1:
            raise TdplayError("games, chunk, checkpoint_every and eval_games must be at least 1")
        if config.eval_every < 0 or config.checkpoint_minutes < 0:
            raise TdplayError("eval_every and checkpoint_minutes must not be negative (0 = none)")
        if config.eval_every and evaluation is None:
            raise TdplayError("eval_every needs an evaluation to play (SelfPlayTrainer(..., evaluation=...))")
        self.game, self.learner, self.cfg = game, learner, config
        self.evaluation = evaluation
        self.on_chunk, self.seconds = on_chunk, seconds
        self.games_played = 0
        self.chunks_done = 0
        self.out = config.out
        self.checkpoint_path = os.path.join(self.out, "checkpoint.pt")
        self.model_path = os.path.join(self.out, "model" + getattr(learner, "model_suffix", ".pt"))
        self.metrics_path = os.path.join(self.out, "metrics.csv")
        self.eval_path = os.path.join(self.out, "eval.csv")
        self._writer = None
        self.seconds_before = 0.0   # training time of earlier sessions of a resumed run
        self._started = time.perf_counter()
        self.checkpoint_games: int | None = None   # games of the checkpoint on disk (None: no checkpoint)
        self._eval_due = False      # an evaluation is due at games_played and not yet logged
        self._clock = time.monotonic

    # -- checkpoints -------------------------------------------------------------------------
    def save(self) -> None:
        save_checkpoint(self.checkpoint_path, game=self.game.name, encoder=self.learner.encoder_name,
                        games_played=self.games_played, chunks_done=self.chunks_done,
                        config={"learner": self.learner.config(), **self._schedule()},
                        learner_state=self.learner.state_dict(),
                        extra={"seconds": self.elapsed(), "eval_due": self._eval_due})
        self.checkpoint_games = self.games_played
        self.learner.save_model(self.model_path)

    def restore(self) -> None:
        for name in os.listdir(self.out):  # temp files of a write that a kill interrupted
            if ".pt.tmp" in name or ".npz.tmp" in name:
                os.remove(os.path.join(self.out, name))
        ck = load_checkpoint(self.checkpoint_path, game=self.game.name, encoder=self.learner.encoder_name)
        cfg = ck["config"]
        mine = json.loads(json.dumps({"learner": self.learner.config(), **self._schedule()}))
        saved = current_names(cfg.get("learner", {}))   # settings renamed since (lambda -> lam) read as now
        for k, v in self._defaults_of_new_settings(saved).items():  # settings added after the run began
            if k in mine["learner"] and mine["learner"][k] == v:
                saved[k] = v
        cfg = {**cfg, "learner": saved}
        if cfg != mine:
            diff = sorted(k for k in set(saved) | set(mine["learner"])
                          if saved.get(k) != mine["learner"].get(k))
            if cfg.get("seed") != mine["seed"]:
                diff.append("seed")
            if cfg.get("chunk") != mine["chunk"]:
                diff.append("chunk")
            if cfg.get("cuts") != mine.get("cuts"):
                diff.append(f"eval_every / checkpoint_every, which cut its chunks at multiples of "
                            f"{cfg.get('cuts') or 'none'}")
            raise TdplayError(f"{self.checkpoint_path}: the run was started with other settings "
                              f"({', '.join(diff)}); resume with the same settings or use another --out")
        self.learner.load_state_dict(ck["learner"])
        self.games_played, self.chunks_done = ck["games_played"], ck["chunks_done"]
        self.seconds_before = float(ck["extra"].get("seconds", 0.0))
        self._eval_due = bool(ck["extra"].get("eval_due", False))
        self.checkpoint_games = self.games_played
        for path in (self.metrics_path, self.eval_path):
            _truncate_csv(path, self.games_played)

    def _save_between_chunks(self, in_chunk: bool, hold: Any) -> bool:
        """Save the games played since the last checkpoint when the learner's state is the one
        ``games_played`` describes (outside a chunk), held against a further interrupt; True if it saved."""
        if in_chunk or self.checkpoint_games == self.games_played:
            return False
        hold.holding = True
        self.save()
        return True

    def _schedule(self) -> dict[str, Any]:
        """What fixes the run's chunks, and so its seeds: the seed, chunk and any cutting periods."""
        cuts = chunk_cuts(self.cfg)
        return {"seed": self.cfg.seed, "chunk": self.cfg.chunk, **({"cuts": cuts} if cuts else {})}

    def elapsed(self) -> float:
        """Seconds of training in this run, earlier sessions of a resumed run included."""
        return self.seconds_before + time.perf_counter() - self._started

    # -- metrics -------------------------------------------------------------------------------
    def _tb(self):
        if self._writer is None and self.cfg.tensorboard:
            try:
                self._writer = ScalarWriter(os.path.join(self.out, "tb"), purge_step=self.games_played)
            except Exception:  # tensorboard missing or broken: CSV still has everything
                self.cfg.tensorboard = False
        return self._writer

    def _log(self, path: str, row: dict[str, Any]) -> None:
        new = not os.path.exists(path) or os.path.getsize(path) == 0
        with open(path, "a", newline="") as f:
            w = csv.DictWriter(f, fieldnames=list(row))
            if new:
                w.writeheader()
            w.writerow(row)
        tb = self._tb()
        if tb is not None:
            prefix = "eval" if path == self.eval_path else "train"
            for k, v in row.items():
                if k != "games" and isinstance(v, (int, float)):
                    tb.add_scalar(f"{prefix}/{k}", v, row["games"])

    def evaluate(self) -> dict[str, Any]:
        """One evaluation row: the games played so far, then what the evaluation reports."""
        if self.evaluation is None:
            raise TdplayError("this trainer was given no evaluation to play")
        cfg = self.cfg
        request = EvaluationRequest(cfg.eval_games, cfg.eval_opponent, cfg.seed,
                                    chunk_seed(cfg.seed + 1, self.chunks_done))
        return {"games": self.games_played, **self.evaluation(self.game, self.learner.make_agent(), request)}

    # -- the loop -------------------------------------------------------------------------------
    def _defaults_of_new_settings(self, saved: dict[str, Any]) -> dict[str, Any]:
        """Constructor defaults of the learner's settings that a checkpoint's config does not name:
        a checkpoint written before a setting existed resumes when that setting is left at its default."""
        import inspect

        params = inspect.signature(type(self.learner)).parameters
        return {k: json.loads(json.dumps(p.default)) for k, p in params.items()
                if k not in saved and p.default is not inspect.Parameter.empty}

    def run(self, resume: bool = False) -> dict[str, Any]:
        cfg = self.cfg
        if resume and not os.path.exists(self.checkpoint_path):
            raise TdplayError(f"no checkpoint in {self.out}; nothing to resume")
        os.makedirs(self.out, exist_ok=True)
        if resume:
            self.restore()
        elif os.path.exists(self.checkpoint_path):
            raise TdplayError(f"{self.out} already holds a run; pass --resume to continue it or choose another --out")
        else:
            logged = [p for p in (self.metrics_path, self.eval_path) if _data_rows(p)]
            if logged:     # an earlier run's figures (its checkpoint gone): never deleted silently
                raise TdplayError(f"{self.out} holds an earlier run's {os.path.basename(logged[0])} but no checkpoint "
                                  f"to resume; choose another --out or remove that file")
            for path in (self.metrics_path, self.eval_path):
                if os.path.exists(path):   # a header without rows: nothing was learned
                    os.remove(path)
        with open(os.path.join(self.out, "config.json"), "w") as f:
            json.dump({"train": asdict(cfg), "learner": self.learner.config(), "game": self.game.name,
                       "encoder": self.learner.encoder_name}, f, indent=2, default=str)
        bar = None
        if cfg.progress:
            from tqdm import tqdm
            bar = tqdm(total=cfg.games, initial=min(self.games_played, cfg.games), unit="game",
                       dynamic_ncols=True, disable=None)
        last_ck = self.games_played
        self._started = time.perf_counter()
        last_ck_time = self._clock()
        summary: dict[str, Any] = {}
        in_chunk = interrupted = False
        hold = _HeldInterrupts()
        with hold:
            try:
                if self._eval_due and cfg.eval_every:    # cut short by an interrupt: play it before going on
                    self._evaluate_and_log(bar, hold)
                while self.games_played < cfg.games and not (self.seconds and self.elapsed() >= self.seconds):
                    n = chunk_end(self.games_played, cfg) - self.games_played
                    t0 = time.perf_counter()
                    hold.holding = in_chunk = True
                    stats = self.learner.play_episodes(n, chunk_seed(cfg.seed, self.chunks_done))
                    dt = max(time.perf_counter() - t0, 1e-9)
                    self.games_played += n
                    self.chunks_done += 1
                    in_chunk = False
                    row = {"games": self.games_played, "seconds": round(self.elapsed(), 3),
                           "games_per_s": round(n / dt, 2), "mean_return": round(float(np.mean(stats.returns)), 4),
                           "mean_length": round(float(np.mean(stats.lengths)), 2), "td_error": round(stats.td_error, 6)}
                    row.update({k: round(float(v), 6) for k, v in sorted(stats.extra.items())})
                    self._log(self.metrics_path, row)
                    summary = row
                    if self.on_chunk is not None:
                        self.on_chunk(row)
                    if bar is not None:
                        bar.update(n)
                        bar.set_postfix(gps=f"{row['games_per_s']:.1f}", ret=f"{row['mean_return']:.3g}",
                                        td=f"{row['td_error']:.4f}")
                    # evaluations fall on multiples of eval_every counted from the run's start, so a
                    # resumed run evaluates where the uninterrupted one does
                    if cfg.eval_every and self.games_played // cfg.eval_every > (self.games_played - n) // cfg.eval_every:
                        self._eval_due = True
                    hold.release()        # an interrupt held during the chunk stops the run here
                    if self._eval_due:
                        self._evaluate_and_log(bar, hold)
                    if (self.games_played % max(cfg.checkpoint_every, 1) == 0 or self.games_played >= cfg.games
                            or (cfg.checkpoint_minutes and self._clock() - last_ck_time >= 60 * cfg.checkpoint_minutes)):
                        hold.holding = True
                        self.save()
                        last_ck, last_ck_time = self.games_played, self._clock()
                        hold.release()
            except KeyboardInterrupt:
                # outside a chunk the learner's state is the one games_played describes: save it (held
                # against a further interrupt); inside one (a second interrupt) the chunk is dropped
                # and the checkpoint on disk stays the last one saved
                self._save_between_chunks(in_chunk, hold)
                interrupted = True
                raise
            except Exception:
                # an error between chunks (an evaluation, a log write, the progress bar): the learner's
                # state is still the one games_played describes, so the games since the last checkpoint
                # are kept; an error inside a chunk may have left the weights half-updated: not saved
                try:
                    if self._save_between_chunks(in_chunk, hold):
                        print(f"tdplay: saved a checkpoint at {self.games_played:,} games before stopping on "
                              "the error below", file=sys.stderr)
                except Exception:  # noqa: BLE001 - the original error is the one to report
                    pass
                raise
            finally:
                close = getattr(self.learner, "close", None)     # a learner's worker processes, if any
                if close is not None:
                    close(now=interrupted)
                if bar is not None:
                    bar.close()
                if self._writer is not None:
                    self._writer.close()
        if self.games_played == last_ck and not os.path.exists(self.checkpoint_path):
            self.save()
        if cfg.plot:
            plot_learning_curve(self.metrics_path, self.eval_path, os.path.join(self.out, "learning_curve.png"),
                                one_player=self.game.num_players == 1, eval_games=cfg.eval_games)
        return summary

    def _evaluate_and_log(self, bar, hold: "_HeldInterrupts") -> None:
        ev = self.evaluate()
        hold.holding = True       # the row and the flag together
        self._log(self.eval_path, ev)
        self._eval_due = False
        hold.release()
        if bar is not None:
            bar.write(eval_line(ev, self.cfg.eval_games))


class _HeldInterrupts:
    """While ``holding``, the first Ctrl-C or SIGTERM is held (a line on stderr says so) and handed to
    its own handler by ``release()``; a second one goes through at once. Only handlers that are Python
    functions (Python's KeyboardInterrupt for SIGINT, the tdplay command's for SIGTERM) are taken
    over, and only in the main thread; on exit they are put back."""

    def __init__(self):
        self.holding = False
        self.held: int | None = None
        self._old: dict[int, Any] = {}

    def __enter__(self) -> "_HeldInterrupts":
        if threading.current_thread() is threading.main_thread():
            for sig in (signal.SIGINT, signal.SIGTERM):
                h = signal.getsignal(sig)
                if callable(h):
                    self._old[sig] = h
                    signal.signal(sig, self._handle)
        return self

    def __exit__(self, *exc) -> None:
        for sig, h in self._old.items():
            signal.signal(sig, h)
        self._old.clear()

    def _handle(self, signum, frame) -> None:
        if self.holding and self.held is None:
            self.held = signum
            os.write(2, b"\ninterrupted: finishing the games in progress to save a consistent checkpoint "
                        b"(interrupt again to stop at once, keeping the last checkpoint)\n")
            return
        self._old[signum](signum, frame)

    def release(self) -> None:
        self.holding = False
        if self.held is not None:
            sig, self.held = self.held, None
            self._old[sig](sig, None)


def _data_rows(path: str) -> bool:
    """True if the CSV file at ``path`` holds a row below its header."""
    try:
        with open(path) as f:
            return sum(1 for line, _ in zip(f, range(2)) if line.strip()) > 1
    except OSError:
        return False


def _truncate_csv(path: str, games: int) -> None:
    """Drop metric rows written after the checkpoint a run resumes from."""
    if not os.path.exists(path):
        return
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    if not rows:
        return
    keep = [rows[0]] + [r for r in rows[1:] if r and int(float(r[0])) <= games]
    with open(path, "w", newline="") as f:
        csv.writer(f).writerows(keep)


def _num(x: float, like: float | None = None) -> str:
    """``x`` with thousands separators when it (or ``like``, the figure it goes with) is large."""
    return f"{x:,.0f}" if abs(x if like is None else like) >= 1000 else f"{x:.4g}"


def eval_line(ev: dict[str, Any], eval_games: int | None = None) -> str:
    """One evaluation row (``SelfPlayTrainer.evaluate``) as a sentence."""
    n = f", {eval_games:,} game{'s' * (eval_games != 1)}" if eval_games else ""
    ci = float(ev["ci"])
    finite = ci == ci and ci != float("inf")
    if ev.get("opponent") in (None, "", "none"):
        m = float(ev["points"])
        pm = f" ± {_num(ci, m)} (95% CI)" if finite else ""
        return f"evaluation at {int(ev['games']):,} games: mean score {_num(m)}{pm}{n}"
    pm = f" ± {ci:.3f}" if finite else ""
    score = f", score {100 * float(ev['score']):.1f}%" if ev.get("score") not in (None, "") else ""
    return (f"evaluation at {int(ev['games']):,} games against {ev['opponent']}: "
            f"{float(ev['points']):+.3f}{pm} points per game{' (95% CI)' if pm else ''}{score}{n}")


def chunk_line(row: dict[str, Any], one_player: bool = False) -> str:
    """The metrics row of one chunk (as ``metrics.csv`` holds it) as a sentence."""
    ret = float(row["mean_return"])
    parts = [f"{float(row['games_per_s']):,.1f} games/s",
             f"mean score {_num(ret)}" if one_player else f"mean return of the first player {ret:+.3f}",
             f"{float(row['mean_length']):,.1f} moves a game", f"mean |TD error| {float(row['td_error']):.4g}"]
    for k, v in row.items():
        if k in ("games", "seconds", "games_per_s", "mean_return", "mean_length", "td_error"):
            continue
        v = float(v)
        parts.append(f"{k.replace('_', ' ')} {100 * v:.1f}%" if k.endswith("_rate") or k.startswith("rate_")
                     else f"{k.replace('_', ' ')} {_num(v)}")
    return ", ".join(parts)


def plot_learning_curve(metrics_path: str, eval_path: str, png: str, one_player: bool = False,
                        eval_games: int | None = None) -> None:
    """The PNG of a run: the periodic evaluations with their 95% intervals (mean score of a
    one-player game, points per game against the opponent otherwise), then per chunk of self-play the
    score (one-player games only: in self-play of a two-player game both sides are the learner), the
    mean |TD error| and the moves per game, each with its moving mean when there are many chunks."""
    if not os.path.exists(metrics_path):
        return
    from matplotlib.figure import Figure     # no pyplot: its import alone cost 0.4 s of a short run
    from matplotlib.ticker import MaxNLocator, StrMethodFormatter
    with open(metrics_path, newline="") as f:
        rows = list(csv.DictReader(f))
    if not rows:
        return
    ev = []
    if os.path.exists(eval_path):
        with open(eval_path, newline="") as f:
            ev = list(csv.DictReader(f))
    games = np.array([float(r["games"]) for r in rows])
    panels = []
    if ev:
        panels.append("eval")
    if one_player and "fresh_score_mean" in rows[0]:    # restarts: only games started fresh measure strength
        panels.append(("fresh_score_mean", "self-play score of fresh games per chunk", "score"))
    elif one_player:
        panels.append(("mean_return", "self-play score per chunk", "score"))
    panels += [("td_error", "mean |TD error| per chunk", "|TD error|"),
               ("mean_length", "game length per chunk", "moves per game")]
    cols = 2 if len(panels) == 4 else len(panels)
    nrows = (len(panels) + cols - 1) // cols
    fig = Figure(figsize=(4.6 * cols, 3.6 * nrows))
    axes = fig.subplots(nrows, cols, squeeze=False)
    few = len(rows) <= 30                     # a handful of chunks: show the points themselves
    k = max(1, len(rows) // 50)
    for ax, panel in zip(axes.flat, panels):
        if panel == "eval":
            g = [float(r["games"]) for r in ev]
            p = np.array([float(r["points"]) for r in ev])
            ci = np.array([float(r["ci"]) for r in ev])
            ci = np.where(np.isfinite(ci), ci, 0.0)
            ax.errorbar(g, p, yerr=ci, marker="o", capsize=3)
            n = f"{eval_games:,} game{'s' * (eval_games != 1)}" if eval_games else "games"
            if ev[0].get("opponent") in (None, "", "none"):
                ax.set_title(f"evaluation: mean score of {n}")
                ax.set_ylabel("score (95% CI)")
                ax.yaxis.set_major_formatter(StrMethodFormatter("{x:,.0f}"))
            else:
                ax.set_title(f"evaluation against {ev[0]['opponent']} ({n})")
                ax.set_ylabel("points per game (95% CI)")
                ax.axhline(0, color="grey", lw=0.5)
        else:
            key, title, ylabel = panel
            y = np.array([float(r[key]) if r.get(key) not in (None, "") else np.nan for r in rows])
            kept = np.isfinite(y)                  # a chunk without a fresh game has no fresh score
            x, y = games[kept], y[kept]
            ax.plot(x, y, marker="o" if few else None, alpha=1.0 if k == 1 else 0.3,
                    label="per chunk")
            if k > 1 and len(y) >= k:
                ax.plot(x[k - 1:], np.convolve(y, np.ones(k) / k, mode="valid"),
                        label=f"moving mean of {k} chunks")
                ax.legend()
            ax.set_title(title)
            ax.set_ylabel(ylabel)
            if key in ("mean_return", "fresh_score_mean"):
                ax.yaxis.set_major_formatter(StrMethodFormatter("{x:,.0f}"))
        ax.set_xlabel("games")
        ax.xaxis.set_major_locator(MaxNLocator(5, integer=True))
        ax.xaxis.set_major_formatter(StrMethodFormatter("{x:,.0f}"))
    for ax in list(axes.flat)[len(panels):]:
        ax.axis("off")
    fig.tight_layout()
    fig.savefig(png, dpi=100)
