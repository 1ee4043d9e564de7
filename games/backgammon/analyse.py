"""``tdplay analyse backgammon FILE``: GNU Backgammon-style analysis of played games.

FILE is an arena ``results.jsonl`` (or its folder; every record is replayed with
``engine.records.replay_verified`` on the game of the file's header: ``backgammon`` is cubeless,
``backgammon:cube=money`` has the cube) or a Jellyfish ``.mat`` money session (``matimport``:
``parse_mat`` / ``replay_mat``, the left column is player 0).

What is measured, by the analyst (``td:model=MODEL,ply=P``, the project's fast numba search):

* **checker plays**: the analyst's search ranks the plays (``BackgammonSearch.search``: every legal
  play at 1-ply, the gnubg-style filter's candidates at ``P`` plies); the play made is valued at ``P``
  plies too (``evaluate_moves`` when the filter dropped it). Equity lost = best - played (>= 0, the
  mover's cubeless equity). A play the analyst's own search would make therefore loses exactly 0.
  Forced plays (one legal play) are not counted.
* **cube decisions** (cubeful games only): ``CubefulAgent.decision`` of the analyst (Janowski's
  money formulas on its cubeless chances: the net at ply 1, the 2-ply backup at ply 2, the 21-roll average of the 2-ply search's play's backup at ply 3). The
  doubler's error is the proper cubeful equity max(ND, min(DT, DP)) minus the chosen action's (no
  double: ND, double: min(DT, DP)); the taker's is max(-DT, -DP) minus -DT (take) or -DP (pass).
* every error is **normalised**, per unit of the cube (gnubg's "normalised"); the unnormalised error
  (times the cube value in effect) is reported beside the total. The error rate is gnubg's: 1000 x the
  total normalised error / the number of decisions (unforced checker plays, plus cube decisions),
  in milli-points per move (mpp). Unlike gnubg, which counts only "close or actual" cube decisions,
  every cube decision is counted.

A ``.mat`` file has no cube setting: its games are analysed with cube decisions only if some game
of the file has a double (a file without any double, such as a cubeless arena's export, is read as
cubeless: no cube decision is invented).

**Match play** (a ``backgammon:match=N`` arena's records, an N-point ``.mat`` file): the analyst plays
score-aware (``cubeful.CubefulAgent``): checker plays are ranked by the match-winning chance at the
game's score and cube (``match.equity_weights``), cube decisions by ``match.match_cube_decision``
(Kazaross-XG2). Every error is then in gnubg's normalised match units, EMG (equivalent to money game:
the match-winning chances scaled so that winning a single game at this score and cube is +1 and
losing one -1), and the match-winning chance it cost (MWC, in %) is reported beside the total, as
gnubg reports match errors (mEMG and MWC). The equity chart shows player 0's match-winning chance.
A ``.mat`` match's games are analysed one by one (each from its score line; the Crawford game is
inferred from the scores); an arena match record is one match, its games in order.
"""
from __future__ import annotations

import json
import os
import sys
from dataclasses import dataclass, field
from typing import Any

from engine.game import TdplayError

DEFAULT_MODEL = "models/backgammon/model.pt"

# GNU Backgammon's ratings of a normalised error rate per move (analysis.c, arThrsRating /
# GetRating: the rating is the best one whose threshold the rate is below; the manual's "Overall
# rating", https://www.gnu.org/software/gnubg/manual/html_node/Overall-rating.html): thresholds in
# equity per move 0.035, 0.026, 0.018, 0.012, 0.008, 0.005, 0.002, here in milli-points.
RATINGS = ((2.0, "Supernatural"), (5.0, "World class"), (8.0, "Expert"), (12.0, "Advanced"),
           (18.0, "Intermediate"), (26.0, "Casual player"), (35.0, "Beginner"))


