"""Arena reports and training reports: 2048 tile rates, agent labels, learning curves, the lines the
trainer prints and where its evaluations fall."""
import json
import os

import pytest

from eval.evaluation import evaluate_agent
from eval.report import labels, markdown, text_tables, write_report
from eval.tournament import RESULTS, Tournament, TournamentConfig, read_results, summarise


def _table(lines, first_head):
    """The rows of the text table whose header starts with ``first_head``, as dicts by column."""
    start = next(i for i, x in enumerate(lines) if x.split() and x.split()[0] == first_head)
    head = lines[start]
    # columns start where the dashed rule under the header starts a run of dashes
    rule = lines[start + 1]
    cuts = [i for i, c in enumerate(rule) if c == "-" and (i == 0 or rule[i - 1] == " ")] + [None]
    cols = [head[a:b].strip() for a, b in zip(cuts, cuts[1:])]
    rows = []
    for line in lines[start + 2:]:
        if not line.strip():
            break
        rows.append({c: line[a:b].strip() for c, a, b in zip(cols, cuts, cuts[1:])})
    return rows


def _md_table(text, first_head):
    lines = text.splitlines()
    start = next(i for i, x in enumerate(lines) if x.startswith(f"| {first_head} |"))
    cols = [c.strip() for c in lines[start].strip("|").split("|")]
    rows = []
    for line in lines[start + 2:]:
        if not line.startswith("|"):
            break
        rows.append(dict(zip(cols, (c.strip() for c in line.strip("|").split("|")))))
    return rows


def solo_header(specs):
    return {"type": "header", "game": "2048", "num_players": 1, "agents": list(specs), "vs_index": None,
            "mode": "round-robin", "seed": 0}


def solo_records(tiles_by_agent):
    k = len(tiles_by_agent)
    recs = []
    for a, tiles in enumerate(tiles_by_agent):
        for j, t in enumerate(tiles):
            recs.append({"type": "game", "id": j * k + a, "pair": 0, "index": j, "agents": [a],
                         "returns": [float(10 * t + j)], "winner": None, "reason": "no legal move",
                         "forfeit": None, "summary": {"score": float(10 * t + j), "max_tile": float(t)},
                         "seconds": 0.1, "think": 0.1})
    return recs


# --- 2048 tile rates ------------------------------------------------------------------------------

def test_tile_rates_count_every_game_that_reached_the_tile():
    strong = [4096, 4096] + [8192] * 7 + [16384]          # the shipped net's ten games at 1-ply
    middle = [256, 512, 1024, 1024]
    weak = [64, 128, 128, 256]
    s = summarise(solo_header(["strong", "middle", "weak"]), solo_records([strong, middle, weak]), bootstrap=0)
    r = [st.tile_rates for st in s.solo]
    assert r[0][1024] == r[0][2048] == r[0][4096] == 1.0        # it never ended on 1024, but passed it
    assert r[0][8192] == pytest.approx(0.8) and r[0][16384] == pytest.approx(0.1)
    assert r[1][256] == 1.0 and r[1][512] == 0.75 and r[1][1024] == 0.5 and r[1][2048] == 0.0
    assert r[2][64] == 1.0 and r[2][128] == 0.75 and r[2][256] == 0.25 and r[2][512] == 0.0
    assert set(r[0]) == set(r[1]) == set(r[2])                   # the same thresholds for everyone
    rows = {x["agent"]: x for x in _table(text_tables(s), "agent")}
    assert rows["strong"]["≥1024"] == rows["strong"]["≥2048"] == rows["strong"]["≥4096"] == "100.0%"
    assert rows["strong"]["≥8192"] == "80.0%" and rows["strong"]["≥16384"] == "10.0%"
    assert rows["middle"]["≥1024"] == "50.0%" and rows["middle"]["≥2048"] == "0.0%"
    assert rows["weak"]["≥1024"] == "0.0%"


