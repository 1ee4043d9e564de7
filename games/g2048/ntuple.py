"""N-tuple networks for 2048 (numba): pattern specs, symmetric weight sharing, gather/scatter kernels.

The network is the general ``engine.ntuple.NTupleNetwork`` on 16 cells of 16 values with the 8 square
symmetries (``NTupleNet.general()`` is that network on the same weights; tests check the layouts, the
indices and the update steps equal); this module keeps what is 2048's own: the hex pattern language,
the presets, and the fast kernels on the packed 64-bit board (shift-and-mask gathers, constants per
preset), which the general array-driven kernels would slow down.

Patterns are written the way TDL2048 writes them: each cell a hex digit ``0..f`` in row-major order
(``0`` = top-left, ``3`` = top-right, ``f`` = bottom-right), tuples separated by spaces:
``"012345 456789 012456 45689a"`` is ``4x6patt``. Presets:

- ``4x6patt``  ``012345 456789 012456 45689a`` (TDL2048's default, Yeh et al.)
- ``8x6patt``  ``012456 456789 012345 234569 01259a 345678 134567 01489a`` (TDL2048's 8x6patt, the
  tuples of K. Matsuzaki's optimised 8x6 network)
- ``sj2014``   ``0123 4567 012456 45689a`` — Szubert & Jaśkowski (2014)'s best network: 2 straight
  4-tuples (an outer and an inner line) and 2 rectangular 2x3 6-tuples (2*15^4 + 2*15^6 = 22,882,500
  weights in their 15-value encoding).
- ``sj2014_4`` ``0123 4567 0145 1256 569a`` — their "all straight 4-tuples and all 2x2 squares"
  network (17 tuples without symmetric sampling); with the 8 symmetries shared, the 17 reduce to
  these 2 lines and 3 squares (corner, edge, centre).

Weights are shared over the 8 symmetries of the board: each pattern is expanded into its 8 isomorphic
cell lists (duplicates kept, as TDL2048 does, so every pattern always has exactly 8 active features),
all reading one float32 table of 16^k entries. The index of a feature is
``sum(exponent(cell_i) << 4*i)`` over the tuple's cells in the order written.

``V(b) = sum over the P*8 features of w[feature]``; an update with error ``delta`` and step ``alpha``
adds ``alpha * delta / (P*8)`` to every active weight (so ``alpha`` is the step on V itself, TDL2048's
convention). The value has no extra scale: it estimates the sum of future rewards.
"""
from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from numba import njit, types
from numba.extending import overload

from engine.game import TdplayError
from games.g2048._prefetch import prefetch, table
from games.g2048.kernels import P_TWO, mirror_cols, mirror_rows, move, stage_of, transpose

if TYPE_CHECKING:
    from engine.ntuple import NTupleNetwork

PRESETS = {
    "4x6patt": "012345 456789 012456 45689a",
    "8x6patt": "012456 456789 012345 234569 01259a 345678 134567 01489a",
    "sj2014": "0123 4567 012456 45689a",
    "sj2014_4": "0123 4567 0145 1256 569a",
}

def parse_patterns(spec) -> list[tuple[int, ...]]:
    """A preset name, a TDL2048-style string (``"0123 4567"``) or a list of cell lists -> tuples."""
    if isinstance(spec, str):
        text = PRESETS.get(spec.strip(), spec)
        toks = text.replace(",", " ").split()
        if not toks:
            raise TdplayError("empty n-tuple pattern spec")
        pats = []
        for tok in toks:
            try:
                pats.append(tuple(int(ch, 16) for ch in tok))
            except ValueError:
                raise TdplayError(
                    f"bad n-tuple pattern {tok!r}: cells are hex digits 0..f; presets: {', '.join(PRESETS)}") from None
    else:
        pats = [tuple(int(c) for c in p) for p in spec]
    for p in pats:
        if not 1 <= len(p) <= 7 or len(set(p)) != len(p) or not all(0 <= c < 16 for c in p):
            raise TdplayError(f"bad n-tuple pattern {p!r}: 1..7 distinct cells in 0..15")
    return pats


def parse_stages(spec) -> tuple[int, ...]:
    """Multi-stage boundaries (``"16384"``, ``"16384,32768"``, a list of tiles; ``""``/``"none"``: one
    stage) -> the tiles that start a new stage, checked: powers of two from 256 to 32768, increasing.

    A board's stage is the number of boundaries at or below its largest tile (see ``stage_of``)."""
    if spec is None:
        return ()
    if isinstance(spec, str):
        text = spec.strip()
        if text.lower() in ("", "none"):
            return ()
        try:
            tiles = [int(t) for t in text.replace("/", ",").split(",")]
        except ValueError:
            raise TdplayError(f"stages={spec!r}: expected tiles such as 16384 or 16384,32768") from None
    else:
        tiles = [int(t) for t in spec]
    for t in tiles:
        if not 256 <= t <= 32768 or t & (t - 1):
            raise TdplayError(f"stages={spec!r}: a boundary is a tile, a power of two from 256 to 32768 (got {t})")
    if any(b <= a for a, b in zip(tiles, tiles[1:])):
        raise TdplayError(f"stages={spec!r}: the boundaries must increase")
    return tuple(tiles)


