"""TDL2048's ``.w`` weight files, read and written, so that the same net runs in both programs.

The layout is TDL2048's documented serialisation (``weight::save`` / ``operator<<`` in its
2048.cpp), little-endian:

    u8 0 (file code), u32 number of weight tables, then per table:
        u8 4 (table code)
        8 bytes of name: u32 the name read as hex, u16 its number of digits, u16 0
                         (or 8 ASCII characters, space-padded, for a name that is not hex)
        u16 bytes per value (2, 4 or 8), u64 number of values, the values
        further blocks (u16 bytes per value, u64 count, values: TC's accumulators), ended by u16 0

A table named by hex digits ``012345`` is the n-tuple over those cells with ``16^6`` entries, indexed
as tdplay indexes it (``sum(exponent(cell_i) << 4*i)``, cells row-major from the top-left), and its
value is shared over the board's 8 symmetries by both programs: the weights carry over unchanged.
Tables that are not plain n-tuples (TDL2048's other feature kinds) are refused with one line.
"""
from __future__ import annotations

import os
import struct
from typing import BinaryIO

import numpy as np

from engine.game import TdplayError
from games.g2048.ntuple import NTupleNet

_VALUE_TYPES = {2: np.float16, 4: np.float32, 8: np.float64}


def is_tdl2048_file(path: str) -> bool:
    """True when ``path`` starts like a TDL2048 weight file (file code 0, then a table count)."""
    try:
        with open(path, "rb") as f:
            head = f.read(6)
    except OSError:
        return False
    return len(head) == 6 and head[0] == 0 and head[5] == 4


def _read_exact(f: BinaryIO, n: int, path: str) -> bytes:
    data = f.read(n)
    if len(data) != n:
        raise TdplayError(f"{path!r}: TDL2048 weight file is truncated")
    return data


def read_tables(path: str) -> list[tuple[str, np.ndarray]]:
    """Every ``(name, float32 values)`` table of a TDL2048 ``.w`` file, in file order."""
    path = os.fspath(path)
    try:
        f = open(path, "rb")
    except OSError as e:
        raise TdplayError(f"cannot read {path!r}: {e.strerror}") from None
    with f:
        code, count = struct.unpack("<BI", _read_exact(f, 5, path))
        if code != 0:
            raise TdplayError(f"{path!r} is not a TDL2048 weight file (file code {code})")
        tables = []
        for _ in range(count):
            (table_code,) = struct.unpack("<B", _read_exact(f, 1, path))
            if table_code != 4:
                raise TdplayError(f"{path!r}: TDL2048 table format {table_code} is not supported (only 4)")
            raw = _read_exact(f, 8, path)
            sign, width, marker = struct.unpack("<IHH", raw)
            blocks = []
            while True:
                (value_bytes,) = struct.unpack("<H", _read_exact(f, 2, path))
                if value_bytes == 0:
                    break
                if value_bytes not in _VALUE_TYPES:
                    raise TdplayError(f"{path!r}: {value_bytes}-byte weights are not supported")
                (n,) = struct.unpack("<Q", _read_exact(f, 8, path))
                dtype = np.dtype(_VALUE_TYPES[value_bytes]).newbyteorder("<")
                blocks.append(np.frombuffer(_read_exact(f, n * value_bytes, path), dtype=dtype))
            if not blocks:
                raise TdplayError(f"{path!r}: a weight table holds no values")
            values = blocks[0]
            if marker == 0:            # the name was written as a hex number with its digit count
                digits = width or max(1, (int(values.size).bit_length() - 1) >> 2)
                name = format(sign, f"0{digits}x")
            else:
                name = raw.decode("ascii", "replace").split(" ")[0]
            tables.append((name, values.astype(np.float32)))
        return tables


def load_net(path: str) -> NTupleNet:
    """The n-tuple network a TDL2048 ``.w`` file holds (its tables named by their cells)."""
    tables = read_tables(path)
    patterns = []
    for name, values in tables:
        try:
            cells = tuple(int(ch, 16) for ch in name)
        except ValueError:
            raise TdplayError(f"{path!r}: table {name!r} is not an n-tuple over cells 0..f") from None
        if values.size != 16 ** len(cells):
            raise TdplayError(f"{path!r}: table {name!r} has {values.size} weights, an n-tuple over "
                              f"{len(cells)} cells has {16 ** len(cells)}")
        patterns.append(cells)
    if not patterns:
        raise TdplayError(f"{path!r}: no weight tables")
    net = NTupleNet(patterns)
    offsets = net.layout()[4]
    for i, (_, values) in enumerate(tables):
        net.weights[int(offsets[i]): int(offsets[i]) + values.size] = values
    if not np.all(np.isfinite(net.weights)):
        raise TdplayError(f"{path!r}: weights contain NaN or infinity")
    return net


def save_net(net: NTupleNet, path: str) -> None:
    """Write ``net`` as a TDL2048 ``.w`` file (float32 values, no TC accumulators)."""
    path = os.fspath(path)
    offsets = net.layout()[4]
    tmp = path + ".tmp"
    with open(tmp, "wb") as f:
        f.write(struct.pack("<BI", 0, len(net.patterns)))
        for i, cells in enumerate(net.patterns):
            name = "".join(format(c, "x") for c in cells)
            size = 16 ** len(cells)
            f.write(struct.pack("<B", 4))
            f.write(struct.pack("<IHH", int(name, 16), len(name), 0))
            f.write(struct.pack("<HQ", 4, size))
            f.write(net.weights[int(offsets[i]): int(offsets[i]) + size].astype("<f4").tobytes())
            f.write(struct.pack("<H", 0))
    os.replace(tmp, path)


# --------------------------------------------------------------------------------------------
# the same net in both programs, side by side
# --------------------------------------------------------------------------------------------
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
    from games.g2048.model import load_model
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
                   "tdplay_average": _tdplay_average(ours_out), "tdl2048_average": _tdl2048_average(theirs_out)}
            rows.append(row)
            print(f"round {r + 1} (seed {s}): tdplay {ours_cpu:.2f} CPU s, average {row['tdplay_average']:,.0f}; "
                  f"TDL2048 {theirs_cpu:.2f} CPU s, average {row['tdl2048_average']:,.0f}; "
                  f"tdplay takes x{ours_cpu / max(theirs_cpu, 1e-9):.2f} the CPU", file=f, flush=True)
        import statistics
        ratios = sorted(r["tdplay_cpu_s"] / max(r["tdl2048_cpu_s"], 1e-9) for r in rows)
        print(f"{games} games at {ply}-ply, {rounds} rounds: tdplay takes x{statistics.median(ratios):.2f} "
              f"TDL2048's CPU time (median; range x{ratios[0]:.2f}-x{ratios[-1]:.2f}); whole processes, "
              f"the same weights", file=f)
        return rows
    finally:
        shutil.rmtree(folder, ignore_errors=True)