def rating(mpp: float | None) -> str:
    """gnubg's rating word of an error rate in milli-points per move ("N/A" without decisions)."""
    if mpp is None:
        return "N/A"
    for limit, word in RATINGS:
        if mpp < limit:
            return word
    return "Awful!"


@dataclass
class Decision:
    game: int                 # the game's number in the file (1-based)
    number: int               # the decision's number in the game (1-based, every decision counted)
    player: int               # 0 or 1
    kind: str                 # "checker" | "cube"
    position: str             # game.to_text of the state decided in
    dice: str                 # "31" ("" for a cube decision)
    played: str
    best: str
    played_eq: float          # mover's view, normalised (per unit of the cube; EMG in a match)
    best_eq: float
    cube: int                 # the cube value in effect (1 in a cubeless game)
    forced: bool = False
    mwc_per_unit: float = 0.0  # match play: the mover's MWC per unit of normalised value (0: money)

    @property
    def loss(self) -> float:
        return max(0.0, self.best_eq - self.played_eq)


@dataclass
class GameAnalysis:
    number: int
    names: tuple[str, str]
    decisions: list[Decision] = field(default_factory=list)
    equity: list[tuple[int, float]] = field(default_factory=list)   # (decision number, player-0 equity or MWC)
    label: str = ""
    match_length: int = 0


@dataclass
class Stats:
    checker: int = 0          # unforced checker plays
    cube: int = 0             # cube decisions
    checker_loss: float = 0.0
    cube_loss: float = 0.0
    unnormalised: float = 0.0   # money: times the cube in effect; match: the MWC lost

    def add(self, d: Decision) -> None:
        if d.kind == "cube":
            self.cube += 1
            self.cube_loss += d.loss
        elif not d.forced:
            self.checker += 1
            self.checker_loss += d.loss
        else:
            return
        self.unnormalised += d.loss * (d.mwc_per_unit if d.mwc_per_unit else d.cube)

    @property
    def total(self) -> float:
        return self.checker_loss + self.cube_loss

    @property
    def mpp(self) -> float | None:
        n = self.checker + self.cube
        return 1000.0 * self.total / n if n else None

    @property
    def checker_mpp(self) -> float | None:
        return 1000.0 * self.checker_loss / self.checker if self.checker else None


def stats_of(decisions: list[Decision], player: int | None = None) -> Stats:
    st = Stats()
    for d in decisions:
        if player is None or d.player == player:
            st.add(d)
    return st