def stages_string(tiles) -> str:
    return ",".join(str(t) for t in tiles)


def pattern_string(pats) -> str:
    return " ".join("".join("0123456789abcdef"[c] for c in p) for p in pats)


def feature_name(pats) -> str:
    """Versioned feature-set name, e.g. ``ntuple_4x6patt_v1`` (custom sets spell out their tuples)."""
    s = pattern_string(pats)
    for name, text in PRESETS.items():
        if text == s:
            return f"ntuple_{name}_v1"
    return "ntuple_" + s.replace(" ", "-") + "_v1"


def symmetries() -> list[list[int]]:
    """The 8 board symmetries as cell maps ``cell -> image`` (identity first): the general network's
    ``square_symmetries(4)``, in the order of the kernels' images (b, h, v, hv and their transposes)."""
    from engine.ntuple import square_symmetries      # imported on use: loading a 2048 net needs no more
    return square_symmetries(4)


def expand(pats):
    """Kernel arrays for the patterns.

    Each pattern is split into *runs* of cells that are consecutive both in the tuple and on the board
    (``012345`` is one run, ``012456`` two), so a feature index is a few shift-and-masks of one of the
    8 symmetric images of the board. Returns (run_src, run_mask, run_dst, nruns, offsets, size)."""
    P = len(pats)
    runs = [_runs(p) for p in pats]
    R = max(len(r) for r in runs)
    src = np.zeros((P, R), np.uint64)
    mask = np.zeros((P, R), np.uint64)
    dst = np.zeros((P, R), np.int64)
    nr = np.zeros(P, np.int64)
    offs = np.zeros(P, np.int64)
    base = 0
    for j, (p, rs) in enumerate(zip(pats, runs)):
        nr[j] = len(rs)
        offs[j] = base
        for k, (a, m, d) in enumerate(rs):
            src[j, k], mask[j, k], dst[j, k] = a, m, d
        base += 16 ** len(p)
    return src, mask, dst, nr, offs, base


def unpack_cells(board: int) -> np.ndarray:
    """A packed board as the general network's board: 16 exponent cells, row-major, int8."""
    return np.array([(int(board) >> (4 * c)) & 15 for c in range(16)], np.int8)


def board_symmetries(board: int) -> list[int]:
    """The 8 images of a board (Python ints), for tests."""
    out = []
    for m in symmetries():
        b = 0
        for cell in range(16):
            b |= ((board >> (4 * cell)) & 15) << (4 * m[cell])
        out.append(b)
    return out


# ---------------------------------------------------------------------------------------------
# kernels
# ---------------------------------------------------------------------------------------------
# The presets get kernels with their shifts and masks as constants (3-4x faster than reading them from
# arrays); they live in the generated module ``_preset_kernels`` (``generate_preset_kernels()`` writes
# it, a test checks it is current). Any other pattern set takes the generic array-driven path.
PRESET_IDS = {name: i + 1 for i, name in enumerate(PRESETS)}
# The layout's last element is the preset marker, a one-element array holding the preset id. For 4x6patt,
# the default and shipped network, its dtype (int8) names the preset, so every kernel is compiled once
# for 4x6patt with the choice of preset kernels made at compile time: a choice made at run time inside
# the hot loops (the id among the arguments) halved the search's speed. The other presets and any
# pattern set share one compiled path (an int64 marker) that reads the id at run time, so that they do
# not each compile every kernel again.
_MARKER_DTYPES = {1: np.int8}
_MARKER_IDS = {types.int8: 1}


def preset_marker(pid: int) -> np.ndarray:
    """The layout's preset marker for preset id ``pid`` (0: the generic path)."""
    return np.full(1, pid, _MARKER_DTYPES.get(pid, np.int64))


def preset_id(L) -> int:
    """The preset id of layout ``L`` (0: generic); inside a kernel a compile-time constant for 4x6patt."""
    return int(L[5][0])


@overload(preset_id, inline="always")
def _preset_id_typed(L):
    pid = _MARKER_IDS.get(L[5].dtype)
    if pid is None:
        return lambda L: L[5][0]
    return lambda L: pid


def _runs(p):
    rs = []
    i = 0
    while i < len(p):
        j = i
        while j + 1 < len(p) and p[j + 1] == p[j] + 1:
            j += 1
        rs.append((4 * p[i], (1 << (4 * (j - i + 1))) - 1, 4 * i))
        i = j + 1
    return rs


def _index_expr(p, base):
    # unsigned on purpose: numba wraps every signed array index (a negative one counts from the end), and
    # an unsigned one needs no such fix-up; with the index buffers unsigned too, 4x6patt's training and
    # 1-ply play run 8-16% faster, with the same results to the bit
    terms = []
    for a, m, d in _runs(p):
        t = "s" if a == 0 else f"(s >> np.uint64({a}))"
        t = f"({t} & np.uint64({m:#x}))"
        if d:
            t = f"({t} << np.uint64({d}))"
        terms.append(t)
    expr = ' | '.join(terms)
    return f"np.uint64({base}) + ({expr})" if base else f"({expr})"


