"""Tournament reports: terminal tables, a Markdown report and PNG charts."""
from __future__ import annotations

import math
import os
from typing import Any, Sequence


def _pct(x: float) -> str:
    return "—" if x != x else f"{100 * x:.1f}%"


def _pm(x: float, h: float, fmt: str = "{:+.3f}") -> str:
    if x != x:
        return "—"
    if h != h or math.isinf(h):
        return fmt.format(x)
    return f"{fmt.format(x)} ± {fmt.format(h).lstrip('+')}"


LABEL_WIDTH = 28


def _letters(i: int) -> str:
    """A, B, ..., Z, AA, AB, ..."""
    out = ""
    i += 1
    while i:
        i, r = divmod(i - 1, 26)
        out = chr(ord("A") + r) + out
    return out


def labels(specs: Sequence[str], width: int = LABEL_WIDTH) -> list[str]:
    """Table labels of the agents, one per spec and all different: a spec that fits in ``width``
    characters and reads differently from the others labels itself; the others are A, B, C, ... in
    order (``legend`` says which spec each letter stands for)."""
    plain = [x.strip() for x in specs]
    long = [not 0 < len(x) <= width or plain.count(x) > 1 for x in plain]
    letters = iter(_letters(i) for i in range(len(specs)))
    out = [next(letters) if lg else x for x, lg in zip(specs, long)]
    if len(set(out)) < len(out):        # a spec that is itself a letter: letter them all
        out = [_letters(i) for i in range(len(specs))]
    return out


def legend(s: Any, markdown: bool = False) -> list[str]:
    """The full spec behind each lettered label (none when every spec labels itself)."""
    key = [(n, a) for n, a in zip(labels(s.agents), s.agents) if n != a]
    if not key:
        return []
    if markdown:
        return _table(["label", "agent"], [[n, f"`{a}`"] for n, a in key], True) + [""]
    return [f"{n}  {a}" for n, a in key] + [""]


def cross_rows(s: Any) -> tuple[list[str], list[list[str]]]:
    """Cross-table: the row agent's result against the column agent."""
    label = dict(zip(s.agents, labels(s.agents)))
    k = len(s.agents)
    cells = [["" for _ in range(k)] for _ in range(k)]
    idx = {a: i for i, a in enumerate(s.agents)}
    for p in s.pairs:
        i, j = idx[p.a], idx[p.b]
        if s.num_players == 1:
            cells[i][j] = f"{_pm(p.diff, p.diff_ci, '{:+,.0f}')} (n={p.games})"
            cells[j][i] = f"{_pm(-p.diff, p.diff_ci, '{:+,.0f}')} (n={p.games})"
        else:
            ci = "" if p.score_ci != p.score_ci or math.isinf(p.score_ci) else f" ± {100 * p.score_ci:.1f}"
            cells[i][j] = f"{_pct(p.score)}{ci} (n={p.games})"
            cij = "" if not ci else ci
            cells[j][i] = f"{_pct(1 - p.score) if p.games else '—'}{cij} (n={p.games})"
    for i in range(k):
        cells[i][i] = "·"
    return [label[a] for a in s.agents], cells


def _table(head: Sequence[str], rows: Sequence[Sequence[str]], markdown: bool) -> list[str]:
    if markdown:
        out = ["| " + " | ".join(head) + " |", "|" + "|".join("---" for _ in head) + "|"]
        out += ["| " + " | ".join(r) + " |" for r in rows]
        return out
    widths = [max(len(str(x)) for x in col) for col in zip(head, *rows)]
    fmt = "  ".join(f"{{:<{w}}}" for w in widths)
    return [fmt.format(*head), fmt.format(*("-" * w for w in widths))] + [fmt.format(*r) for r in rows]


