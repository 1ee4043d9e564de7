"""The playable 2048 n-tuple model file (what ``ntuple:model=PATH`` points at).

A model is an ``.npz`` archive (``numpy.savez``; never pickled, always read with
``allow_pickle=False``) holding two arrays:

- with ``dtype="float32"`` (exact; what training writes), the weights stored sparse without loss
  (``engine.sparse``): ``weight_mask`` (a bit per weight, packed: set where it differs from
  ``meta["fill"]``, the value the untouched ones hold) and ``weight_values`` (those weights, float32, in
  order) — a 20,000-game net takes 22 MB instead of 268 MB. Files written before hold ``weights``, the
  flat array, and still load;
- ``weights``: the flat weight array, float16 (``dtype="float16"`` halves the file; the
  values are widened to float32 on load); or, with ``dtype="sparse16"`` (the shipped models), only the
  weights training ever touched: ``index_gaps`` (uint32 gaps between the indices of the weights
  that differ from ``meta["fill"]``, the value the untouched ones hold: 0, or the optimistic initial
  value) and ``values`` (their float16 values, divided by ``meta["scale"]``, a power of two, where a
  weight is beyond float16's range), zlib-compressed — most of a 16^6 table is never
  visited, so this is about a tenth of the float32 size;
  or, with ``dtype="packed"`` (for nets too large for sparse16, such as multi-stage ones), the weights
  rounded to multiples of ``meta["step"]`` (the largest error in a weight is half a step; a board's
  value, a sum of 32 weights, moves by about 1.6 steps), each later stage's table stored only where it
  differs from the table it was promoted from: ``masks`` (a bit per weight and table, packed: the
  weights stored), ``classes`` (per stored weight, twice the bit length of its magnitude in steps,
  plus 1 if negative) and ``low_bits`` (the magnitudes' bits below their leading one, packed class by
  class), zlib-compressed. Magnitudes of a few hundred steps take about 9 bits each this way;
- ``meta``: UTF-8 JSON as uint8, ``{"format": "tdplay-ntuple", "version": 1, "game": "2048",
  "encoder": "ntuple_4x6patt_v1", "patterns": "012345 ...", "size": N, "config": {...}, ...}``.

A multi-stage net (the learner's ``stages=``) adds ``meta["stages"]`` (the boundary tiles, e.g.
``[16384, 32768]``) and ``meta["stage_tables"]`` (R: the stages whose tables training has promoted); the
weights are then those R tables one after the other (R * size values, in any of the dtypes above) and a
board of a later stage is valued with table R - 1, as in training. A file without ``stages`` is a
one-stage net, read as before.

``load_model`` also reads TDL2048's ``.w`` weight files (``games.g2048.tdl2048``), so a
net trained there plays here as ``ntuple:model=FILE.w``. It refuses anything else — a foreign or truncated file, another game, another feature
set, a weight count that does not match the patterns — with a one-line ``TdplayError``.
"""
from __future__ import annotations

import json
import os
import zipfile
from typing import Any

import numpy as np
from numba import njit

from engine.files import atomic_write
from engine.game import TdplayError
from engine.sparse import all_finite, most_common_value, pack_sparse, small_pages, unpack_sparse
from games.g2048.ntuple import NTupleNet, expand, feature_name, parse_patterns, parse_stages, stages_string
from games.g2048.tdl2048 import is_tdl2048_file, load_net, save_net

FORMAT = "tdplay-ntuple"
VERSION = 1


DTYPES = ("float32", "float16", "sparse16", "packed")