# td0_<id>: games.g2048.learner's TD(0) loop (``_td0_loop`` without TC) with the preset's steps inlined.
# A deliberate copy: with its sizes as literals it trains 4x6patt at 2.0 M moves/s on an idle core, where
# ``_td0_loop`` on the same preset steps gives the same weights at 1.8 M/s.
_TD0_TEMPLATE = """st = rng_state(seed)
buf = np.empty({F} * 8, np.uint64)
afters = np.zeros(4, np.uint64)
rews = np.zeros(4, np.int64)
scale = alpha / {F}
err = 0.0
nupd = 0
for g in range(n):
    b = new_board(st)
    score = 0
    steps = 0
    have_prev = False
    base = 0
    po = 0
    while True:
        nl, j, v = candidates{pid}(W, L, tbl, b, buf, base, afters, rews)
        if nl == 0:
            break
        if have_prev:
            err += learn_at{pid}(W, buf, po, {F}, v, scale)
            nupd += 1
        po = base + j * {F}
        base = {F} * 4 - base
        have_prev = True
        score += rews[j]
        steps += 1
        b = spawn(afters[j], st)
    if have_prev:
        err += learn_at{pid}(W, buf, po, {F}, 0.0, scale)
        nupd += 1
    scores[g] = score
    lengths[g] = steps
    maxexp[g] = max_exp(b)
return err, nupd
"""


