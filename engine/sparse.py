"""Lossless sparse storage of large float32 tables (n-tuple weights, their step-size accumulators).

Most of an n-tuple table is never visited by training and still holds its initial value, so a file
stores one bit per entry (set where the entry differs from that *fill* value, compared bit for bit, so
-0.0 and NaN payloads survive) and the float32 values of the set entries, in order. A 2048 net after
20,000 games (5% of its 67 M weights touched) takes 22 MB this way instead of 268 MB, one after 1.5 M
games (38%) 111 MB; writing and reading them costs a pass over the table, where writing the whole
table cost this machine about a second of system time per copy.

Two helpers for the same tables live here too: ``all_finite`` (the load-time check, in one pass) and
``small_pages`` (the memory pages a table loaded to play with is given).
"""
from __future__ import annotations

import contextlib
import os
from typing import Iterator

import numpy as np
from numba import njit

try:
    from numpy._core.multiarray import _set_madvise_hugepage
except ImportError:                     # numpy 1.x
    try:
        from numpy.core.multiarray import _set_madvise_hugepage
    except ImportError:
        _set_madvise_hugepage = None

SPARSE_MIN_SIZE = 1 << 20       # smaller arrays are stored whole: the bits would not pay for themselves


def most_common_value(a: np.ndarray) -> float:
    """The value most entries of ``a`` hold (0, or an optimistic initial value), found on an evenly
    spaced sample of 65,536 entries; 0.0 for an empty array or a sample whose commonest value is not finite."""
    flat = a.reshape(-1)
    sample = flat[:: max(1, flat.size // 65536)]
    values, counts = np.unique(sample, return_counts=True)
    if not values.size:
        return 0.0
    v = float(values[np.argmax(counts)])
    return v if np.isfinite(v) else 0.0


@njit(cache=True)
def _count_differing(bits: np.ndarray, fill_bits: np.uint32) -> int:
    n = 0
    for i in range(bits.shape[0]):
        if bits[i] != fill_bits:
            n += 1
    return n


@njit(cache=True)
def _pack_kernel(bits: np.ndarray, fill_bits: np.uint32, mask: np.ndarray, values: np.ndarray) -> None:
    n = bits.shape[0]
    k = 0
    for byte in range(mask.shape[0]):
        m = 0
        base = byte * 8
        for j in range(min(8, n - base)):
            b = bits[base + j]
            if b != fill_bits:
                m |= 1 << j
                values[k] = b
                k += 1
        mask[byte] = m


@njit(cache=True)
def _unpack_kernel(mask: np.ndarray, values: np.ndarray, fill_bits: np.uint32, out: np.ndarray) -> bool:
    """``out`` = the fill except where ``mask`` has a bit set; False (``out`` partly written) if the
    mask's set bits and the stored values do not match in number or a bit lies beyond ``out``."""
    n = out.shape[0]
    k = 0
    nv = values.shape[0]
    for byte in range(mask.shape[0]):
        m = mask[byte]
        base = byte * 8
        if m == 0:
            for j in range(min(8, n - base)):
                out[base + j] = fill_bits
            continue
        for j in range(8):
            i = base + j
            if (m >> j) & 1:
                if i >= n or k >= nv:
                    return False
                out[i] = values[k]
                k += 1
            elif i < n:
                out[i] = fill_bits
    return k == nv


@njit(cache=True)
def _all_finite(a: np.ndarray) -> bool:
    for i in range(a.shape[0]):
        if not np.isfinite(a[i]):
            return False
    return True


def all_finite(a: np.ndarray) -> bool:
    """``np.all(np.isfinite(a))`` in one pass without its temporary (805 MB of weights: 0.77 s -> about 0.15 s)."""
    flat = a.reshape(-1)
    if flat.flags.c_contiguous and flat.dtype in (np.float32, np.float64):
        return bool(_all_finite(flat))
    return bool(np.all(np.isfinite(flat)))


def _fill_bits(fill: float) -> np.uint32:
    return np.array([fill], np.float32).view(np.uint32)[0]


def sparse_pays(a: np.ndarray) -> bool:
    """True if ``a`` is a float32 array large enough for the sparse form to be worth trying."""
    return a.dtype == np.float32 and a.size >= SPARSE_MIN_SIZE


def pack_sparse(a: np.ndarray, fill: float | None = None) -> tuple[float, np.ndarray, np.ndarray]:
    """``(fill, mask, values)`` for the float32 array ``a`` (any shape, read in C order): ``mask`` the
    packed bits (uint8, little bit order: bit j of byte i is entry 8i + j), ``values`` the entries that
    differ from ``fill`` (by default the most common value), bit for bit."""
    flat = np.ascontiguousarray(a, dtype=np.float32).reshape(-1)
    if fill is None:
        fill = most_common_value(flat)
    fb = _fill_bits(fill)
    bits = flat.view(np.uint32)
    values = np.empty(_count_differing(bits, fb), np.uint32)
    mask = np.empty((flat.size + 7) // 8, np.uint8)
    _pack_kernel(bits, fb, mask, values)
    return float(fill), mask, values.view(np.float32)


def unpack_sparse(mask: np.ndarray, values: np.ndarray, fill: float, size: int,
                  out: np.ndarray | None = None) -> np.ndarray:
    """The flat float32 array of ``size`` entries that ``pack_sparse`` stored, written into ``out`` if
    given; ValueError if the parts do not fit together (a truncated or corrupt file)."""
    mask = np.asarray(mask)
    values = np.asarray(values)
    if mask.dtype != np.uint8 or mask.ndim != 1 or values.dtype != np.float32 or values.ndim != 1 \
            or mask.shape[0] != (size + 7) // 8:
        raise ValueError("sparse table parts are malformed")
    if out is None:
        out = np.empty(size, np.float32)
    if out.dtype != np.float32 or out.shape != (size,) or not out.flags.c_contiguous:
        raise ValueError("sparse table output must be a contiguous float32 array of its size")
    if not _unpack_kernel(mask, values.view(np.uint32), _fill_bits(fill), out.view(np.uint32)):
        raise ValueError("sparse table's mask and values do not match")
    return out


@contextlib.contextmanager
def small_pages() -> Iterator[None]:
    """Large arrays allocated inside the block get the system's ordinary pages, not the transparent huge
    pages numpy asks for by default. For tables loaded to play with: they are faulted in once and read
    for a short run, and on the machine this was measured on faulting 268 MB in as huge pages cost 0.8 s
    of system time against 0.1 s, more than the fewer TLB misses save (a 2,000-game 1-ply run: 6% less
    CPU with small pages). A training run's own tables keep numpy's default (20,000 games: 5% faster
    with huge pages). ``NUMPY_MADVISE_HUGEPAGE`` set in the environment is obeyed instead."""
    if _set_madvise_hugepage is None or "NUMPY_MADVISE_HUGEPAGE" in os.environ:
        yield
        return
    before = _set_madvise_hugepage(False)
    try:
        yield
    finally:
        _set_madvise_hugepage(before)