# ------------------------------------------------------------------------------------------------
# the analyst
# ------------------------------------------------------------------------------------------------
class Analyst:
    """The td agent at ``ply`` on the cubeful game: its search prices checker plays, its cube
    policy prices cube decisions (Janowski in money play; in a match, score-aware play and
    match-equity cube decisions)."""

    def __init__(self, model: str, ply: int):
        from engine.registry import load_game
        if int(ply) not in (1, 2, 3):
            raise TdplayError(f"--ply {ply}: the analysis ply is 1, 2 or 3")
        if not os.path.isfile(model):
            raise TdplayError(f"--model {model}: no such file")
        self.model, self.ply = model, int(ply)
        self._agents: dict[int, Any] = {}
        self.use(load_game("backgammon", cube="money"))

    def use(self, game: Any) -> None:
        """Analyse ``game``'s states: money play or an N-point match (an agent per match length)."""
        from engine.registry import load_agent
        from .search import BackgammonSearch
        L = int(getattr(game, "match_length", 0))
        if L not in self._agents:
            agent = load_agent(game, f"td:model={self.model},ply={self.ply}")
            if not isinstance(agent.search, BackgammonSearch):
                raise TdplayError(f"--model {self.model}: the analysis needs a 198/200/211-input sigmoid backgammon net")
            self._agents[L] = agent
        self.agent = self._agents[L]
        self.search = self.agent.search
        self.match_length = L

    def mwc_per_unit(self, s: Any) -> float:
        """The MWC of one normalised unit for the player to move in ``s`` (0 in money play)."""
        if not self.match_length:
            return 0.0
        from .match import emg_to_mwc
        L, me = self.match_length, self.agent.game.current_player(s)
        away = (L - s.score[me], L - s.score[1 - me])
        return emg_to_mwc(1.0, *away, s.cube, s.crawford) - emg_to_mwc(0.0, *away, s.cube, s.crawford)

    def checker(self, s: Any, move: Any) -> tuple[Any, float, float, int]:
        """(best play, its value, the played move's value, number of legal plays): mover's view,
        cubeless money equity, or in a match the normalised match equity at ``s``'s score."""
        self.agent.follow_score(s)
        pos = getattr(s, "pos", s)
        res = self.search.search(pos)
        best_m, best_v = res.scores[0]
        mine = dict(res.scores).get(move)
        if mine is None:
            mine = float(self.search.evaluate_moves(pos, [move], self.ply)[0])
        if mine > best_v:           # dropped by the root filter, yet better at full depth
            best_m, best_v = move, mine
        return best_m, float(best_v), float(mine), len(res.info["shallow"])

    def cube(self, s: Any, action: Any) -> tuple[str, float, float]:
        """(the right action's words, its equity, the chosen action's equity), the decider's view,
        normalised to the cube (in a match: the decider's MWC turned into normalised units)."""
        from .cubeful import DECIDE, DOUBLE, TAKE
        d = self.agent.decision(s)
        roller = s.pos.turn
        if self.match_length:
            from .match import mwc_to_emg
            L = self.match_length
            away = (L - s.score[roller], L - s.score[1 - roller])
            norm = lambda v: mwc_to_emg(v, *away, s.cube, s.crawford)   # noqa: E731  the roller's MWC, normalised
        else:
            norm = lambda v: v   # noqa: E731
        nd, dt, dp = norm(d.nd), norm(d.dt), norm(d.dp)
        if s.phase == DECIDE:
            mine = min(dt, dp) if action == DOUBLE else nd
            best = max(nd, min(dt, dp)) if getattr(d, "can_double", True) else nd
            return ("double" if d.double else "no double") + f" ({d.action})", float(best), float(mine)
        mine = -dt if action == TAKE else -dp
        return f"{d.response} ({d.action})", float(max(-dt, -dp)), float(mine)


def analyse_steps(analyst: Analyst, game: Any, steps: list[tuple[Any, Any]], number: int,
                  names: tuple[str, str], cubeful: bool, label: str = "") -> GameAnalysis:
    """The analysis of one game (or one match) from its decisions: (state decided in, move made) in order."""
    from .cubeful import DECIDE, OFFERED, CubeAction
    analyst.use(game)
    L = analyst.match_length
    ga = GameAnalysis(number, names, label=label, match_length=L)
    for k, (s, m) in enumerate(steps, 1):
        phase = getattr(s, "phase", 0)
        player = game.current_player(s)
        per = analyst.mwc_per_unit(s)
        if phase in (DECIDE, OFFERED) or isinstance(m, CubeAction):
            if not cubeful:
                continue
            best, best_eq, mine = analyst.cube(s, m)
            ga.decisions.append(Decision(number, k, player, "cube", game.to_text(s), "", game.format_move(s, m),
                                         best, mine, best_eq, int(s.cube), mwc_per_unit=per))
            continue
        pos = getattr(s, "pos", s)
        best_m, best_v, mine, n = analyst.checker(s, m)
        base = getattr(game, "base", game)
        ga.decisions.append(Decision(number, k, player, "checker", game.to_text(s), f"{pos.dice[0]}{pos.dice[1]}",
                                     base.format_move(pos, m), base.format_move(pos, best_m), mine, best_v,
                                     int(getattr(s, "cube", 1)), forced=n <= 1, mwc_per_unit=per))
        v0 = mine if pos.turn == 0 else -mine
        if L:                      # the chart of a match: player 0's match-winning chance
            from .match import emg_to_mwc
            v0 = emg_to_mwc(v0, L - s.score[0], L - s.score[1], s.cube, s.crawford)
        ga.equity.append((k, v0))
    return ga