def generate_preset_kernels() -> str:
    """Source of ``games/g2048/_preset_kernels.py``."""
    out = ['"""GENERATED by games.g2048.ntuple.generate_preset_kernels() -- do not edit.\n\n'
           'Per preset id: value<id>(W, b) = V(b) over the 8 symmetric images; indices<id>(b, out, o) writes the\n'
           'flat weight indices of the 8*P active features (image k, pattern p at out[o + k*P + p]), and\n'
           'indices_prefetch<id>(W, b, out, o) the same, prefetching each weight of W as its index is known;\n'
           'value_at<id>(W, buf, o) sums them in value<id>\'s order; learn_at<id>(W, buf, o, F, target, scale) is the\n'
           'plain TD step on them; candidates<id>(W, L, tbl, b, buf, base, afters, rews) is the learners\' greedy step\n'
           '(see games.g2048.learner: _candidates_generic and _learn_plain_generic are the same for any patterns);\n'
           'td0_<id>(W, L, tbl, n, seed, alpha, scores, lengths, maxexp) is learner._td0_loop without TC;\n'
           'best_move<id>(W, SB, SM, tbl, b, buf, values) is the search root\'s greedy decision (with its afterstate\n'
           'and reward) and\n'
           'leaf_value<id>(W, SB, SM, tbl, b) a search leaf\'s greedy value (ntuple.nt_best_move_staged and\n'
           'nt_leaf_value_staged), spawn_mean<id>(W, SB, SM, tbl, c, buf) the mean of leaf_value<id> over the\n'
           'spawns of afterstate c, for 4x6patt only, the preset compiled as its own (ntuple.nt_spawn_mean_staged,\n'
           'buf its 8*8*P + 16 uint64 scratch): W is one flat\n'
           'table, or a multi-stage net\'s (tables, size) with SB, SM."""',
           "import numpy as np", "from numba import njit", "",
           "from games.g2048._prefetch import prefetch, table",
           "from games.g2048.kernels import (P_TWO, _rows, max_exp, mirror_cols, mirror_rows, new_board, rng_state, spawn,\n                                 stage_of, transpose)",
           "", "_U15 = np.uint64(15)", "_ILLEGAL = np.uint64(0xFFFFFFFFFFFFFFFF)  # a move that changes nothing", ""]
    syms = ["b", "h", "v", "hv", "tb", "th", "tv", "thv"]
    prologue = ["    h = mirror_cols(b)", "    v = mirror_rows(b)", "    hv = mirror_rows(h)",
                "    tb = transpose(b)", "    th = transpose(h)", "    tv = transpose(v)", "    thv = transpose(hv)"]
    for name, pid in PRESET_IDS.items():
        pats = parse_patterns(PRESETS[name])
        P = len(pats)
        bases, base = [], 0
        for q in pats:
            bases.append(base)
            base += 16 ** len(q)
        exprs = [_index_expr(q, bs) for q, bs in zip(pats, bases)]
        out += ["", f"# {name}: {PRESETS[name]}", '@njit(cache=True, inline="always")', f"def _sum{pid}(W, s):"]
        terms = [f"W[{e}]" for e in exprs]
        terms[0] = f"np.float64({terms[0]})"  # accumulate in float64, like the generic kernel
        out.append("    return (" + "\n            + ".join(terms) + ")")
        out += ["", "", "@njit(cache=True)", f"def value{pid}(W, b):"] + prologue
        out.append(f"    return ((_sum{pid}(W, b) + _sum{pid}(W, h)) + (_sum{pid}(W, v) + _sum{pid}(W, hv))\n"
                   f"            + ((_sum{pid}(W, tb) + _sum{pid}(W, th)) + (_sum{pid}(W, tv) + _sum{pid}(W, thv))))")
        # indices_prefetch<id> is indices<id> with each weight prefetched as soon as its index is known
        # (from the register, not reloaded from ``out`` afterwards): 1-ply play 7-9% and training 3-6%
        # faster in one process, same results
        for name, args, fetch in ((f"indices{pid}", "b, out, o", False), (f"indices_prefetch{pid}", "W, b, out, o", True)):
            out += ["", "", '@njit(cache=True, inline="always")', f"def {name}({args}):"] + prologue
            for k, sv in enumerate(syms):
                out.append(f"    s = {sv}")
                for j, e in enumerate(exprs):
                    if fetch:
                        out += [f"    i = {e}", f"    out[o + {k * P + j}] = i", "    prefetch(W, i)"]
                    else:
                        out.append(f"    out[o + {k * P + j}] = {e}")
        F = 8 * P
        out += ["", "", '@njit(cache=True, inline="always")', f"def value_at{pid}(W, buf, o):"]
        imgs = []
        for k in range(8):
            terms = [f"W[buf[o + {k * P + j}]]" for j in range(P)]
            terms[0] = f"np.float64({terms[0]})"
            out.append(f"    s{k} = " + " + ".join(terms))
            imgs.append(f"s{k}")
        out.append("    return ((s0 + s1) + (s2 + s3)) + ((s4 + s5) + (s6 + s7))")
        out += ["", "", '@njit(cache=True, inline="always")', f"def learn_at{pid}(W, buf, o, F, target, scale):",
                "    v = " + " + ".join([f"np.float64(W[buf[o]])"] + [f"W[buf[o + {f}]]" for f in range(1, F)]),
                "    s32 = np.float32(scale * (target - v))"]
        out += [f"    W[buf[o + {f}]] += s32" for f in range(F)]
        out += ["    return abs(target - v)"]
        # the four moves' afterstates ``a`` and rewards ``rr`` of board ``b`` (one transpose shared by up/down)
        moves = ["    t = transpose(b)", "    for d in range(4):",
                 "        if d == 0:", "            x, rr = _rows(t, tbl, 0)", "            a = transpose(x)",
                 "        elif d == 1:", "            a, rr = _rows(b, tbl, 1)",
                 "        elif d == 2:", "            x, rr = _rows(t, tbl, 1)", "            a = transpose(x)",
                 "        else:", "            a, rr = _rows(b, tbl, 0)"]
        out += ["", "", '@njit(cache=True, inline="always")', f"def candidates{pid}(W, L, tbl, b, buf, base, afters, rews):",
                "    nl = 0"] + moves + [
                "        if a != b:", "            afters[nl] = a", "            rews[nl] = np.int64(rr)",
                f"            o = base + nl * {F}", f"            indices_prefetch{pid}(W, a, buf, o)",
                "            nl += 1",
                "    best = 0", "    best_v = -1e300", "    for j in range(nl):",
                f"        v = rews[j] + value_at{pid}(W, buf, base + j * {F})",
                "        if v > best_v:", "            best_v = v", "            best = j",
                "    return nl, best, best_v"]
        out += ["", "", "@njit(cache=True)", f"def best_move{pid}(W, SB, SM, tbl, b, buf, values):"] + moves + [
                "        if a == b:", "            values[d] = -np.inf", "            continue",
                "        values[d] = np.int64(rr)",
                f"        buf[{4 * F + 4} + d] = a", f"        buf[{4 * F + 8} + d] = np.uint64(rr)",
                "        k = SM[stage_of(SB, a)] if SB.shape[0] else 0",
                f"        buf[{4 * F} + d] = k", f"        indices_prefetch{pid}(table(W, k), a, buf, d * {F})",
                "    best = -1", "    best_v = -np.inf", "    for d in range(4):",
                "        if values[d] != -np.inf:",
                f"            values[d] = values[d] + value_at{pid}(table(W, buf[{4 * F} + d]), buf, d * {F})",
                "            if values[d] > best_v:", "                best_v = values[d]", "                best = d",
                "    if best < 0:", "        return best, best_v, b, np.int64(0)",
                f"    return best, best_v, buf[{4 * F + 4} + best], np.int64(buf[{4 * F + 8} + best])"]
        out += ["", "", "@njit(cache=True)", f"def leaf_value{pid}(W, SB, SM, tbl, b):", "    best = -1e300"] + moves + [
                "        if a != b:",
                "            k = SM[stage_of(SB, a)] if SB.shape[0] else 0",
                f"            v = np.int64(rr) + value{pid}(table(W, k), a)",
                "            if v > best:", "                best = v",
                "    return 0.0 if best == -1e300 else best"]
        # the mean over a chance node's spawns of their greedy leaf values, software-pipelined: the next
        # spawn's afterstate indices are written and prefetched before the previous spawn's are summed;
        # only for a preset compiled as its own (its layout marker names it: nt_spawn_mean_staged)
        if pid in _MARKER_DTYPES:
            out += [
                "", "", '@njit(cache=True, inline="always")', f"def _spawn_leaf{pid}(W, buf, c):",
                f"    o = c * {4 * F}", f"    ro = {8 * F} + c * 4", "    best = -1e300", "    for d in range(4):",
                "        r = buf[ro + d]", "        if r != _ILLEGAL:",
                f"            v = np.int64(r) + value_at{pid}(table(W, buf[ro + 8 + d]), buf, o + d * {F})",
                "            if v > best:", "                best = v",
                "    return 0.0 if best == -1e300 else best",
                "", "", "@njit(cache=True)", f"def spawn_mean{pid}(W, SB, SM, tbl, c, buf):",
                "    n = 0", "    s = 0.0", "    cur = 0", "    pending = False", "    pw = 0.0",
                "    for i in range(16):", "        sh = np.uint64(4 * i)", "        if ((c >> sh) & _U15) != 0:",
                "            continue", "        n += 1", "        for e in range(1, 3):",
                "            b = c | (np.uint64(e) << sh)", f"            o = cur * {4 * F}", f"            ro = {8 * F} + cur * 4"] + [
                "        " + ln for ln in moves] + [
                "                if a == b:", "                    buf[ro + d] = _ILLEGAL", "                    continue",
                "                k = SM[stage_of(SB, a)] if SB.shape[0] else 0", "                buf[ro + 8 + d] = k",
                "                buf[ro + d] = np.uint64(rr)",
                f"                indices_prefetch{pid}(table(W, k), a, buf, o + d * {F})",
                "            if pending:", f"                s += pw * _spawn_leaf{pid}(W, buf, 1 - cur)",
                "            pw = P_TWO if e == 1 else 1.0 - P_TWO", "            pending = True", "            cur = 1 - cur",
                f"    s += pw * _spawn_leaf{pid}(W, buf, 1 - cur)", "    return s / n"]
        out += ["", "", "@njit(cache=True, nogil=True)",
                f"def td0_{pid}(W, L, tbl, n, seed, alpha, scores, lengths, maxexp):"]
        out += ["    " + ln if ln else "" for ln in _TD0_TEMPLATE.format(pid=pid, F=F).splitlines()]
        out.append("")
    return "\n".join(out) + "\n"