def save_model(path: str, net: NTupleNet, config: dict[str, Any] | None = None, dtype: str = "float32",
               extra: dict[str, Any] | None = None, step: float = 1.0) -> None:
    """Write ``net`` as a model file in ``dtype`` (see the module's docstring); ``step`` is the packed
    format's rounding step, in the weights' own units (points of score)."""
    if dtype not in DTYPES:
        raise TdplayError(f"model dtype must be one of {', '.join(DTYPES)}, got {dtype!r}")
    if dtype == "packed" and not (isinstance(step, (int, float)) and np.isfinite(step) and step > 0):
        raise TdplayError(f"the packed format's step must be a positive number, got {step!r}")
    meta = {"format": FORMAT, "version": VERSION, "game": "2048", "encoder": net.feature_name,
            "patterns": net.pattern_string, "size": int(net.size), "dtype": dtype,
            "config": config or {}, **(extra or {})}
    weights = net.weights
    if net.stages:      # the promoted stages' tables, one after the other
        R = int(net.stage_ready.sum())
        meta["stages"] = list(net.stages)
        meta["stage_tables"] = R
        weights = net.weights[:R].reshape(-1)
    fill = 0.0
    if dtype in ("sparse16", "packed", "float32"):
        fill = most_common_value(weights)
        meta["fill"] = fill
    scale = 1.0
    if dtype == "packed":
        meta["step"] = float(step)
    if dtype in ("float16", "sparse16"):
        scale = _half_scale(weights)
        if scale != 1.0:                 # files whose weights fit float16 keep the old layout
            meta["scale"] = scale
    blob = np.frombuffer(json.dumps(meta, sort_keys=True).encode("utf-8"), dtype=np.uint8)
    with atomic_write(path) as f:  # a file object keeps numpy from appending ".npz" to the name
        if dtype == "packed":
            np.savez_compressed(f, **_pack(weights.reshape(-1, net.size), fill, float(step)), meta=blob)
        elif dtype == "sparse16":
            idx = np.flatnonzero(weights != np.float32(fill)).astype(np.int64)
            gaps = np.diff(idx, prepend=0).astype(np.uint32)
            np.savez_compressed(f, index_gaps=gaps, values=(weights[idx] / np.float32(scale)).astype(np.float16),
                                meta=blob)
        elif dtype == "float16":
            np.savez(f, weights=(weights / np.float32(scale)).astype(np.float16), meta=blob)
        else:
            _, mask, values = pack_sparse(weights, fill)
            np.savez(f, weight_mask=mask, weight_values=values, meta=blob)


def _pack(tables: np.ndarray, fill: float, step: float) -> dict[str, np.ndarray]:
    """The packed format's arrays for ``tables`` (one row per stage). Each table is rounded against the
    table rebuilt before it (``fill`` for the first), so errors do not add up from stage to stage."""
    masks, steps = [], []
    previous = np.full(tables.shape[1], np.float32(fill), np.float32)      # the table rebuilt so far
    for r, table in enumerate(tables):
        stored = table != (tables[r - 1] if r else np.float32(fill))
        n = np.rint((table[stored] - previous[stored]) / step).astype(np.int64)
        masks.append(np.packbits(stored))
        steps.append(n)
        previous[stored] += (n * step).astype(np.float32)
    n = np.concatenate(steps) if steps else np.zeros(0, np.int64)
    magnitude = np.abs(n)
    length = np.zeros(n.size, np.int64)             # bit length: 0 for 0, 1 for 1, 2 for 2-3, ...
    rest = magnitude.copy()
    while rest.any():
        length += rest > 0
        rest >>= 1
    classes = (2 * length + (n < 0)).astype(np.uint8)
    low = []
    for k in range(2, int(length.max(initial=0)) + 1):   # class k: k - 1 bits below the leading one
        rest = magnitude[length == k] - (1 << (k - 1))
        shifts = np.arange(k - 2, -1, -1, dtype=np.int64)
        low.append(np.packbits(((rest[:, None] >> shifts) & 1).astype(np.uint8).reshape(-1)))
    return {"masks": np.stack(masks) if masks else np.zeros((0, 0), np.uint8), "classes": classes,
            "low_bits": np.concatenate(low) if low else np.zeros(0, np.uint8)}


@njit(cache=True)
def _unpack_kernel(masks: np.ndarray, classes: np.ndarray, low_bits: np.ndarray, class_start: np.ndarray,
                   fill: float, step: float, out: np.ndarray) -> int:
    """Rebuild the tables into ``out`` (tables x size): table r is table r - 1 (``fill`` before the
    first) plus, where its mask bit is set, the next stored step count times ``step``. A count's bits
    below its leading one are read from its class's stream, which starts at byte ``class_start[k]``.
    Returns the number of counts used (the caller checks it against ``classes``), or -1 if a stream
    runs past the end of ``low_bits``."""
    at = class_start * 8                             # the bit each class's stream is read from
    used = 0
    tables, size = out.shape
    for r in range(tables):
        for i in range(size):
            w = np.float32(fill) if r == 0 else out[r - 1, i]
            if (masks[r, i >> 3] >> (7 - (i & 7))) & 1:
                if used >= classes.size:
                    return -1
                c = classes[used]
                used += 1
                k = c >> 1
                m = np.int64(1) if k > 0 else np.int64(0)
                left = k - 1
                b = at[k]
                if left > 0 and (b + left + 7) // 8 > low_bits.size:
                    return -1
                while left > 0:                     # whole bytes' worth of bits at a time
                    off = b & 7
                    take = min(left, 8 - off)
                    m = (m << take) | ((low_bits[b >> 3] >> (8 - off - take)) & ((1 << take) - 1))
                    b += take
                    left -= take
                at[k] = b
                w = w + np.float32((-m if c & 1 else m) * step)
            out[r, i] = w
    return used


