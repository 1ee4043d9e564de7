"""Reading a tournament's results file and summing its game records up: per-pair scores with
confidence intervals from the paired units, one-player score tables, and the ratings."""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Sequence

import numpy as np

from eval.arena import read_log
from eval.report import text_tables
from eval.schedule import pairs_of
from eval.stats import bootstrap_ratings, mean_ci


def read_results(path: str, repair: bool = False) -> tuple[dict[str, Any] | None, list[dict[str, Any]]]:
    """(header, game records) of a results file (``eval.arena.read_log``: a torn last line is skipped,
    and with ``repair`` cut off so that appends start on a clean line)."""
    header, rows = read_log(path, "arena results file", repair)
    return header, [r for r in rows if r.get("type") in ("game", "batch")]


def expand_batches(records: Sequence[dict[str, Any]], n_agents: int) -> list[dict[str, Any]]:
    """The records with every batch record (``eval.workers.play_batch``) replaced by one game record per
    game: game ``j`` (counted over the batches) of agent ``k`` gets index ``j`` and id ``j * n_agents + k``,
    the ids of one-game jobs, so a summary reads both kinds alike."""
    out: list[dict[str, Any]] = []
    for r in records:
        if r.get("type") != "batch":
            out.append(r)
            continue
        first, k = r["index"], r["agents"][0]          # a batch's index is its first game's
        share = r["seconds"] / max(1, r["games"])        # a game's share of the batch's time
        for i, (ret, length) in enumerate(zip(r["returns"], r["lengths"])):
            out.append({"type": "game", "id": (first + i) * n_agents + k, "pair": 0, "index": first + i,
                        "agents": [k], "seats": r["seats"], "returns": [ret], "length": length,
                        "summary": {key: col[i] for key, col in r["summaries"].items()}, "batch": r["id"],
                        "seconds": share, "think": share})
    return out


# --- summaries ------------------------------------------------------------------------------------------

@dataclass
class PairStats:
    a: str
    b: str
    games: int = 0
    wins: int = 0
    draws: int = 0
    losses: int = 0
    score: float = math.nan        # a's share, draws ½
    score_ci: float = math.nan     # 95 % half-width from paired units
    points: float = math.nan       # a's points per game (backgammon: 1/2/3)
    points_ci: float = math.nan
    reasons: dict[str, list[int]] = field(default_factory=dict)   # reason -> [a wins, draws, b wins]
    forfeits: int = 0
    # one-player games: paired difference of scores on the same seeds
    diff: float = math.nan
    diff_ci: float = math.nan
    better: float = math.nan       # share of seeds where a scored more (ties ½)


@dataclass
class SoloStats:
    agent: str
    games: int = 0
    mean: float = math.nan
    ci: float = math.nan
    scores: list[float] = field(default_factory=list)
    tile_rates: dict[int, float] = field(default_factory=dict)   # P(max tile ≥ t), see fill_tile_rates
    summary_means: dict[str, float] = field(default_factory=dict)
    max_tiles: list[int] = field(default_factory=list)            # each game's largest tile, if recorded


def fill_tile_rates(solo: Sequence[SoloStats]) -> None:
    """Every agent's share of games whose largest tile reached ``t``, for the same thresholds ``t`` for
    all agents: every tile any agent ended on and every power of two up to the largest of them, so an
    agent whose games all ended on 4096 or more reaches 1024 in 100% of them."""
    seen = {t for st in solo for t in st.max_tiles}
    if not seen:
        return
    top = max(seen)
    thresholds = sorted(seen | {1 << e for e in range(1, top.bit_length())})
    for st in solo:
        if st.max_tiles:
            a = np.asarray(st.max_tiles)
            st.tile_rates = {t: float(np.mean(a >= t)) for t in thresholds}


@dataclass
class Summary:
    game: str
    num_players: int
    agents: list[str]
    mode: str
    pairs: list[PairStats]
    solo: list[SoloStats]
    ratings: Any
    games: int
    sprt: Any = None
    mean_seconds: float = math.nan
    mean_think: float = math.nan
    move_stats: dict[str, dict[str, int]] = field(default_factory=dict)   # agent spec -> summed totals

    def lines(self) -> list[str]:
        return text_tables(self)


def score_of(rec: dict[str, Any], seat: int) -> float:
    w = rec["winner"]
    return 0.5 if w is None else (1.0 if w == seat else 0.0)