from games.g2048 import _preset_kernels as _pk  # noqa: E402


@njit(cache=True, inline="always")
def _sum_generic(W, L, s):
    src, mask, dst, nr, of = L[0], L[1], L[2], L[3], L[4]
    v = 0.0
    for p in range(nr.shape[0]):
        idx = 0
        for r in range(nr[p]):
            idx |= np.int64((s >> src[p, r]) & mask[p, r]) << dst[p, r]
        v += W[of[p] + idx]
    return v


@njit(cache=True, inline="always")
def _idx_generic(L, s, out, k, o):
    src, mask, dst, nr, of = L[0], L[1], L[2], L[3], L[4]
    P = nr.shape[0]
    for p in range(P):
        idx = 0
        for r in range(nr[p]):
            idx |= np.int64((s >> src[p, r]) & mask[p, r]) << dst[p, r]
        out[o + k * P + p] = of[p] + idx


@njit(cache=True)
def _value_generic(W, L, b):
    h = mirror_cols(b)
    v = mirror_rows(b)
    hv = mirror_rows(h)
    return ((_sum_generic(W, L, b) + _sum_generic(W, L, h)) + (_sum_generic(W, L, v) + _sum_generic(W, L, hv))
            + ((_sum_generic(W, L, transpose(b)) + _sum_generic(W, L, transpose(h)))
               + (_sum_generic(W, L, transpose(v)) + _sum_generic(W, L, transpose(hv)))))


@njit(cache=True)
def _indices_generic(L, b, out, o):
    h = mirror_cols(b)
    v = mirror_rows(b)
    hv = mirror_rows(h)
    _idx_generic(L, b, out, 0, o)
    _idx_generic(L, h, out, 1, o)
    _idx_generic(L, v, out, 2, o)
    _idx_generic(L, hv, out, 3, o)
    _idx_generic(L, transpose(b), out, 4, o)
    _idx_generic(L, transpose(h), out, 5, o)
    _idx_generic(L, transpose(v), out, 6, o)
    _idx_generic(L, transpose(hv), out, 7, o)


@njit(cache=True, inline="always")
def nt_value(W, L, b):
    """V(b): the sum over the 8 symmetric images of ``b`` and every pattern (L: the net's layout)."""
    pid = preset_id(L)
    if pid == 1:
        return _pk.value1(W, b)
    if pid == 2:
        return _pk.value2(W, b)
    if pid == 3:
        return _pk.value3(W, b)
    if pid == 4:
        return _pk.value4(W, b)
    return _value_generic(W, L, b)


@njit(cache=True, inline="always")
def nt_indices_at(L, b, out, o):
    """Flat weight indices of the 8*P active features of ``b`` into ``out[o:o + 8*P]`` (image k, pattern p
    at ``o + k*P + p``)."""
    pid = preset_id(L)
    if pid == 1:
        _pk.indices1(b, out, o)
    elif pid == 2:
        _pk.indices2(b, out, o)
    elif pid == 3:
        _pk.indices3(b, out, o)
    elif pid == 4:
        _pk.indices4(b, out, o)
    else:
        _indices_generic(L, b, out, o)


@njit(cache=True, inline="always")
def nt_indices(L, b, out):
    """Flat weight indices of the 8*P active features of ``b`` into ``out`` (image k, pattern p at k*P+p)."""
    nt_indices_at(L, b, out, 0)


