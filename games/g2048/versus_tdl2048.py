"""tdplay and TDL2048 side by side on the same work, whole processes.

- ``bench 2048 --scores MODEL --vs-tdl2048 BINARY``: both programs play the same number of games at the
  same depth with the same weights (converted to TDL2048's ``.w`` format by ``games.g2048.tdl2048``).
- ``bench 2048 --vs-tdl2048 BINARY --training``: both train the same net (4x6patt, TD(0), alpha 0.1)
  from scratch for the same number of games: ``tdplay train 2048`` against TDL2048's ``-t``.

Each figure is the CPU time of the whole process, start-up, loading and saving included, because that
is what a user pays; the two programs' games differ (their random generators do), so the moves each
played are counted and the ratio is given per move too.
"""
from __future__ import annotations

import os

from engine.game import TdplayError
from games.g2048.model import load_model
from games.g2048.tdl2048 import is_tdl2048_file, save_net


def _run_measured(argv: list[str]) -> tuple[float, str]:
    """(CPU seconds of the whole child process, its output): start-up and loading included."""
    import subprocess
    proc = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    out = proc.stdout.read() if proc.stdout else ""
    _, status, usage = os.wait4(proc.pid, 0)
    proc.returncode = os.waitstatus_to_exitcode(status)
    if proc.returncode != 0:
        tail = out.strip().splitlines()[-1:] or ["no output"]
        raise TdplayError(f"{argv[0]} exited with status {proc.returncode}: {tail[0]}")
    return usage.ru_utime + usage.ru_stime, out


def _check_executable(binary: str) -> None:
    import shutil
    if shutil.which(binary) is None and not os.access(binary, os.X_OK):
        raise TdplayError(f"{binary!r} is not an executable (build TDL2048 and give its binary)")


def _tdl2048_average(out: str) -> float:
    import re
    found = re.findall(r"^total:\s+avg=(\d+)", out, flags=re.M)
    if not found:
        raise TdplayError("TDL2048 printed no 'total: avg=' line; is it TDL2048's binary?")
    return float(found[-1])


def _tdl2048_moves(out: str) -> int:
    """The moves TDL2048 played: its last tile table's rows, games times average moves a game."""
    import re
    tables = out.split("tile     count")
    if len(tables) < 2:
        raise TdplayError("TDL2048 printed no tile table; is it TDL2048's binary?")
    rows = re.findall(r"^\s*\d+\s+(\d+)\s+\d+\s+(\d+)\s", tables[-1], flags=re.M)
    return sum(int(count) * int(moves) for count, moves in rows)


def _tdplay_moves(out: str) -> int:
    import re
    found = re.findall(r"([\d,]+) moves, ", out)
    if not found:
        raise TdplayError("tdplay printed no move count")
    return int(found[-1].replace(",", ""))


def _tdplay_average(out: str) -> float:
    import re
    found = re.findall(r"average score ([\d,]+)", out)
    if not found:
        raise TdplayError("tdplay printed no average score")
    return float(found[-1].replace(",", ""))