# ------------------------------------------------------------------------------------------------
# reading files
# ------------------------------------------------------------------------------------------------
def _results_path(path: str) -> str:
    if os.path.isdir(path):
        inner = os.path.join(path, "results.jsonl")
        if not os.path.isfile(inner):
            raise TdplayError(f"{path}: a folder without results.jsonl")
        return inner
    if not os.path.exists(path):
        raise TdplayError(f"{path}: no such file")
    return path


def read_file(path: str) -> tuple[str, str]:
    """(kind "jsonl" | "mat", the text) of FILE."""
    p = _results_path(path)
    try:
        with open(p, encoding="utf-8") as f:
            text = f.read()
    except (OSError, UnicodeDecodeError) as e:
        raise TdplayError(f"{p}: cannot be read ({getattr(e, 'strerror', None) or e})") from None
    return ("jsonl" if text.lstrip().startswith("{") else "mat"), text


def _jsonl(text: str, path: str) -> tuple[dict[str, Any], list[dict[str, Any]]]:
    lines = [ln for ln in text.splitlines() if ln.strip()]
    header, games = None, []
    for i, ln in enumerate(lines):
        try:
            rec = json.loads(ln)
        except json.JSONDecodeError:
            if i == len(lines) - 1:       # a torn last write (an interrupted arena): the games before it
                break
            raise TdplayError(f"{path}: line {i + 1} is not JSON") from None
        if not isinstance(rec, dict):
            raise TdplayError(f"{path}: line {i + 1} is not a record")
        if rec.get("type") == "header":
            header = rec
        elif rec.get("type") == "game":
            games.append(rec)
    if header is None:
        raise TdplayError(f"{path}: no header line: not an arena results file")
    if header.get("game") != "backgammon":
        raise TdplayError(f"{path}: a results file of {header.get('game')!r}, not backgammon")
    if not games:
        raise TdplayError(f"{path}: the file has no games")
    return header, games


def _pick(n_games: int, only: int | None) -> list[int]:
    if only is None:
        return list(range(1, n_games + 1))
    if not 1 <= only <= n_games:
        raise TdplayError(f"--game {only}: the file has {n_games} game(s)")
    return [only]


def analyse_file(path: str, analyst: Analyst, only: int | None = None) -> tuple[list[GameAnalysis], dict[str, Any]]:
    """The analyses of FILE's games (or game ``only``) and what the file is."""
    from engine.records import replay_verified
    from engine.registry import load_game
    kind, text = read_file(path)
    out = []
    if kind == "jsonl":
        p = _results_path(path)
        header, recs = _jsonl(text, p)
        params = dict(header.get("game_params") or {})
        try:
            game = load_game("backgammon", **params)
        except TypeError as e:
            raise TdplayError(f"{p}: game parameters {params}: {e}") from None
        cubeful = hasattr(game, "base")
        for n in _pick(len(recs), only):
            rec = recs[n - 1]
            seats = list(rec.get("seats") or [])
            if len(seats) != 2:
                raise TdplayError(f"{p}: game {n} is not a two-player record")
            rp = replay_verified(game, rec)
            steps = [(st.before, st.move) for st in rp.decisions()]
            label = f"{'match ' if getattr(game, 'match_length', 0) else ''}record id {rec.get('id')}"
            out.append(analyse_steps(analyst, game, steps, n, (seats[0], seats[1]), cubeful, label=label))
        what = {"kind": "arena results", "game": "backgammon" + (":" + ",".join(f"{k}={v}" for k, v in params.items())
                                                                if params else ""), "cubeful": cubeful,
                "match": int(getattr(game, "match_length", 0))}
        return out, what
    from .matimport import parse_mat, replay_mat
    mat = parse_mat(text)
    L = mat.match_length
    if L > 25:
        raise TdplayError(f"{path}: a {L}-point match: match play is analysed up to 25 points (the match equity table's)")
    game = load_game("backgammon", match=L) if L else load_game("backgammon", cube="money")
    cubeful = bool(L) or any(a.kind == "double" for g in mat.games for a in g.actions)
    for n in _pick(len(mat.games), only):
        rp = replay_mat(mat, n, game)
        mg = mat.games[n - 1]
        label = f"score {mg.scores[0]}-{mg.scores[1]} in a {L}-point match" if L else ""
        if L and rp.decisions and getattr(rp.decisions[0], "crawford", False):
            label += ", the Crawford game"
        out.append(analyse_steps(analyst, game, list(zip(rp.decisions, rp.moves)), n, mg.players, cubeful,
                                 label=label))
    if L:
        return out, {"kind": f".mat {L}-point match", "game": f"backgammon:match={L}", "cubeful": True, "match": L}
    return out, {"kind": ".mat money session", "game": "backgammon:cube=money" if cubeful else
                 "backgammon (no double in the file: read as cubeless)", "cubeful": cubeful}