def summarise(header: dict[str, Any], records: Sequence[dict[str, Any]], bootstrap: int = 200,
              limit_pairs: int | None = None) -> Summary:
    specs = header["agents"]
    k = len(specs)
    vs = header.get("vs_index")
    solo_game = header["num_players"] == 1
    recs = sorted({r["id"]: r for r in expand_batches(records, k)}.values(), key=lambda r: r["id"])
    units: dict[tuple[int, int], list[tuple[float, int]]] = {}
    pairs_out: list[PairStats] = []
    solo_out: list[SoloStats] = []
    if solo_game:
        by_agent: dict[int, dict[int, dict]] = {i: {} for i in range(k)}
        for r in recs:
            by_agent[r["agents"][0]][r["index"]] = r
        for i in range(k):
            st = SoloStats(specs[i])
            rows = [by_agent[i][j] for j in sorted(by_agent[i])]
            st.games = len(rows)
            st.scores = [r["returns"][0] for r in rows]
            st.mean, st.ci = mean_ci(st.scores)
            st.max_tiles = [int(r["summary"]["max_tile"]) for r in rows if "max_tile" in r.get("summary", {})]
            keys = {key for r in rows for key, v in r.get("summary", {}).items() if isinstance(v, (int, float))}
            st.summary_means = {key: float(np.mean([r["summary"][key] for r in rows if key in r["summary"]]))
                                for key in sorted(keys)}
            solo_out.append(st)
        fill_tile_rates(solo_out)
        for i, j in pairs_of(k, vs):
            common = sorted(set(by_agent[i]) & set(by_agent[j]))
            ps = PairStats(specs[i], specs[j], games=len(common))
            d = [by_agent[i][s]["returns"][0] - by_agent[j][s]["returns"][0] for s in common]
            ps.diff, ps.diff_ci = mean_ci(d)
            u = [(1.0 if x > 0 else 0.5 if x == 0 else 0.0, 1) for x in d]
            ps.better = float(np.mean([x[0] for x in u])) if u else math.nan
            ps.wins = sum(x > 0 for x in d)
            ps.draws = sum(x == 0 for x in d)
            ps.losses = sum(x < 0 for x in d)
            units[(i, j)] = u
            pairs_out.append(ps)
    else:
        pairs = pairs_of(k, vs)
        by_pair: dict[int, dict[int, dict]] = {p: {} for p in range(len(pairs))}
        for r in recs:
            by_pair[r["pair"]][r["index"]] = r
        for p, (i, j) in enumerate(pairs):
            games = by_pair[p]
            if limit_pairs is not None:
                games = {g: r for g, r in games.items() if g < 2 * limit_pairs}
            ps = PairStats(specs[i], specs[j])
            scores, pts = {}, {}
            for g, r in sorted(games.items()):
                seat = r["agents"].index(i)
                sc = score_of(r, seat)
                scores[g], pts[g] = sc, r["returns"][seat]
                ps.wins += sc == 1.0
                ps.draws += sc == 0.5
                ps.losses += sc == 0.0
                ps.forfeits += r["forfeit"] is not None
                slot = ps.reasons.setdefault(r["reason"], [0, 0, 0])
                slot[0 if sc == 1.0 else 1 if sc == 0.5 else 2] += 1
            ps.games = len(scores)
            if ps.games:
                ps.score = sum(scores.values()) / ps.games
                ps.points = sum(pts.values()) / ps.games
            # the games of a pair share chance and opening: the pair is the independent unit
            u_s, u_p, u = [], [], []
            for q in sorted({g // 2 for g in scores}):
                gs = [g for g in (2 * q, 2 * q + 1) if g in scores]
                u_s.append(np.mean([scores[g] for g in gs]))
                u_p.append(np.mean([pts[g] for g in gs]))
                u.append((sum(scores[g] for g in gs), len(gs)))
            _, ps.score_ci = mean_ci(u_s)
            _, ps.points_ci = mean_ci(u_p)
            units[(i, j)] = u
            pairs_out.append(ps)
    anchor = vs if vs is not None else 0
    ratings = bootstrap_ratings(specs, units, anchor=anchor, samples=bootstrap, seed=int(header["seed"])) \
        if any(units.values()) else None
    secs = [r["seconds"] for r in recs]
    think = [r["think"] for r in recs]
    return Summary(header["game"], header["num_players"], list(specs), header["mode"], pairs_out, solo_out,
                   ratings, len(recs), mean_seconds=float(np.mean(secs)) if secs else math.nan,
                   mean_think=float(np.mean(think)) if think else math.nan, move_stats=sum_move_stats(specs, recs))


def sum_move_stats(specs: Sequence[str], recs: Sequence[dict[str, Any]]) -> dict[str, dict[str, int]]:
    """Each agent's search totals over the games (the records' ``move_stats``, per seat): moves searched,
    depths completed and nodes; agents that report none are left out."""
    out: dict[str, dict[str, int]] = {}
    for r in recs:
        for k, st in zip(r["agents"], r.get("move_stats") or []):
            if st:
                tot = out.setdefault(specs[k], {})
                for key, v in st.items():
                    tot[key] = tot.get(key, 0) + int(v)
    return out