@njit(cache=True)
def _class_counts(classes: np.ndarray) -> np.ndarray:
    """How many stored counts each bit length (class >> 1) has: ``np.bincount(classes >> 1)`` without its
    temporaries (71 M classes: 0.45 s -> 0.05 s)."""
    out = np.zeros(128, np.int64)
    for i in range(classes.shape[0]):
        out[classes[i] >> 1] += 1
    return out


def _unpack(masks: np.ndarray, classes: np.ndarray, low_bits: np.ndarray, size: int, fill: float,
            step: float) -> np.ndarray:
    """The tables of a packed file, float32, one after the other (``_pack``'s inverse)."""
    if masks.dtype != np.uint8 or classes.dtype != np.uint8 or low_bits.dtype != np.uint8 \
            or masks.ndim != 2 or masks.shape[1] != (size + 7) // 8 or classes.ndim != 1:
        raise ValueError("packed weights are malformed")
    counts = _class_counts(classes)
    nbytes = (counts * np.maximum(np.arange(128) - 1, 0) + 7) // 8     # each class's packed stream
    if int(nbytes.sum()) != low_bits.size:
        raise ValueError("packed weights are truncated")
    tables = np.empty((masks.shape[0], size), np.float32)
    used = _unpack_kernel(masks, classes, low_bits, np.concatenate(([0], np.cumsum(nbytes)[:-1])).astype(np.int64),
                          fill, step, tables)
    if used != classes.size:
        raise ValueError("packed weights do not match their masks")
    return tables.reshape(-1)


@njit(cache=True)
def _scatter_sparse(gaps: np.ndarray, halves: np.ndarray, lut: np.ndarray, fill: float, out: np.ndarray) -> int:
    """``out`` = ``fill`` except ``out[cumsum(gaps)] = lut[halves]``, in one pass over ``out`` (``halves`` the
    stored float16 values' bits, ``lut`` their float32 values scaled: numpy's cumsum of 26 M gaps into int64
    and the float16 conversion took over a second between them). ``out`` comes zeroed: with ``fill`` 0 the
    weights between stored ones are not written. Returns 0; 1, with ``out`` partly written, if an index
    repeats (a zero gap after the first) or lies outside ``out``; 2 if a stored value is not finite."""
    n = out.shape[0]
    f = np.float32(fill)
    i = np.int64(0)
    nxt = np.int64(0)                   # the first weight not written yet
    for k in range(gaps.shape[0]):
        g = np.int64(gaps[k])
        if g == 0 and k > 0:
            return 1
        i += g
        if i >= n:
            return 1
        v = lut[halves[k]]
        if not np.isfinite(v):
            return 2
        if f != 0:
            for j in range(nxt, i):
                out[j] = f
        out[i] = v
        nxt = i + 1
    if f != 0:
        for j in range(nxt, n):
            out[j] = f
    return 0


def _half_scale(weights: np.ndarray) -> float:
    """The power of two that float16 values are stored divided by: 1 while every weight fits float16's
    range (65,504), else the smallest power of two that brings the largest one within 60,000. A power of
    two changes only the exponent, so the stored precision is float16's either way."""
    top = float(np.max(np.abs(weights))) if weights.size else 0.0
    scale = 1.0
    while top / scale > 60000.0:
        scale *= 2.0
    return scale


def _fill_of(meta: dict[str, Any], path: str) -> float:
    """The value a sparse file's unstored weights hold (files written before optimistic nets: 0)."""
    fill = meta.get("fill", 0.0)
    if not isinstance(fill, (int, float)) or not np.isfinite(fill):
        raise TdplayError(f"{path!r}: bad fill value {fill!r}")
    return float(fill)