@njit(cache=True, inline="always")
def nt_value_at(W, idx, o, P):
    """V from the 8*P indices at ``idx[o:]`` (as ``nt_indices_at`` wrote them), summed in exactly the order
    ``nt_value`` uses — per image in pattern order, then a fixed tree over the 8 images — so the two
    agree to the last bit."""
    s0 = 0.0
    s1 = 0.0
    s2 = 0.0
    s3 = 0.0
    s4 = 0.0
    s5 = 0.0
    s6 = 0.0
    s7 = 0.0
    for p in range(P):
        s0 += W[idx[o + p]]
        s1 += W[idx[o + P + p]]
        s2 += W[idx[o + 2 * P + p]]
        s3 += W[idx[o + 3 * P + p]]
        s4 += W[idx[o + 4 * P + p]]
        s5 += W[idx[o + 5 * P + p]]
        s6 += W[idx[o + 6 * P + p]]
        s7 += W[idx[o + 7 * P + p]]
    return ((s0 + s1) + (s2 + s3)) + ((s4 + s5) + (s6 + s7))




@njit(cache=True, inline="always")
def nt_update(W, L, b, step, idx):
    """Add ``step`` (already divided by the number of features) to every active weight (idx: scratch)."""
    nt_indices(L, b, idx)
    s32 = np.float32(step)
    for f in range(idx.shape[0]):
        W[idx[f]] += s32


@njit(cache=True, inline="always")
def _sum_at(W, L, buf, o):
    """``nt_value`` of the features whose indices ``nt_indices_at`` wrote at ``buf[o:]`` (the presets'
    unrolled sums, else ``nt_value_at``): the same value, bit for bit."""
    pid = preset_id(L)
    if pid == 1:
        return _pk.value_at1(W, buf, o)
    if pid == 2:
        return _pk.value_at2(W, buf, o)
    if pid == 3:
        return _pk.value_at3(W, buf, o)
    if pid == 4:
        return _pk.value_at4(W, buf, o)
    return nt_value_at(W, buf, o, L[3].shape[0])


_ONE_STAGE = np.zeros(0, np.int64)     # a one-stage net seen as a staged one: no boundaries ...
_ONE_TABLE = np.zeros(1, np.int64)     # ... and every stage on table 0


@njit(cache=True, inline="always")
def nt_best_move(W, L, tbl, b, buf, values):
    """The greedy decision at board ``b``: ``values[d]`` = r + V(afterstate) of move d (-inf if illegal),
    returns (best move or -1, its value, its afterstate, its reward; ``b`` and 0 if there is no move), ties
    to the lowest move id. Every legal afterstate's feature indices are computed and their weights
    prefetched before any is summed, so the cache misses of the four afterstates overlap instead of
    following one another (``buf``: 32*P + 12 uint64 scratch). The same values, bit for bit, as
    ``r + nt_value(W, L, a)``. A game loop plays the returned afterstate: moving the board again put the
    move table's lookups on the path from one decision to the next (a greedy run 1.3x slower).
    (``nt_best_move_staged`` with one table.)"""
    return nt_best_move_staged(W, L, _ONE_STAGE, _ONE_TABLE, tbl, b, buf, values)


@njit(cache=True)
def value_batch(W, L, boards):
    out = np.empty(boards.shape[0], np.float64)
    for j in range(boards.shape[0]):
        out[j] = nt_value(W, L, boards[j])
    return out


@njit(cache=True)
def update_batch(W, L, boards, steps):
    idx = np.empty(8 * L[3].shape[0], np.int64)
    for j in range(boards.shape[0]):
        nt_update(W, L, boards[j], steps[j], idx)


@njit(cache=True)
def indices_batch(L, boards):
    out = np.empty((boards.shape[0], 8 * L[3].shape[0]), np.int64)
    for j in range(boards.shape[0]):
        nt_indices(L, boards[j], out[j])
    return out


# ---------------------------------------------------------------------------------------------
# multi-stage nets: one full set of tables per stage, W of shape (tables, size)
# ---------------------------------------------------------------------------------------------
@njit(cache=True, inline="always")
def nt_value_staged(W, L, SB, SM, b):
    """V(b) on its stage's tables: ``W[SM[stage]]`` (``SM`` maps a stage whose tables were never
    promoted to the last stage that has its own, which is what promotion would copy)."""
    return nt_value(W[SM[stage_of(SB, b)]], L, b)


@njit(cache=True)
def _best_move_generic(W, L, SB, SM, tbl, b, buf, values):
    """``nt_best_move_staged`` for any patterns (the array-driven kernels)."""
    F = 8 * L[3].shape[0]
    for d in range(4):
        a, r = move(b, d, tbl)
        if a == b:
            values[d] = -np.inf
            continue
        values[d] = r
        buf[4 * F + 4 + d] = a                      # kept for the caller: the chosen move's afterstate
        buf[4 * F + 8 + d] = np.uint64(r)           # and reward
        t = SM[stage_of(SB, a)]
        buf[4 * F + d] = t                          # the afterstate's table, after the indices
        nt_indices_at(L, a, buf, d * F)
        Wt = table(W, t)
        for f in range(F):
            prefetch(Wt, buf[d * F + f])
    best = -1
    best_v = -np.inf
    for d in range(4):
        if values[d] != -np.inf:
            values[d] = values[d] + _sum_at(table(W, buf[4 * F + d]), L, buf, d * F)
            if values[d] > best_v:
                best_v = values[d]
                best = d
    if best < 0:
        return best, best_v, b, np.int64(0)
    return best, best_v, buf[4 * F + 4 + best], np.int64(buf[4 * F + 8 + best])