def side_by_side(model: str, binary: str, games: int, ply: int, seed: int, rounds: int,
                 tdplay_argv: list[str], out=None) -> list[dict[str, float]]:
    """Play ``games`` games at ``ply`` with the same weights in tdplay (``tdplay bench 2048 --scores``)
    and in TDL2048 (``-e GAMESx1 -d PLYp``), alternating the two ``rounds`` times; each figure is the
    CPU time of the whole process. Returns one row per round; prints each as it comes."""
    import shutil
    import sys
    import tempfile
    f = out or sys.stdout
    _check_executable(binary)
    net, _ = load_model(model)
    folder = tempfile.mkdtemp(prefix="tdplay-tdl2048-")
    weights = model if is_tdl2048_file(model) else os.path.join(folder, "weights.w")
    try:
        if weights != model:
            save_net(net, weights)
        # compile or load the kernels once, outside the timing (a user's later runs find them cached)
        _run_measured(tdplay_argv + ["bench", "2048", "--scores", model, "--games", "1", "--ply", str(ply)])
        rows = []
        for r in range(rounds):
            s = seed + r
            ours_cpu, ours_out = _run_measured(tdplay_argv + ["bench", "2048", "--scores", model, "--games",
                                                              str(games), "--ply", str(ply), "--seed", str(s)])
            theirs_cpu, theirs_out = _run_measured([binary, "-n", *net.pattern_string.split(), "-i", weights,
                                                    "-e", f"{games}x1", "-d", f"{ply}p", "-s", str(s)])
            row = {"round": r + 1, "seed": s, "tdplay_cpu_s": ours_cpu, "tdl2048_cpu_s": theirs_cpu,
                   "tdplay_average": _tdplay_average(ours_out), "tdl2048_average": _tdl2048_average(theirs_out),
                   "tdplay_moves": _tdplay_moves(ours_out), "tdl2048_moves": _tdl2048_moves(theirs_out)}
            row["per_move"] = _per_move(row)
            rows.append(row)
            print(_round_line(row, f", average {row['tdplay_average']:,.0f}", f", average {row['tdl2048_average']:,.0f}"),
                  file=f, flush=True)
        _summary(rows, f"{games} games at {ply}-ply, {rounds} rounds", "the same weights", f)
        return rows
    finally:
        shutil.rmtree(folder, ignore_errors=True)


def _round_line(row: dict[str, float], extra_ours: str = "", extra_theirs: str = "") -> str:
    ours, theirs = row["tdplay_cpu_s"], row["tdl2048_cpu_s"]
    return (f"round {row['round']} (seed {row['seed']}): tdplay {ours:.2f} CPU s, {row['tdplay_moves']:,} moves"
            f"{extra_ours}; TDL2048 {theirs:.2f} CPU s, {row['tdl2048_moves']:,} moves{extra_theirs}; tdplay takes "
            f"x{ours / max(theirs, 1e-9):.2f} the CPU, x{row['per_move']:.2f} per move")


def _per_move(row: dict[str, float]) -> float:
    return (row["tdplay_cpu_s"] / max(row["tdplay_moves"], 1)) / max(row["tdl2048_cpu_s"] / max(row["tdl2048_moves"], 1), 1e-12)


def _summary(rows: list[dict[str, float]], what: str, same: str, f) -> None:
    """The median ratio (and per move), then the summed ratio and each program's fastest run: a machine
    whose speed swings between runs moves the median, and the sums and fastest runs say what it hides."""
    import statistics
    ratios = sorted(r["tdplay_cpu_s"] / max(r["tdl2048_cpu_s"], 1e-9) for r in rows)
    per_move = sorted(r["per_move"] for r in rows)
    print(f"{what}: tdplay takes x{statistics.median(ratios):.2f} "
          f"TDL2048's CPU time (median; range x{ratios[0]:.2f}-x{ratios[-1]:.2f}), x{statistics.median(per_move):.2f} "
          f"per move played (x{per_move[0]:.2f}-x{per_move[-1]:.2f}: the two programs' games differ after a "
          f"while, and with them their lengths); whole processes, {same}", file=f)
    ours_all = [r["tdplay_cpu_s"] for r in rows]
    theirs_all = [r["tdl2048_cpu_s"] for r in rows]
    print(f"summed: tdplay {sum(ours_all):.2f} CPU s, TDL2048 {sum(theirs_all):.2f} (x{sum(ours_all) / max(sum(theirs_all), 1e-9):.2f}); "
          f"fastest run: tdplay {min(ours_all):.2f} s, TDL2048 {min(theirs_all):.2f} s "
          f"(x{min(ours_all) / max(min(theirs_all), 1e-9):.2f})", file=f)