def test_a_single_agent_gets_no_cross_table_and_two_do():
    one = summarise(solo_header(["strong"]), solo_records([[11, 12, 13]]), bootstrap=0)
    text = "\n".join(text_tables(one))
    assert "Cross-table" not in text and "Scores (same spawn seeds" in text
    two = summarise(solo_header(["strong", "weak"]), solo_records([[11, 12, 13], [9, 10, 11]]), bootstrap=0)
    assert "Cross-table" in "\n".join(text_tables(two))


def test_tile_rates_of_a_real_2048_arena_match_the_final_boards(tmp_path):
    from engine.registry import load_game
    game = load_game("2048")
    s = Tournament("2048", TournamentConfig(["heuristic", "random"], games=3, seed=0, out=str(tmp_path),
                                            bootstrap=0)).run()
    write_report(s, str(tmp_path))
    _, recs = read_results(str(tmp_path / RESULTS))
    tiles = {spec: [] for spec in s.agents}
    for r in recs:       # the largest tile of each recorded final board, read afresh
        tiles[r["seats"][0]].append(game.max_tile(game.from_text(r["final"])))
    rows = {x["agent"]: x for x in _md_table(open(tmp_path / "report.md").read(), "agent")}
    thresholds = [int(c[1:]) for c in rows["heuristic"] if c.startswith("≥")]
    assert thresholds and min(thresholds) <= min(tiles["heuristic"])   # a tile below all its games is shown
    for spec, ts in tiles.items():
        for t in thresholds:
            assert rows[spec][f"≥{t}"] == f"{100 * sum(x >= t for x in ts) / len(ts):.1f}%", (spec, t, ts)


def test_a_match_reports_the_depth_each_agent_reached_per_move(tmp_path):
    """A searching agent's ``move_stats`` go into each game's record, and the report's search table is
    their sums over the games: a fixed-depth agent's depth is its depth (less only where a search ends
    early on a forced result), a node-limited one's what it reached; an agent without a search has none."""
    specs = ["alphabeta:depth=3,egdb=off", "alphabeta:nodes=3000,egdb=off", "random"]
    s = Tournament("checkers", TournamentConfig(specs, games=2, seed=3, out=str(tmp_path), bootstrap=0)).run()
    write_report(s, str(tmp_path))
    _, recs = read_results(str(tmp_path / RESULTS))
    tot = {}
    for r in recs:
        for k, st in zip(r["agents"], r["move_stats"]):
            if specs[k] == "random":
                assert st is None
                continue
            assert 0 < st["searched"] and st["depth"] <= (3 if k == 0 else 99) * st["searched"]
            t = tot.setdefault(specs[k], [0, 0, 0])
            t[0], t[1], t[2] = t[0] + st["searched"], t[1] + st["depth"], t[2] + st["nodes"]
    assert s.move_stats == {a: dict(zip(("searched", "depth", "nodes"), v)) for a, v in tot.items()}
    label = dict(zip(specs, labels(specs)))
    rows = {x["agent"]: x for x in _md_table(open(tmp_path / "report.md").read(), "agent | moves searched")}
    for a, (n, d, nodes) in tot.items():
        assert rows[label[a]]["depth"] == f"{d / n:.1f}" and rows[label[a]]["moves searched"] == f"{n:,}"
    assert 2.5 < tot[specs[0]][1] / tot[specs[0]][0] <= 3.0 and label["random"] not in rows


# --- agent labels ---------------------------------------------------------------------------------

LONG1 = "td:model=models/backgammon/model.pt,ply=1"
LONG2 = "td:model=models/backgammon/model.pt,ply=2"