def _tdl2048_meta(net: NTupleNet) -> dict[str, Any]:
    return {"format": "tdl2048", "game": "2048", "encoder": net.feature_name,
            "patterns": net.pattern_string, "size": int(net.size), "config": {}}


def read_meta(path: str) -> dict[str, Any]:
    if is_tdl2048_file(os.fspath(path)):
        return _tdl2048_meta(load_net(path))
    return _open(path)[0]


def _open(path: str) -> tuple[dict[str, Any], Any]:
    path = os.fspath(path)
    if not os.path.exists(path):
        raise TdplayError(f"2048 model {path!r} does not exist")
    if os.path.isdir(path) or not zipfile.is_zipfile(path):
        raise TdplayError(f"{path!r} is not a tdplay 2048 model file (not an .npz archive)")
    try:
        z = np.load(path, allow_pickle=False)
    except (OSError, ValueError, zipfile.BadZipFile, EOFError) as e:
        raise TdplayError(f"{path!r} is not a tdplay 2048 model file ({type(e).__name__}: {e})") from None
    if not hasattr(z, "files") or "meta" not in z.files or not (
            "weights" in z.files or {"index_gaps", "values"} <= set(z.files)
            or {"weight_mask", "weight_values"} <= set(z.files)
            or {"masks", "classes", "low_bits"} <= set(z.files)):
        raise TdplayError(f"{path!r} is not a tdplay 2048 model file (missing weights/meta)")
    try:
        meta = json.loads(bytes(z["meta"]).decode("utf-8"))
    except (ValueError, UnicodeDecodeError, OSError, zipfile.BadZipFile, EOFError) as e:
        raise TdplayError(f"{path!r}: unreadable model metadata ({type(e).__name__})") from None
    if not isinstance(meta, dict) or meta.get("format") != FORMAT:
        raise TdplayError(f"{path!r} is not a tdplay n-tuple model (format {meta.get('format')!r})"
                          if isinstance(meta, dict) else f"{path!r}: bad model metadata")
    if meta.get("version") != VERSION:
        raise TdplayError(f"{path!r}: model format version {meta.get('version')!r}, this tdplay reads {VERSION}")
    if meta.get("game") != "2048":
        raise TdplayError(f"{path!r} is a model for {meta.get('game')!r}, not 2048")
    return meta, z


def load_model(path: str, expect_encoder: str | None = None) -> tuple[NTupleNet, dict[str, Any]]:
    """The network and its metadata; ``expect_encoder`` (e.g. ``ntuple_4x6patt_v1``) is checked if given.
    Its tables get ordinary pages (``engine.sparse.small_pages``); a learner copies them into its own."""
    with small_pages():
        return _load_model(path, expect_encoder)


