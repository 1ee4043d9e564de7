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
import sys
from typing import BinaryIO

import numpy as np

from engine.files import atomic_write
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


def _scan_tables(f: BinaryIO, path: str) -> list[tuple[str, int, int, int]]:
    """``(name, bytes per value, count, file offset of the values)`` of each table's first block (its
    weights; later blocks are TC's accumulators), in file order, read from the headers alone: the
    values are skipped here and read once, straight into the net, by ``load_net``."""
    size = os.fstat(f.fileno()).st_size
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
        first = None
        while True:
            (value_bytes,) = struct.unpack("<H", _read_exact(f, 2, path))
            if value_bytes == 0:
                break
            if value_bytes not in _VALUE_TYPES:
                raise TdplayError(f"{path!r}: {value_bytes}-byte weights are not supported")
            (n,) = struct.unpack("<Q", _read_exact(f, 8, path))
            at = f.tell()
            if at + n * value_bytes > size:
                raise TdplayError(f"{path!r}: TDL2048 weight file is truncated")
            if first is None:
                first = (value_bytes, n, at)
            f.seek(at + n * value_bytes)
        if first is None:
            raise TdplayError(f"{path!r}: a weight table holds no values")
        if marker == 0:            # the name was written as a hex number with its digit count
            digits = width or max(1, (int(first[1]).bit_length() - 1) >> 2)
            name = format(sign, f"0{digits}x")
        else:
            name = raw.decode("ascii", "replace").split(" ")[0]
        tables.append((name, *first))
    return tables


def load_net(path: str) -> NTupleNet:
    """The n-tuple network a TDL2048 ``.w`` file holds (its tables named by their cells). float32 tables
    are read straight into the net's weights (one pass over the file, no intermediate copies: a 268 MB
    4x6patt file costs about what reading it costs)."""
    path = os.fspath(path)
    try:
        f = open(path, "rb")
    except OSError as e:
        raise TdplayError(f"cannot read {path!r}: {e.strerror}") from None
    with f:
        tables = _scan_tables(f, path)
        patterns = []
        for name, _, n, _ in tables:
            try:
                cells = tuple(int(ch, 16) for ch in name)
            except ValueError:
                raise TdplayError(f"{path!r}: table {name!r} is not an n-tuple over cells 0..f") from None
            if n != 16 ** len(cells):
                raise TdplayError(f"{path!r}: table {name!r} has {n} weights, an n-tuple over "
                                  f"{len(cells)} cells has {16 ** len(cells)}")
            patterns.append(cells)
        if not patterns:
            raise TdplayError(f"{path!r}: no weight tables")
        net = NTupleNet(patterns)
        offsets = net.layout()[4]
        for i, (_, value_bytes, n, at) in enumerate(tables):
            f.seek(at)
            target = net.weights[int(offsets[i]): int(offsets[i]) + n]
            if value_bytes == 4 and sys.byteorder == "little":
                if f.readinto(memoryview(target).cast("B")) != 4 * n:
                    raise TdplayError(f"{path!r}: TDL2048 weight file is truncated")
            else:
                dtype = np.dtype(_VALUE_TYPES[value_bytes]).newbyteorder("<")
                target[:] = np.frombuffer(_read_exact(f, n * value_bytes, path), dtype=dtype)
    if not np.isfinite(net.weights.sum(dtype=np.float64)) and not np.all(np.isfinite(net.weights)):
        raise TdplayError(f"{path!r}: weights contain NaN or infinity")
    return net


def save_net(net: NTupleNet, path: str) -> None:
    """Write ``net`` as a TDL2048 ``.w`` file (float32 values, no TC accumulators); a multi-stage net is
    refused: TDL2048 chooses a stage by the sum of the tiles, tdplay by the largest tile."""
    path = os.fspath(path)
    if getattr(net, "stages", ()):
        raise TdplayError("a multi-stage net cannot be written as a TDL2048 .w file (TDL2048 stages by the "
                          "tiles' sum, tdplay by the largest tile)")
    offsets = net.layout()[4]
    with atomic_write(path) as f:
        f.write(struct.pack("<BI", 0, len(net.patterns)))
        for i, cells in enumerate(net.patterns):
            name = "".join(format(c, "x") for c in cells)
            size = 16 ** len(cells)
            f.write(struct.pack("<B", 4))
            f.write(struct.pack("<IHH", int(name, 16), len(name), 0))
            f.write(struct.pack("<HQ", 4, size))
            f.write(net.weights[int(offsets[i]): int(offsets[i]) + size].astype("<f4").tobytes())
            f.write(struct.pack("<H", 0))