def duel_records(specs, games=4):
    """Round-robin records of three agents: the lower index wins every game."""
    import itertools
    recs = []
    pairs = list(itertools.combinations(range(len(specs)), 2))
    for p, (a, b) in enumerate(pairs):
        for i in range(games):
            seats = [a, b] if i % 2 == 0 else [b, a]
            winner = seats.index(a)
            returns = [1.0, -1.0] if winner == 0 else [-1.0, 1.0]
            recs.append({"type": "game", "id": (i // 2 * len(pairs) + p) * 2 + i % 2, "pair": p, "index": i,
                         "agents": seats, "seats": [specs[x] for x in seats], "returns": returns,
                         "winner": winner, "reason": "single", "forfeit": None, "summary": {},
                         "seconds": 0.1, "think": 0.1})
    return recs


def test_long_specs_get_distinct_labels_and_the_report_names_them_in_full():
    specs = [LONG1, LONG2, "pubeval"]
    header = {"type": "header", "game": "backgammon", "num_players": 2, "agents": specs, "vs_index": None,
              "mode": "round-robin", "seed": 0}
    s = summarise(header, duel_records(specs), bootstrap=20)
    lab = labels(specs)
    assert len(set(lab)) == 3 and lab[2] == "pubeval" and all(len(x) <= 28 for x in lab)
    for lines in (text_tables(s), markdown(s).splitlines()):
        text = "\n".join(lines)
        assert "…" not in text
        assert LONG1 in text and LONG2 in text          # the legend gives the full specs
    rows = _table(text_tables(s), "agent")             # the Matches table, then the ratings
    assert [(r["agent"], r["opponent"]) for r in rows] == [(lab[0], lab[1]), (lab[0], lab[2]), (lab[1], lab[2])]
    legend = dict(line.split(None, 1) for line in text_tables(s)[2:4])
    assert legend == {lab[0]: LONG1, lab[1]: LONG2}
    md = {r["label"]: r["agent"] for r in _md_table(markdown(s), "label")}
    assert md == {lab[0]: f"`{LONG1}`", lab[1]: f"`{LONG2}`"}


def test_labels():
    assert labels(["random", "heuristic"]) == ["random", "heuristic"]
    assert labels([LONG1, "random", LONG2]) == ["A", "random", "B"]
    assert labels(["random", "random "]) == ["A", "B"]            # specs that print alike
    assert labels([LONG1, "A"]) == ["A", "B"]                      # a spec that is a letter


# --- learning curves and the lines the trainer prints ----------------------------------------------

def _captured_figure(monkeypatch, draw):
    """The matplotlib figure ``draw()`` saves (the PNG is written as usual)."""
    import matplotlib.figure
    figs = []
    real = matplotlib.figure.Figure.savefig
    monkeypatch.setattr(matplotlib.figure.Figure, "savefig", lambda self, *a, **k: (figs.append(self),
                                                                                    real(self, *a, **k))[1])
    draw()
    assert len(figs) == 1
    return figs[0]


def _panels(fig):
    return {ax.get_title(): ax for ax in fig.axes if ax.get_title()}


def _visible_points(ax):
    """Points drawn with a marker, or as a line of two or more points, in ``ax``."""
    n = 0
    for line in ax.get_lines():
        pts = len(line.get_xdata())
        if str(line.get_marker()) not in ("None", "", " ") or pts > 1:
            n += pts
    return n


def _csv(path, head, rows):
    with open(path, "w") as f:
        f.write(",".join(head) + "\n" + "".join(",".join(str(x) for x in r) + "\n" for r in rows))


def test_learning_curve_of_a_run_with_restarts_shows_the_fresh_games_score(tmp_path, monkeypatch):
    """With restarts the mean return counts restarted games' prefixes; the fresh games' score is the
    strength, and a chunk without a fresh game has none to show."""
    from training.trainer import plot_learning_curve
    _csv(tmp_path / "metrics.csv", ["games", "seconds", "games_per_s", "mean_return", "mean_length", "td_error",
                                    "fresh_games", "fresh_score_mean"],
         [[50, 1.0, 50.0, 9000.0, 140.0, 20.5, 2, 1500.0], [100, 2.0, 50.0, 9500.0, 150.0, 20.0, 0, ""],
          [150, 3.0, 50.0, 9900.0, 150.0, 19.0, 1, 1700.0]])
    png = tmp_path / "learning_curve.png"
    fig = _captured_figure(monkeypatch, lambda: plot_learning_curve(
        str(tmp_path / "metrics.csv"), str(tmp_path / "none.csv"), str(png), one_player=True))
    panels = _panels(fig)
    fresh = next(ax for t, ax in panels.items() if "fresh" in t)
    assert list(fresh.lines[0].get_ydata()) == [1500.0, 1700.0]
    assert not any(t == "self-play score per chunk" for t in panels)


def test_learning_curve_of_a_one_chunk_2048_run_shows_the_score(tmp_path, monkeypatch):
    from training.trainer import plot_learning_curve
    _csv(tmp_path / "metrics.csv", ["games", "seconds", "games_per_s", "mean_return", "mean_length", "td_error",
                                    "max_tile"], [[50, 1.0, 50.0, 1234.5, 140.0, 20.5, 256]])
    _csv(tmp_path / "eval.csv", ["games", "opponent", "points", "ci"], [[50, "none", 2802.8, 541.3]])
    png = tmp_path / "learning_curve.png"
    fig = _captured_figure(monkeypatch, lambda: plot_learning_curve(
        str(tmp_path / "metrics.csv"), str(tmp_path / "eval.csv"), str(png), one_player=True, eval_games=20))
    panels = _panels(fig)
    ev = next(ax for t, ax in panels.items() if t.startswith("evaluation"))
    assert "none" not in ev.get_title() and "score" in ev.get_ylabel() and "points" not in ev.get_ylabel()
    assert ev.containers and ev.containers[0].has_yerr            # the mean score with its interval
    for title, ax in panels.items():                                # every panel shows its one chunk
        assert _visible_points(ax) >= 1, title
        legend = ax.get_legend()
        assert legend is None or not any("1 chunks" in t.get_text() for t in legend.get_texts())
    assert any("score" in t for t in panels if not t.startswith("evaluation"))   # self-play score
    assert png.stat().st_size > 1000


def test_learning_curve_of_a_two_player_run_shows_evaluation_td_error_and_length(tmp_path, monkeypatch):
    t = _trainer(tmp_path, 40, eval_every=20, eval_games=4, eval_opponent="random")
    fig = _captured_figure(monkeypatch, t.run)
    panels = _panels(fig)
    ev = next(ax for title, ax in panels.items() if title.startswith("evaluation"))
    assert "random" in ev.get_title() and "points per game" in ev.get_ylabel()
    assert ev.containers and ev.containers[0].has_yerr and len(ev.containers[0].lines[0].get_xdata()) == 2
    assert any("TD error" in x for x in panels) and any("length" in x for x in panels)
    assert not any("return" in ax.get_ylabel() for ax in fig.axes)   # self-play return says little here
    assert all(_visible_points(ax) >= 1 for ax in panels.values())


def _trainer(out, games, seed=1, **kw):
    from toygames import TicTacToe
    from training.selfplay import TorchTDLearner
    from training.trainer import SelfPlayTrainer, TrainConfig
    g = TicTacToe()
    learner = TorchTDLearner(g, g.encoder(), hidden=(16,), alpha=0.2, lam=0.7, epsilon=0.1, init_seed=seed)
    cfg = dict(games=games, chunk=10, checkpoint_every=20, out=str(out), seed=seed, tensorboard=False,
               progress=False)
    cfg.update(kw)
    return SelfPlayTrainer(g, learner, TrainConfig(**cfg), evaluation=evaluate_agent)


def test_the_trainer_prints_evaluations_as_sentences(tmp_path, capsys):
    import re
    _trainer(tmp_path, 20, eval_every=10, eval_games=4, eval_opponent="random", progress=True).run()
    out = capsys.readouterr().out
    lines = [x for x in out.splitlines() if x.startswith("eval")]
    pattern = (r"evaluation at {} games against random: [+-]\d\.\d{{3}} ± \d\.\d{{3}} points per game "
               r"\(95% CI\), score \d+\.\d%, 4 games")
    assert len(lines) == 2 and all(re.fullmatch(pattern.format(g), x) for g, x in zip((10, 20), lines)), lines
    assert "{" not in out


def test_eval_and_chunk_lines_of_a_one_player_game():
    from training.trainer import chunk_line, eval_line
    assert eval_line({"games": 3000, "opponent": "none", "points": 6836.0, "ci": 1035.88}, 200) == \
        "evaluation at 3,000 games: mean score 6,836 ± 1,036 (95% CI), 200 games"
    row = {"games": 300, "seconds": 2.0, "games_per_s": 344.4, "mean_return": 5216.2, "mean_length": 376.0,
           "td_error": 53.41, "max_tile": 1024.0, "rate_2048": 0.25}
    assert chunk_line(row, one_player=True) == ("344.4 games/s, mean score 5,216, 376.0 moves a game, "
                                                "mean |TD error| 53.41, max tile 1,024, rate 2048 25.0%")


def test_tdplay_train_ends_with_a_sentence(tmp_path, capsys, monkeypatch):
    import re
    from scripts.cli import main
    from training.trainer import SelfPlayTrainer
    row = {"games": 2, "seconds": 1.5, "games_per_s": 1.33, "mean_return": 1.5, "mean_length": 44.5,
           "td_error": 0.012476, "alpha": 0.099999, "backgammon_rate": 0.0, "gammon_rate": 0.5}

    def run(self, resume=False):        # the chunk's metrics row, as the trainer returns it
        self.games_played = 2
        return dict(row)

    monkeypatch.setattr(SelfPlayTrainer, "run", run)
    assert main(["train", "backgammon", "--games", "2", "--chunk", "2", "--eval-every", "0", "--out",
                 str(tmp_path / "bg"), "--no-tensorboard", "--no-progress"]) == 0
    last = capsys.readouterr().out.strip().splitlines()[-1]
    assert re.fullmatch(r"trained 2 games; model: \S+model\.pt; last chunk: 1\.3 games/s, mean return of the "
                        r"first player \+1\.500, 44\.5 moves a game, mean \|TD error\| 0\.01248, alpha 0\.1, "
                        r"backgammon rate 0\.0%, gammon rate 50\.0%", last), last


# --- where evaluations and checkpoints fall ---------------------------------------------------------

def test_evaluations_and_checkpoints_fall_on_their_exact_multiples_also_when_resumed(tmp_path):
    import torch
    ev = dict(eval_every=25, eval_games=4, eval_opponent="random", checkpoint_every=15)
    straight = _trainer(tmp_path / "a", 60, **ev)
    saved = []
    real = straight.save
    straight.save = lambda: (saved.append(straight.games_played), real())
    straight.run()
    assert saved == [15, 30, 45, 60]
    metrics = [int(r.split(",")[0]) for r in open(straight.metrics_path).read().splitlines()[1:]]
    assert metrics == [10, 15, 20, 25, 30, 40, 45, 50, 60]          # chunks cut at 15, 25, 45 and 50
    evals = open(straight.eval_path).read()
    assert [r.split(",")[0] for r in evals.splitlines()[1:]] == ["25", "50"]
    _trainer(tmp_path / "b", 30, **ev).run()
    resumed = _trainer(tmp_path / "b", 60, **ev)
    resumed.run(resume=True)
    assert open(resumed.eval_path).read() == evals                    # the same games, the same results
    for a, b in zip(straight.learner.net.parameters(), resumed.learner.net.parameters()):
        torch.testing.assert_close(a, b, rtol=0, atol=0)
    # other cutting periods would give other chunks: such a resume is refused
    other = _trainer(tmp_path / "b", 90, **dict(ev, eval_every=20))
    with pytest.raises(Exception, match="eval_every"):
        other.run(resume=True)