# ------------------------------------------------------------------------------------------------
# the report
# ------------------------------------------------------------------------------------------------
def _f(v: float | None, fmt: str = ".1f") -> str:
    return "-" if v is None else format(v, fmt)


def _row(name: str, st: Stats, match: bool = False) -> str:
    extra = f"{100 * st.unnormalised:.2f}%" if match else f"{st.unnormalised:.3f}"
    return (f"| {name} | {st.checker} | {st.cube} | {st.checker_loss:.3f} | {st.cube_loss:.3f} | {st.total:.3f} "
            f"({extra}) | {_f(st.checker_mpp)} | {_f(st.mpp)} | {rating(st.mpp)} |")


def _head(match: bool) -> str:
    what = "MWC lost" if match else "unnormalised"
    return (f"| player | checker decisions | cube decisions | checker error | cube error | total error ({what}) "
            "| checker mpp | mpp | rating |\n|---|---:|---:|---:|---:|---:|---:|---:|---|")


def report(games: list[GameAnalysis], what: dict[str, Any], path: str, ply: int, model: str, top: int) -> str:
    match = bool(what.get("match"))
    if match:
        units = ("Errors are match equity lost by the analyst's values in gnubg's **normalised** units (EMG: "
                 "the match-winning chances scaled so that a single game won at the score and cube is +1, one "
                 "lost -1; the analyst plays score-aware and decides the cube by the match equity table); the "
                 "match-winning chance lost, MWC, in brackets.")
    else:
        units = ("Errors are equity lost by the analyst's values, **normalised** (per unit of the cube; the "
                 "unnormalised total, times the cube in effect, in brackets).")
    lines = [f"# Analysis of {path}", "",
             f"{what['kind']}, {what['game']}; {len(games)} game(s) analysed by td:model={model},ply={ply}.", "",
             units + " Checker decisions exclude forced "
             "plays; mpp = 1000 x total normalised error / decisions (milli-points per move, gnubg's error "
             "rate; checker mpp: checker plays alone); rating: gnubg's words for the mpp.", ""]
    totals: dict[str, Stats] = {}
    for ga in games:
        lines += [f"## Game {ga.number}" + (f" ({ga.label})" if ga.label else ""), "", _head(match)]
        for p in (0, 1):
            st = stats_of(ga.decisions, p)
            lines.append(_row(f"{ga.names[p]} (player {p})", st, match))
            agg = totals.setdefault(ga.names[p], Stats())
            for k in ("checker", "cube", "checker_loss", "cube_loss", "unnormalised"):
                setattr(agg, k, getattr(agg, k) + getattr(st, k))
        lines.append("")
    if len(games) > 1:
        lines += ["## All games", "", _head(match)] + [_row(name, st, match) for name, st in totals.items()] + [""]
    worst = sorted((d for ga in games for d in ga.decisions if d.loss > 0),
                   key=lambda d: (-d.loss, d.game, d.number))[:top]
    lines += [f"## The {len(worst)} worst mistake(s)", ""]
    if worst:
        lines += ["| game | move | player | position | dice | played | best | equity lost |",
                  "|---:|---:|---|---|---|---|---|---:|"]
        names = {ga.number: ga.names for ga in games}
        for d in worst:
            lines.append(f"| {d.game} | {d.number} | {names[d.game][d.player]} | `{d.position}` | {d.dice or 'cube'} | "
                         f"{d.played} ({d.played_eq:+.3f}) | {d.best} ({d.best_eq:+.3f}) | {d.loss:.3f} |")
    elif top and not any(d.loss > 0 for ga in games for d in ga.decisions):
        lines.append("none: every decision was the analyst's own")
    return "\n".join(lines) + "\n"