@njit(cache=True, inline="always")
def nt_best_move_staged(W, L, SB, SM, tbl, b, buf, values):
    """``nt_best_move`` on a multi-stage net (``W`` of shape (tables, size); a one-stage net's flat ``W`` with
    no boundaries is the same decision): each afterstate valued on its own stage's table (``buf``: 32*P + 12
    uint64 scratch). A preset runs its own kernel (``_preset_kernels.best_move<id>``, its shifts
    and sizes constants): deciding on the preset inside the loop instead halves the speed."""
    pid = preset_id(L)
    if pid == 1:
        return _pk.best_move1(W, SB, SM, tbl, b, buf, values)
    if pid == 2:
        return _pk.best_move2(W, SB, SM, tbl, b, buf, values)
    if pid == 3:
        return _pk.best_move3(W, SB, SM, tbl, b, buf, values)
    if pid == 4:
        return _pk.best_move4(W, SB, SM, tbl, b, buf, values)
    return _best_move_generic(W, L, SB, SM, tbl, b, buf, values)


@njit(cache=True)
def _leaf_value_generic(W, L, SB, SM, tbl, b):
    best = -1e300
    for d in range(4):
        a, r = move(b, d, tbl)
        if a != b:
            v = r + nt_value(table(W, SM[stage_of(SB, a)]), L, a)
            if v > best:
                best = v
    return 0.0 if best == -1e300 else best


@njit(cache=True, inline="always")
def nt_leaf_value_staged(W, L, SB, SM, tbl, b):
    """A search leaf: the greedy value ``max_m r(m) + V(afterstate_m)`` of decision board ``b`` (0.0 if
    it has no move), each afterstate on its stage's table; a preset runs its own kernel
    (``_preset_kernels.leaf_value<id>``)."""
    pid = preset_id(L)
    if pid == 1:
        return _pk.leaf_value1(W, SB, SM, tbl, b)
    if pid == 2:
        return _pk.leaf_value2(W, SB, SM, tbl, b)
    if pid == 3:
        return _pk.leaf_value3(W, SB, SM, tbl, b)
    if pid == 4:
        return _pk.leaf_value4(W, SB, SM, tbl, b)
    return _leaf_value_generic(W, L, SB, SM, tbl, b)


@njit(cache=True)
def _spawn_mean_generic(W, L, SB, SM, tbl, c):
    n = 0
    s = 0.0
    for i in range(16):
        sh = np.uint64(4 * i)
        if ((c >> sh) & np.uint64(15)) == 0:
            n += 1
            s += P_TWO * nt_leaf_value_staged(W, L, SB, SM, tbl, c | (np.uint64(1) << sh))
            s += (1.0 - P_TWO) * nt_leaf_value_staged(W, L, SB, SM, tbl, c | (np.uint64(2) << sh))
    return s / n


def nt_spawn_mean_staged(W, L, SB, SM, tbl, c, buf):
    """The expectimax's last chance node: the mean over the spawns of afterstate ``c`` (each empty cell,
    a 2 with probability P_TWO, else a 4) of their greedy leaf values (``nt_leaf_value_staged``), summed
    in that order. A net compiled as its preset (4x6patt: its layout's marker names it) runs
    ``_preset_kernels.spawn_mean<id>``, which writes and prefetches the next spawn's afterstate indices
    before it sums the previous one's (``buf``: 64 P + 16 uint64 scratch): the same values to the last bit,
    a 2-ply search about 1.3x faster than valuing the leaves one by one. The generic compiled path values
    them one by one (choosing among the preset kernels at run time would compile all four into it, which
    cost the warm-up minutes). Inside numba kernels only."""
    raise NotImplementedError("nt_spawn_mean_staged runs only inside numba kernels")


@overload(nt_spawn_mean_staged, inline="always")
def _nt_spawn_mean_staged(W, L, SB, SM, tbl, c, buf):
    pid = _MARKER_IDS.get(L[5].dtype)
    kernel = getattr(_pk, f"spawn_mean{pid}", None) if pid else None
    if kernel is None:
        return lambda W, L, SB, SM, tbl, c, buf: _spawn_mean_generic(W, L, SB, SM, tbl, c)
    return lambda W, L, SB, SM, tbl, c, buf: kernel(W, SB, SM, tbl, c, buf)


@njit(cache=True, inline="always")
def nt_spawn_mean(W, L, tbl, c, buf):
    """``nt_spawn_mean_staged`` on a one-stage net."""
    return nt_spawn_mean_staged(W, L, _ONE_STAGE, _ONE_TABLE, tbl, c, buf)


@njit(cache=True, inline="always")
def nt_leaf_value(W, L, tbl, b):
    """``nt_leaf_value_staged`` on a one-stage net."""
    return nt_leaf_value_staged(W, L, _ONE_STAGE, _ONE_TABLE, tbl, b)


@njit(cache=True)
def value_batch_staged(W, L, SB, SM, boards):
    out = np.empty(boards.shape[0], np.float64)
    for j in range(boards.shape[0]):
        out[j] = nt_value_staged(W, L, SB, SM, boards[j])
    return out