def sections(s: Any, markdown: bool = False) -> list[str]:
    out: list[str] = []
    h = "### " if markdown else "== "
    label = dict(zip(s.agents, labels(s.agents)))
    if legend(s):
        out += [f"{h}Labels", ""] + legend(s, markdown)
    names, cells = cross_rows(s)
    if len(names) > 1:        # one agent alone (a one-player game's single entry) has no one to meet
        what = ("paired score difference (row − column) on the same seeds, 95% CI"
                if s.num_players == 1 else "score of the row agent (draws ½), 95% CI over game pairs, games")
        out += [f"{h}Cross-table: {what}", ""]
        out += _table([""] + names, [[names[i]] + cells[i] for i in range(len(names))], markdown)
        out.append("")
    if s.num_players == 1:
        out += [f"{h}Scores (same spawn seeds for every agent)", ""]
        tiles = sorted({t for st in s.solo for t in st.tile_rates if t >= 256})[-5:]
        head = ["agent", "games", "mean score", "best", "median"] + [f"≥{t}" for t in tiles]
        rows = []
        for st in s.solo:
            import numpy as np
            sc = np.asarray(st.scores) if st.scores else np.zeros(1)
            rows.append([label[st.agent], str(st.games), _pm(st.mean, st.ci, "{:,.0f}"), f"{sc.max():,.0f}",
                         f"{np.median(sc):,.0f}"] + [_pct(st.tile_rates.get(t, math.nan)) for t in tiles])
        out += _table(head, rows, markdown)
        out.append("")
    else:
        out += [f"{h}Matches", ""]
        head = ["agent", "opponent", "games", "+win =draw −loss", "score", "points/game", "results by reason"]
        rows = []
        for p in s.pairs:
            reasons = "; ".join(f"{r}: {a}/{d}/{b}" for r, (a, d, b) in sorted(p.reasons.items()))
            ci = "" if p.score_ci != p.score_ci or math.isinf(p.score_ci) else f" ± {100 * p.score_ci:.1f}"
            rows.append([label[p.a], label[p.b], str(p.games), f"+{p.wins} ={p.draws} −{p.losses}",
                         f"{_pct(p.score)}{ci}", _pm(p.points, p.points_ci), reasons])
        out += _table(head, rows, markdown)
        out += ["", "(results by reason: agent wins / draws / opponent wins)", ""]
    stats = getattr(s, "move_stats", None) or {}
    if stats:
        out += [f"{h}Search per move (moves searched; the depth each completed and its nodes, means)", ""]
        rows = [[label[a], f"{st['searched']:,}",
                 f"{st['depth'] / st['searched']:.1f}" if st.get("searched") else "—",
                 f"{st['nodes'] / st['searched']:,.0f}" if st.get("searched") else "—"]
                for a, st in ((a, stats[a]) for a in s.agents if a in stats)]
        out += _table(["agent", "moves searched", "depth", "nodes"], rows, markdown)
        out.append("")
    if s.ratings is not None:
        r = s.ratings
        kind = "head-to-head on the same seeds" if s.num_players == 1 else "all games"
        out += [f"{h}Ratings (Bradley–Terry Elo on {kind}; {label[s.agents[r.anchor]]} = 0; "
                f"95% bootstrap interval, {r.samples} resamples)", ""]
        rows = [[label[n], f"{e:+.0f}", f"[{lo:+.0f}, {hi:+.0f}]", str(g)] for n, e, lo, hi, g in r.rows()]
        out += _table(["agent", "Elo", "95% interval", "games"], rows, markdown)
        out.append("")
    if s.sprt is not None:
        t = s.sprt
        verdict = {"H1": f"H1 accepted: {s.agents[0]} is stronger by about {t.elo1:g} Elo or more",
                   "H0": f"H0 accepted: {s.agents[0]} is not {t.elo1:g} Elo stronger (difference ≤ {t.elo0:g})",
                   None: "no decision yet (game limit reached)"}[t.decision]
        out += [f"{h}SPRT", "", t.line(), verdict, ""]
    return out


def text_tables(s: Any) -> list[str]:
    return sections(s, markdown=False)


def markdown(s: Any, title: str | None = None) -> str:
    lines = [f"# {title or f'Arena: {s.game}, {s.mode}'}", "",
             f"{s.games} games; agents: " + ", ".join(f"`{a}`" for a in s.agents), ""]
    if s.mean_seconds == s.mean_seconds:
        lines += [f"mean time per game {s.mean_seconds:.3f} s, of which agents thinking {s.mean_think:.3f} s", ""]
    lines += sections(s, markdown=True)
    return "\n".join(lines) + "\n"


def plot(s: Any, path: str) -> str:
    """Ratings with their intervals (two-player) or score distributions (one-player) as a PNG."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np
    label = dict(zip(s.agents, labels(s.agents)))
    key = legend(s)[:-1]
    extra = 0.15 * len(key) + (0.1 if key else 0.0)       # room for the legend under the chart
    if s.num_players == 1:
        fig, ax = plt.subplots(figsize=(7, 0.6 * len(s.solo) + 1.8 + extra))
        data = [st.scores or [0.0] for st in s.solo]
        ax.boxplot(data, orientation="horizontal", showmeans=True)
        ax.set_yticks(range(1, len(data) + 1), [label[st.agent] for st in s.solo])
        ax.set_xlabel("score per game (same spawn seeds)")
        ax.set_title(f"{s.game}: score distributions")
    else:
        r = s.ratings
        rows = r.rows()[::-1]
        fig, ax = plt.subplots(figsize=(7, 0.5 * len(rows) + 1.6 + extra))
        y = np.arange(len(rows))
        e = np.array([x[1] for x in rows])
        lo = np.array([x[2] for x in rows])
        hi = np.array([x[3] for x in rows])
        ax.errorbar(e, y, xerr=[np.maximum(e - lo, 0), np.maximum(hi - e, 0)], fmt="o", capsize=4)
        ax.set_yticks(y, [label[x[0]] for x in rows])
        ax.axvline(0, color="grey", lw=0.5)
        ax.set_xlabel(f"Elo ({label[s.agents[r.anchor]]} = 0), 95% bootstrap interval")
        ax.set_title(f"{s.game}: ratings")
    if key:
        h = fig.get_size_inches()[1]
        fig.text(0.01, 0.01, "\n".join(key), fontsize=8, family="monospace", va="bottom")
        fig.tight_layout(rect=(0, extra / h, 1, 1))
    else:
        fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def write_report(s: Any, out: str) -> list[str]:
    """report.md and the chart in ``out``; returns the paths written."""
    os.makedirs(out, exist_ok=True)
    md = os.path.join(out, "report.md")
    png = os.path.join(out, "scores.png" if s.num_players == 1 else "ratings.png")
    written = []
    if s.num_players == 1 or s.ratings is not None:
        plot(s, png)
        written.append(png)
    text = markdown(s)
    if written:
        text += f"\n![chart]({os.path.basename(png)})\n"
    with open(md, "w") as f:
        f.write(text)
    return [md] + written