def plot(games: list[GameAnalysis], path: str) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(9, 4.5))
    for ga in games:
        if ga.equity:
            xs, ys = zip(*ga.equity)
            ax.plot(xs, ys, label=f"game {ga.number}", lw=1.2)
    match = any(ga.match_length for ga in games)
    ax.axhline(0.5 if match else 0.0, color="grey", lw=0.6)
    ax.set_xlabel("move")
    ax.set_ylabel("match-winning chance of player 0" if match else "cubeless equity of player 0")
    ax.set_title("the analyst's equity after each checker play")
    if len(games) <= 12:
        ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def cmd_analyse(argv: list[str]) -> int:
    import argparse
    from engine.inputs import Parser, out_dir
    ap = Parser(
        prog="tdplay analyse backgammon",
        description="GNU Backgammon-style analysis of played games: every checker play and cube decision priced\n"
                    "by a td model's search, equity lost per player, error rate in milli-points per move (mpp)\n"
                    "with gnubg's rating words, the worst mistakes, and an equity chart with --out.\n"
                    "FILE: an arena results.jsonl (or its folder) or a Jellyfish .mat file, money session or\n"
                    "N-point match (match play: score-aware plays, match-equity cube decisions, errors in EMG and MWC).",
        epilog="example: tdplay analyse backgammon runs/arena-bg/results.jsonl --ply 1 --top 5",
        formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("file", metavar="FILE", help="results.jsonl (or the arena's --out folder) or a .mat file")
    ap.add_argument("--ply", type=int, default=2, help="the analyst's search depth: 1, 2 or 3 (default 2)")
    ap.add_argument("--model", default=DEFAULT_MODEL, help=f"the analyst's model (default {DEFAULT_MODEL})")
    ap.add_argument("--game", type=int, help="only game N (1-based, in the file's order)")
    ap.add_argument("--out", help="folder for analysis.md and equity.png")
    ap.add_argument("--top", type=int, default=10, help="worst mistakes listed (default 10)")
    argv = list(argv)
    if argv and argv[0] == "backgammon":
        argv = argv[1:]
    try:
        args = ap.parse_args(argv)
        if args.ply not in (1, 2, 3):
            raise TdplayError(f"--ply {args.ply}: the analysis ply is 1, 2 or 3")
        if args.top < 0:
            raise TdplayError(f"--top {args.top}: must be at least 0")
        if args.out:
            out_dir(args.out)
        _results_path(args.file)
        analyst = Analyst(args.model, args.ply)
        games, what = analyse_file(args.file, analyst, args.game)
        text = report(games, what, args.file, args.ply, args.model, args.top)
        print(text, end="")
        if args.out:
            os.makedirs(args.out, exist_ok=True)
            with open(os.path.join(args.out, "analysis.md"), "w") as f:
                f.write(text)
            plot(games, os.path.join(args.out, "equity.png"))
            print(f"wrote {os.path.join(args.out, 'analysis.md')} and {os.path.join(args.out, 'equity.png')}")
        return 0
    except TdplayError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