def stage_map(ready: np.ndarray) -> np.ndarray:
    """Stage -> table: the last stage at or below it whose tables exist (``ready`` is a prefix of ones)."""
    out = np.zeros(ready.shape[0], np.int64)
    top = 0
    for s in range(ready.shape[0]):
        if ready[s]:
            top = s
        out[s] = top
    return out


class NTupleNet:
    """Patterns plus the float32 weights: one flat array (all tables concatenated), or with ``stages``
    (the tiles that start a new stage, ``parse_stages``) one such array per stage, shape ``(R, size)``.

    A multi-stage net holds the tables of its first ``R`` stages (the ones learning has promoted so far;
    ``stage_ready`` marks them); a board of a later stage is valued with the last table there is, which
    is exactly what promotion would copy into its own."""

    def __init__(self, patterns="4x6patt", weights: np.ndarray | None = None, *, generic: bool = False,
                 stages=()):
        self.stages = parse_stages(stages)
        self.patterns = parse_patterns(patterns)
        src, mask, dst, nruns, offsets, self.size = expand(self.patterns)
        # generic=True forces the array-driven kernels even for a preset (tests compare the two)
        pid = 0 if generic else PRESET_IDS.get(feature_name(self.patterns)[7:-3], 0)
        self._layout = (src, mask, dst, nruns, offsets, preset_marker(pid))
        self.num_features = 8 * len(self.patterns)
        if self.stages:
            S = len(self.stages) + 1
            ready = 1 if weights is None else np.shape(weights)[0]   # a fresh net: stage 0 only
            if weights is None:
                weights = np.zeros((S, self.size), np.float32)
            weights = np.ascontiguousarray(weights, dtype=np.float32)
            if weights.ndim != 2 or not 1 <= weights.shape[0] <= S or weights.shape[1] != self.size:
                raise TdplayError(f"n-tuple weights have shape {weights.shape}, {S} stages of these patterns "
                                  f"need (1..{S}, {self.size})")
            self.stage_exps = np.array([t.bit_length() - 1 for t in self.stages], np.int64)
            self.stage_ready = np.zeros(S, np.uint8)
            self.stage_ready[:ready] = 1
        else:
            if weights is None:
                weights = np.zeros(self.size, np.float32)
            weights = np.ascontiguousarray(weights, dtype=np.float32)
            if weights.shape != (self.size,):
                raise TdplayError(f"n-tuple weights have shape {weights.shape}, patterns need ({self.size},)")
        self.weights = weights

    @property
    def num_stages(self) -> int:
        return len(self.stages) + 1

    def stage_args(self) -> tuple[np.ndarray, np.ndarray]:
        """(boundary exponents, stage -> table) for the staged kernels, as the net stands now."""
        return self.stage_exps, stage_map(self.stage_ready)

    def stage(self, board: int) -> int:
        """The stage of ``board`` (0 for a one-stage net)."""
        if not self.stages:
            return 0
        return int(stage_of(self.stage_exps, np.uint64(board)))

    @property
    def feature_name(self) -> str:
        return feature_name(self.patterns)

    @property
    def pattern_string(self) -> str:
        return pattern_string(self.patterns)

    def layout(self):
        """The tuple ``L`` every kernel takes after the weights: (src, mask, dst, nruns, offsets, preset id)."""
        return self._layout

    def kernel_args(self):
        return self.weights, self._layout

    def general(self) -> NTupleNetwork:
        """The same network as an ``engine.ntuple.NTupleNetwork`` over the 16 exponent cells
        (``unpack_cells``), sharing this net's weight array: the same tables, offsets and feature order
        (image k, pattern p at k*P + p), so the general kernels and these give the same indices."""
        if self.stages:
            raise TdplayError("a multi-stage 2048 net has no single general n-tuple network")
        from engine.ntuple import NTupleNetwork, square_symmetries
        return NTupleNetwork(16, 16, self.patterns, square_symmetries(4), weights=self.weights)

    def value(self, board: int) -> float:
        return float(self.values(np.array([board], np.uint64))[0])

    def values(self, boards) -> np.ndarray:
        if self.stages:
            return value_batch_staged(self.weights, self._layout, *self.stage_args(), np.asarray(boards, np.uint64))
        return value_batch(self.weights, self._layout, np.asarray(boards, np.uint64))

    def update(self, board: int, delta: float, alpha: float) -> None:
        """Move V(board) by ``alpha * delta`` split over the active weights."""
        if self.stages:
            raise TdplayError("update a multi-stage 2048 net through its learner (stages are promoted there)")
        update_batch(self.weights, self._layout, np.array([board], np.uint64),
                     np.array([alpha * delta / self.num_features], np.float64))

    def indices(self, board: int) -> np.ndarray:
        """The kernel's flat weight indices of the active features."""
        return indices_batch(self._layout, np.array([board], np.uint64))[0]

    def reference_indices(self, board: int) -> list[int]:
        """Pure-Python active features: every pattern read through each of the 8 cell maps."""
        out = []
        base = 0
        for p in self.patterns:
            for m in symmetries():
                idx = 0
                for i, c in enumerate(p):
                    idx |= ((board >> (4 * m[c])) & 15) << (4 * i)
                out.append(base + idx)
            base += 16 ** len(p)
        return out
