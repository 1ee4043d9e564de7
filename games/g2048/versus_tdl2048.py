"""The same n-tuple net in tdplay and in TDL2048, side by side: ``bench 2048 --scores MODEL --vs-tdl2048 BINARY``.

Both programs play the same number of games at the same depth with the same weights (converted to
TDL2048's ``.w`` format by ``games.g2048.tdl2048``); each figure is the CPU time of the whole
process, start-up and model loading included, because that is what a user pays.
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
    if shutil.which(binary) is None and not os.access(binary, os.X_OK):
        raise TdplayError(f"{binary!r} is not an executable (build TDL2048 and give its binary)")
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
            row["per_move"] = (ours_cpu / max(row["tdplay_moves"], 1)) / max(theirs_cpu / max(row["tdl2048_moves"], 1), 1e-12)
            rows.append(row)
            print(f"round {r + 1} (seed {s}): tdplay {ours_cpu:.2f} CPU s, {row['tdplay_moves']:,} moves, average "
                  f"{row['tdplay_average']:,.0f}; TDL2048 {theirs_cpu:.2f} CPU s, {row['tdl2048_moves']:,} moves, average "
                  f"{row['tdl2048_average']:,.0f}; tdplay takes x{ours_cpu / max(theirs_cpu, 1e-9):.2f} the CPU, "
                  f"x{row['per_move']:.2f} per move", file=f, flush=True)
        import statistics
        ratios = sorted(r["tdplay_cpu_s"] / max(r["tdl2048_cpu_s"], 1e-9) for r in rows)
        per_move = sorted(r["per_move"] for r in rows)
        print(f"{games} games at {ply}-ply, {rounds} rounds: tdplay takes x{statistics.median(ratios):.2f} "
              f"TDL2048's CPU time (median; range x{ratios[0]:.2f}-x{ratios[-1]:.2f}), x{statistics.median(per_move):.2f} "
              f"per move played (x{per_move[0]:.2f}-x{per_move[-1]:.2f}: the two programs' games differ after a "
              f"while, and with them their lengths); whole processes, the same weights", file=f)
        ours_all = [r["tdplay_cpu_s"] for r in rows]
        theirs_all = [r["tdl2048_cpu_s"] for r in rows]
        # a machine whose speed swings between runs moves the median; the sums and each side's fastest
        # run say what the swings hide
        print(f"summed: tdplay {sum(ours_all):.2f} CPU s, TDL2048 {sum(theirs_all):.2f} (x{sum(ours_all) / max(sum(theirs_all), 1e-9):.2f}); "
              f"fastest run: tdplay {min(ours_all):.2f} s, TDL2048 {min(theirs_all):.2f} s "
              f"(x{min(ours_all) / max(min(theirs_all), 1e-9):.2f})", file=f)
        return rows
    finally:
        shutil.rmtree(folder, ignore_errors=True)