def _tdl2048_training_moves(out: str) -> int:
    """The moves of a TDL2048 training run: each block's line ``NNN/NNN  MSms  OPSops`` (moves a second)."""
    import re
    blocks = re.findall(r"^\d+/\d+\s+(\d+)ms\s+([\d.]+)ops", out, flags=re.M)
    if not blocks:
        raise TdplayError("TDL2048 printed no training block lines ('NNN/NNN ..ms ..ops'); is it TDL2048's binary?")
    return int(round(sum(int(ms) * float(ops) / 1000.0 for ms, ops in blocks)))


def _tdplay_training_moves(folder: str) -> tuple[int, float, int]:
    """(moves played, the last chunk's mean score, that chunk's games) of a ``tdplay train 2048`` run, from
    its metrics.csv."""
    import csv
    path = os.path.join(folder, "metrics.csv")
    if not os.path.isfile(path):
        raise TdplayError(f"tdplay wrote no {path}")
    moves, done, last, chunk = 0.0, 0, float("nan"), 0
    with open(path, newline="") as fh:
        for row in csv.DictReader(fh):
            games = int(row["games"])
            chunk = games - done
            moves += chunk * float(row["mean_length"])
            done, last = games, float(row["mean_return"])
    return int(round(moves)), last, chunk


def training_side_by_side(binary: str, games: int, seed: int, rounds: int, tdplay_argv: list[str],
                          out=None) -> list[dict[str, float]]:
    """Train 4x6patt by TD(0) with alpha 0.1 from scratch for ``games`` games in tdplay (``train 2048
    --eval-every 0 --no-plot``: no evaluation games, no plot, which TDL2048 does not do either) and in
    TDL2048 (``-n 4x6patt -a 0.1 -t GAMES/1000``), alternating ``rounds`` times; each writes its net,
    as a user's run does. Returns one row per round; prints each as it comes."""
    import shutil
    import sys
    import tempfile
    f = out or sys.stdout
    if games % 1000:
        raise TdplayError(f"--games {games}: TDL2048 trains in thousands of games; give a multiple of 1000")
    _check_executable(binary)
    folder = tempfile.mkdtemp(prefix="tdplay-tdl2048-train-")
    train = tdplay_argv + ["train", "2048", "--set", "patterns=4x6patt", "--set", "alpha=0.1", "--eval-every", "0",
                           "--no-plot"]
    try:
        # compile or load the kernels once, outside the timing (a user's later runs find them cached)
        _run_measured(train + ["--games", "1000", "--seed", str(seed), "--out", os.path.join(folder, "first")])
        rows = []
        for r in range(rounds):
            s = seed + r
            ours_dir = os.path.join(folder, f"tdplay-{r}")
            ours_cpu, _ = _run_measured(train + ["--games", str(games), "--seed", str(s), "--out", ours_dir])
            theirs_net = os.path.join(folder, f"tdl2048-{r}.w")
            theirs_cpu, theirs_out = _run_measured([binary, "-n", "4x6patt", "-a", "0.1", "-t", str(games // 1000),
                                                    "-s", str(s), "-o", theirs_net])
            ours_moves, ours_score, last_chunk = _tdplay_training_moves(ours_dir)
            row = {"round": r + 1, "seed": s, "tdplay_cpu_s": ours_cpu, "tdl2048_cpu_s": theirs_cpu,
                   "tdplay_moves": ours_moves, "tdl2048_moves": _tdl2048_training_moves(theirs_out),
                   "tdplay_last_score": ours_score}
            row["per_move"] = _per_move(row)
            rows.append(row)
            print(_round_line(row, f", last {last_chunk:,} games' mean score {ours_score:,.0f}"), file=f, flush=True)
            shutil.rmtree(ours_dir, ignore_errors=True)           # two nets of 268 MB a round: not kept
            if os.path.exists(theirs_net):
                os.remove(theirs_net)
        _summary(rows, f"TD(0) training of 4x6patt, {games:,} games from scratch, {rounds} rounds",
                 "each writing its net", f)
        return rows
    finally:
        shutil.rmtree(folder, ignore_errors=True)