def _load_model(path: str, expect_encoder: str | None) -> tuple[NTupleNet, dict[str, Any]]:
    if is_tdl2048_file(os.fspath(path)):
        net = load_net(path)
        if expect_encoder is not None and net.feature_name != expect_encoder:
            raise TdplayError(f"{path!r} uses features {net.feature_name!r}, expected {expect_encoder!r}")
        return net, _tdl2048_meta(net)
    meta, z = _open(path)
    try:
        pats = parse_patterns(str(meta.get("patterns", "")))
    except TdplayError as e:
        raise TdplayError(f"{path!r}: {e}") from None
    enc = feature_name(pats)
    if meta.get("encoder") != enc:
        raise TdplayError(f"{path!r}: encoder {meta.get('encoder')!r} does not match its patterns ({enc})")
    if expect_encoder is not None and enc != expect_encoder:
        raise TdplayError(f"{path!r} uses features {enc!r}, expected {expect_encoder!r}")
    stages, R = (), 1
    if "stages" in meta:
        try:
            stages = parse_stages(meta["stages"] if isinstance(meta["stages"], list) else str(meta["stages"]))
        except (TdplayError, TypeError, ValueError) as e:
            raise TdplayError(f"{path!r}: bad stages {meta.get('stages')!r} ({e})") from None
        R = meta.get("stage_tables")
        if not stages or not isinstance(R, int) or not 1 <= R <= len(stages) + 1:
            raise TdplayError(f"{path!r}: bad stage tables {R!r} for stages {meta.get('stages')!r}")
    size = expand(pats)[5]                           # the tables' length, without allocating a net
    total = R * size
    finite = False
    try:
        scale = meta.get("scale", 1.0)               # files of nets whose weights fit float16: 1
        if not isinstance(scale, (int, float)) or not np.isfinite(scale) or scale <= 0:
            raise TdplayError(f"{path!r}: bad weight scale {scale!r}")
        if "masks" in z.files:
            step, fill = meta.get("step"), meta.get("fill", 0.0)
            if not all(isinstance(v, (int, float)) and np.isfinite(v) for v in (step, fill)) or step <= 0:
                raise TdplayError(f"{path!r}: bad packed step {step!r} or fill {fill!r}")
            if z["masks"].shape[0] != R:
                raise TdplayError(f"{path!r}: {z['masks'].shape[0]} packed tables, the file says {R}")
            w = _unpack(z["masks"], z["classes"], z["low_bits"], size, float(fill), float(step))
        elif "weight_mask" in z.files:
            values = z["weight_values"]
            if values.dtype == np.float32 and not all_finite(values):
                raise TdplayError(f"{path!r}: weights contain NaN or infinity")
            w = unpack_sparse(z["weight_mask"], values, _fill_of(meta, path), total)
            finite = True                            # every stored weight checked, and the fill
        elif "weights" in z.files:
            w = z["weights"]
            if scale != 1.0:
                w = w.astype(np.float32) * np.float32(scale)
        else:
            gaps, values = z["index_gaps"], z["values"]
            if gaps.shape != values.shape or gaps.dtype != np.uint32 or values.dtype != np.float16:
                raise TdplayError(f"{path!r}: sparse weights are malformed")
            fill = _fill_of(meta, path)
            w = np.zeros(total, np.float32)          # zeroed as mapped: with fill 0 only stored weights are written
            with np.errstate(invalid="ignore"):     # the NaN bit patterns: refused only if used
                lut = np.arange(1 << 16, dtype=np.uint32).astype(np.uint16).view(np.float16).astype(np.float32) \
                    * np.float32(scale)              # every float16 bit pattern's weight
            bad = _scatter_sparse(gaps, values.view(np.uint16), lut, float(fill), w)
            if bad == 1:
                raise TdplayError(f"{path!r}: sparse weight indices lie outside the {total} weights")
            if bad == 2:
                raise TdplayError(f"{path!r}: weights contain NaN or infinity")
            finite = True                            # every stored weight checked, and the fill
    except (ValueError, OSError, zipfile.BadZipFile, EOFError) as e:
        raise TdplayError(f"{path!r}: weights unreadable, the file is truncated or corrupt ({type(e).__name__})") from None
    if w.dtype not in (np.float32, np.float16) or w.ndim != 1:
        raise TdplayError(f"{path!r}: weights must be a 1-D float32/float16 array, got {w.dtype} {w.shape}")
    if w.shape[0] != total or meta.get("size") != size:
        raise TdplayError(f"{path!r}: {w.shape[0]} weights, the patterns need {total}")
    if not finite and not all_finite(w):
        raise TdplayError(f"{path!r}: weights contain NaN or infinity")
    if stages:
        return NTupleNet(pats, np.asarray(w, np.float32).reshape(R, size), stages=stages), meta
    return NTupleNet(pats, np.asarray(w, np.float32)), meta      # the weights read, not a copy of them


def convert_model(path: str, out: str, dtype: str = "float32", step: float = 1.0) -> NTupleNet:
    """Write the net of ``path`` (a tdplay .npz or a TDL2048 .w file) to ``out``: a TDL2048 .w file
    or a tdplay .npz model by ``out``'s extension, the weights copied exactly (float32; a .npz may
    also be written as ``dtype`` float16, sparse16 or packed with rounding ``step``). A .npz keeps the
    source's config and counts."""
    net, meta = load_model(path)
    if out.endswith(".w") and net.stages:
        raise TdplayError(f"{path!r} is a multi-stage net (stages {stages_string(net.stages)}): TDL2048's .w "
                          "files stage by the tiles' sum, tdplay by the largest tile, so it cannot be written as .w")
    if out.endswith(".w"):
        save_net(net, out)
    elif out.endswith(".npz"):
        kept = {k: meta[k] for k in ("episodes", "moves") if k in meta}
        save_model(out, net, config=meta.get("config") or {"converted_from": os.path.abspath(path)}, dtype=dtype,
                   extra=kept, step=step)
    else:
        raise TdplayError(f"{out!r}: the output must end in .w (TDL2048) or .npz (tdplay)")
    return net
