"""Checkers TD(λ) / TD-Leaf(λ) self-play learner, in numba (``tdplay train checkers``).

Net: ``checkers32_v1`` (134 inputs, side to move's view) -> H tanh -> 1 tanh, the value for the side
to move in [-1, 1]; exactly the numba MLP the alpha-beta search evaluates (``search.net_forward``),
on one flat float32 array (torch layout ``W0 (H, 134), b0, W1 (1, H), b1``) that the search reads
directly, so the searching players always use the current weights.

Self-play: each game starts from a random three-move opening of ``games/checkers/data/openings_3ply.txt``
(the balanced subset, |stored score| <= ``max_abs_score``: 246 of the 302, a wider set than the ACF
deck that matches use), then ``random_plies`` uniformly random
plies; after that both sides play the move of a depth-``depth`` alpha-beta (captures searched to
quiescence) on the current net. Games end by the WCDF rules (no move, 40-move rule, threefold
repetition) or as a draw after ``max_plies`` plies. A whole game is one numba call.

Update (end of each game, as KnightCap's TD-Leaf(λ), Baxter, Tridgell & Weaver 1998): with
``u_t`` the player-0 value of step t and ``u_T`` the result (+1 Black win, 0 draw, -1 White win),

    d_t = u_{t+1} - u_t,      w <- w + α Σ_t (Σ_{j>=t} λ^{j-t} d_j) ∇u_t

(offline TD(λ): the weights are fixed during a game). The net is side-to-move view, so the
player-0 value of a position with side to move p is ``u = ±V`` (+ for Black): the sign flips every
ply, which is what makes TD on a side-to-move net correct (the target is negated when the side
changes). What ``u_t`` is evaluated on:

- ``td_leaf=False`` (TD(λ)): the afterstate of the move played (non-terminal ones).
- ``td_leaf=True`` (TD-Leaf(λ), the default): the leaf of the principal variation of the search
  that chose the move. Where the PV leaf's net value does not reproduce the search value (a forced
  win, a draw by rule inside the PV, a PV cut short by a transposition-table hit) the search value
  is used as a constant ``u_t`` with no gradient at that step.

Step size: ``alpha * 0.5 ** (games / alpha_halflife)`` (defaults 0.002 and 10,000 games).
``init="material"`` (default) starts the net as a monotone function of the hand-written evaluation
(``search.evaluate_material``): hidden unit 0 holds its piece-square weights / 400 and the output
weight 2.5 on it, the other hidden units small random; so self-play starts at heuristic strength and
TD improves on it. ``init="random"`` starts from small random weights.

Pattern evaluation (``--set eval=ntuple``): the same self-play games, searches and leaves learn the
n-tuple network of ``games.checkers.patterns`` instead (``v = tanh(S)``, S the sum of the active
weights, in the same side-to-move view). The steps record the leaf's 32 cells instead of its MLP
features, and ``pattern_td_update`` applies the same offline TD(λ) rule: the λ-weighted errors come
from ``lambda_errors`` (the MLP update's, ``training.td_core.lambda_weighted_errors``'s rule; games
do not import ``training``, so both are tested equal to td_core's offline TD(λ)), and each active weight of step t moves by
``alpha / F * G_t * sgn_t * (1 - v_t**2)``, the gradient of ``u_t = sgn_t tanh(S_t)`` split over the F
features. ``init="material"`` writes the hand-written evaluation into the tables
(``pattern_material_weights``: the sum is exactly ``evaluate_material / 250``), so the first games
search as the material evaluation does and TD starts from heuristic strength; ``init="zero"`` starts
from empty tables (every position worth 0). The model file is an ``engine.ntuple`` archive
(``model.npz``, encoder ``checkers_cells5_v1``), played by ``alphabeta:...,eval=ntuple:model=PATH``.

``numba_td_update`` is tested equal to torch autograd on the same weights
(``tests/test_checkers_learner.py``). Determinism: game i of ``play_episodes(n, seed)`` takes its
opening and its numba RNG seed from ``np.random.default_rng(seed)``; everything else is a pure
function of the weights, so resume from a chunk boundary reproduces the run exactly.
"""
from __future__ import annotations

from typing import Any

import numpy as np
from numba import njit

from engine.game import TdplayError
from engine.learner import EpisodeStats
from games.checkers.kernels import CAP, gen_moves
from games.checkers.model import net_from_torch  # noqa: F401  (here for older imports)
from engine.ntuple import NTupleNetwork, nt_add_batch, nt_value, parse_tuples, save_network, tuples_text
from games.checkers import patterns
from games.checkers.patterns import PatternEval, cells_into, unpack_layout
from games.checkers.search import (BACK_B, BACK_W, CENTRE, MATE, MAXPLY, NET_SCALE, NFEAT, Net, encode_into,
                                   net_forward, search_kernel, zobrist)

ENCODER = "checkers32_v1"


# ---- numba kernels --------------------------------------------------------------------------
@njit(cache=True)
def _record(eval_mode, b, w, k, t, quiet, quiet_limit, X, C, n):
    """Write the learned-on position of step n: its MLP features into X[n] (eval mode 1) or its 32
    pattern cells into C[n] (eval mode 2)."""
    if eval_mode == 2:
        cells_into(b, w, k, t, C[n])
    else:
        encode_into(b, w, k, t, quiet, quiet_limit, X[n])


@njit(cache=True)
def selfplay_game(params, sizes, depth, b, w, k, t, quiet, hist0, rules_wcdf, random_plies, seed,
                  max_plies, td_leaf, tt_key, tt_val, tt_depth, tt_flag, tt_move, killers, history,
                  X, sgn, ufix, eval_mode, C):
    """Play one self-play game from (b, w, k, t, quiet) with history ``hist0`` (zobrist hashes since
    the last irreversible move, current last) on evaluation ``eval_mode`` (1 the MLP, 2 the pattern
    network; ``params``/``sizes`` as the search takes them). Writes the learned-on steps into ``X``
    (MLP features) or ``C`` (pattern cells), ``sgn`` (+1/-1: u_t = sgn * V(step t); 0: u_t = ufix[t],
    no gradient).

    Returns (steps, result for player 0, plies, reason, mismatches, nodes); reason 0 = no legal
    move, 1 = draw clock, 2 = threefold repetition, 3 = max_plies."""
    np.random.seed(seed)
    quiet_limit = 80 if rules_wcdf else 40
    nh0 = hist0.shape[0]
    hist = np.empty(max_plies + nh0 + 4, np.int64)
    hist[:nh0] = hist0
    nh = nh0
    MB = np.empty(CAP, np.int64)
    MW = np.empty(CAP, np.int64)
    MK = np.empty(CAP, np.int64)
    dpaths = np.empty((1, 1), np.int64)
    dlen = np.empty(1, np.int64)
    pv = np.zeros((MAXPLY + 2, 3), np.int64)
    buf = np.zeros((2, max(sizes.max() if eval_mode == 1 else 1, NFEAT)), np.float32)
    layout = unpack_layout(eval_mode, sizes)
    n = 0
    plies = 0
    mism = 0
    nodes_total = np.int64(0)
    pending = False            # afterstate mode: the current position is the last move's afterstate
    result = 0.0
    reason = 0
    while True:
        cnt = gen_moves(b, w, k, t, MB, MW, MK, dpaths, dlen, 0, False, True)
        if (not rules_wcdf) and quiet >= quiet_limit:
            reason = 1
            break
        if cnt == 0:
            result = -1.0 if t == 0 else 1.0
            reason = 0
            break
        if rules_wcdf:
            if quiet >= quiet_limit:
                reason = 1
                break
            h = hist[nh - 1]
            c = 0
            for j in range(nh):
                if hist[j] == h:
                    c += 1
            if c >= 3:
                reason = 2
                break
        if pending:                               # the afterstate is not terminal: learn on it
            _record(eval_mode, b, w, k, t, quiet, quiet_limit, X, C, n)
            sgn[n] = 1.0 if t == 0 else -1.0
            ufix[n] = 0.0
            n += 1
            pending = False
        if plies >= max_plies:
            reason = 3
            break
        if plies < random_plies:
            idx = np.random.randint(cnt)
        else:
            killers[:] = 0
            if rules_wcdf:
                rh = hist[:nh]
            else:
                rh = hist[nh - 1:nh]
            idx, val, nodes, dd, pvl = search_kernel(b, w, k, t, quiet, rh, rules_wcdf, depth, 0, 0.0, eval_mode,
                                                     params, sizes, tt_key, tt_val, tt_depth, tt_flag,
                                                     tt_move, killers, history, pv)
            nodes_total += nodes
            if not td_leaf:
                pending = True
            else:
                side0 = 1.0 if t == 0 else -1.0          # player-0 sign of the root mover's view
                if val > MATE - 1000 or val < -MATE + 1000 or pvl == 0:
                    ufix[n] = side0 * (1.0 if val > 0 else -1.0) if pvl > 0 else side0 * val / NET_SCALE
                    sgn[n] = 0.0
                    n += 1
                else:
                    q = quiet
                    pb, pw, pk = b, w, k
                    ct = t
                    for j in range(pvl):
                        xb, xw, xk = pv[j, 0], pv[j, 1], pv[j, 2]
                        if ct == 0:
                            cap = pw != xw
                            man = ((pb & ~pk) & ~xb) != 0
                        else:
                            cap = pb != xb
                            man = ((pw & ~pk) & ~xw) != 0
                        if cap or (rules_wcdf and man):
                            q = 0
                        else:
                            q += 1
                        pb, pw, pk = xb, xw, xk
                        ct = 1 - ct
                    _record(eval_mode, pb, pw, pk, ct, q, quiet_limit, X, C, n)
                    if eval_mode == 2:
                        v = np.tanh(nt_value(params, layout, C[n]))
                    else:
                        v = net_forward(X[n], params, sizes, buf)
                    vroot = v if ct == t else -v
                    if abs(np.round(vroot * NET_SCALE) - val) > 1.0:
                        mism += 1
                        ufix[n] = side0 * val / NET_SCALE
                        sgn[n] = 0.0
                    else:
                        sgn[n] = 1.0 if ct == 0 else -1.0
                        ufix[n] = 0.0
                    n += 1
        nb, nw, nk = MB[idx], MW[idx], MK[idx]
        if t == 0:
            cap = w != nw
            man = ((b & ~k) & ~nb) != 0
        else:
            cap = b != nb
            man = ((w & ~k) & ~nw) != 0
        if rules_wcdf:
            if cap or man:
                quiet = 0
                nh = 0
            else:
                quiet += 1
        else:
            quiet = 0 if cap else quiet + 1
            nh = 0
        b, w, k, t = nb, nw, nk, 1 - t
        hist[nh] = zobrist(b, w, k, t)
        nh += 1
        plies += 1
    return n, result, plies, reason, mism, nodes_total


@njit(cache=True)
def lambda_errors(u, lam, out):
    """``out[t] = Σ_{j>=t} λ^{j-t} (u[j+1] - u[j])`` for the n = len(u) - 1 steps, backwards as
    ``out[t] = d_t + λ out[t+1]``; returns Σ |d_t|. The rule of ``training.td_core.lambda_weighted_errors``
    (games do not import ``training``: both updates here are tested equal to td_core's offline TD(λ))."""
    n = u.shape[0] - 1
    acc = 0.0
    tot = 0.0
    for t in range(n - 1, -1, -1):
        d = u[t + 1] - u[t]
        tot += abs(d)
        acc = d + lam * acc
        out[t] = acc
    return tot


@njit(cache=True)
def numba_td_update(params, sizes, X, sgn, ufix, n, result, lam, alpha):
    """Offline TD(λ) on a 1-hidden-layer tanh/tanh net stored flat (W0, b0, W1, b1): see the module
    docstring. Updates ``params`` in place; returns the sum of |d_t| over the n steps."""
    D = sizes[0]
    H = sizes[1]
    ob0 = H * D
    ow1 = ob0 + H
    ob1 = ow1 + H
    hs = np.zeros((max(n, 1), H), np.float64)
    vs = np.zeros(max(n, 1), np.float64)
    u = np.zeros(n + 1, np.float64)
    for s in range(n):
        if sgn[s] == 0.0:
            u[s] = ufix[s]
            continue
        x = X[s]
        acc2 = np.float64(params[ob1])
        for j in range(H):
            acc = np.float64(params[ob0 + j])
            row = j * D
            for i in range(D):
                xi = x[i]
                if xi != 0.0:
                    acc += params[row + i] * xi
            hj = np.tanh(acc)
            hs[s, j] = hj
            acc2 += params[ow1 + j] * hj
        vs[s] = np.tanh(acc2)
        u[s] = sgn[s] * vs[s]
    u[n] = result
    grad = np.zeros(params.shape[0], np.float64)
    coeff = np.zeros(max(n, 1), np.float64)
    tot = lambda_errors(u, lam, coeff)
    for s in range(n - 1, -1, -1):
        G = coeff[s]
        if sgn[s] == 0.0 or G == 0.0:
            continue
        c = G * sgn[s] * (1.0 - vs[s] * vs[s])
        grad[ob1] += c
        x = X[s]
        for j in range(H):
            hj = hs[s, j]
            grad[ow1 + j] += c * hj
            dh = c * params[ow1 + j] * (1.0 - hj * hj)
            grad[ob0 + j] += dh
            row = j * D
            for i in range(D):
                xi = x[i]
                if xi != 0.0:
                    grad[row + i] += dh * xi
    for p in range(params.shape[0]):
        params[p] += alpha * grad[p]
    return tot


@njit(cache=True)
def pattern_td_update(params, sizes, C, sgn, ufix, n, result, lam, alpha):
    """Offline TD(λ) on the pattern network (``v = tanh(S)``, S the sum of the F active weights): with
    u_t = sgn_t v_t (or ufix[t] where sgn_t = 0) and u_n = result, the λ-weighted errors G_t
    (``lambda_errors``, as in the MLP's update) give every active weight of step t the step
    ``alpha / F * G_t * sgn_t * (1 - v_t**2)`` (the gradient of u_t, split over the F features as
    ``engine.ntuple`` steps are; added in float32, step by step, by ``engine.ntuple.nt_add_batch``).
    The values are all read before the first step (weights fixed during the game). Returns Σ |d_t|."""
    L = unpack_layout(2, sizes)
    F = L[0].shape[0]
    u = np.zeros(n + 1, np.float64)
    vs = np.zeros(max(n, 1), np.float64)
    for s in range(n):
        if sgn[s] == 0.0:
            u[s] = ufix[s]
        else:
            vs[s] = np.tanh(nt_value(params, L, C[s]))
            u[s] = sgn[s] * vs[s]
    u[n] = result
    coeff = np.zeros(max(n, 1), np.float64)
    tot = lambda_errors(u, lam, coeff)
    steps = np.zeros(max(n, 1), np.float64)
    for s in range(n):
        if sgn[s] != 0.0:
            steps[s] = alpha / F * coeff[s] * sgn[s] * (1.0 - vs[s] * vs[s])
    nt_add_batch(params, L, C[:n], steps[:n])
    return tot


# ---- weights ----------------------------------------------------------------------------------
def material_coefficients() -> np.ndarray:
    """The linear weights on checkers32_v1 features that reproduce ``search.evaluate_material``."""
    c = np.zeros(NFEAT, np.float64)
    for i in range(32):
        bit = 1 << i
        centre = 5 if CENTRE & bit else 0
        c[i] = 100 + (8 if BACK_B & bit else 0) + centre + 2 * (i >> 2)
        c[32 + i] = 150 + centre
        c[64 + i] = -(100 + (8 if BACK_W & bit else 0) + centre + 2 * (7 - (i >> 2)))
        c[96 + i] = -(150 + centre)
    return c


PATTERN_SCALE = 250.0       # the pattern network's material start: v = tanh(material / PATTERN_SCALE)


def pattern_material_weights(tuples: list[list[int]] | None = None, scale: float = PATTERN_SCALE) -> NTupleNetwork:
    """A pattern network whose active weights sum to ``evaluate_material / scale`` on every position.

    The hand-written evaluation is linear in the cells (``material_coefficients``: one coefficient per
    cell and value in the side-to-move view), so each cell's term is written into the table of the
    first tuple that holds the cell (every cell is in some tuple); then ``tanh`` of the sum is a
    monotone function of the material score and the first self-play games search as the material
    evaluation does (up to ties made by rounding to 1/1000). A cell no tuple holds is refused."""
    tuples = patterns.DEFAULT_TUPLES if tuples is None else tuples
    net = NTupleNetwork(patterns.N_CELLS, patterns.N_VALUES, tuples)
    c = material_coefficients() / scale
    coef = np.zeros((patterns.N_CELLS, patterns.N_VALUES))    # value 1..4 = own man, own king, opp man, opp king
    for v in range(1, 5):
        coef[:, v] = c[32 * (v - 1):32 * v]
    owner = {}
    for p, tup in enumerate(net.tuples):
        for cell in tup:
            owner.setdefault(cell, p)
    if len(owner) != patterns.N_CELLS:
        raise TdplayError("checkers patterns: the tuples must cover all 32 cells for the material start")
    nv = patterns.N_VALUES
    for p, (tup, base) in enumerate(zip(net.tuples, net.offsets)):
        idx = np.arange(nv ** len(tup))
        table = np.zeros(idx.shape[0])
        for i, cell in enumerate(tup):
            if owner[cell] == p:
                table += coef[cell][(idx // nv ** i) % nv]
        net.weights[base:base + idx.shape[0]] = table.astype(np.float32)
    return net


def initial_weights(hidden: int, init: str, seed: int) -> list[np.ndarray]:
    rng = np.random.default_rng(seed)
    W0 = rng.normal(0.0, 0.5 / np.sqrt(NFEAT), (hidden, NFEAT))
    b0 = np.zeros(hidden)
    W1 = rng.normal(0.0, 0.05, (1, hidden))
    b1 = np.zeros(1)
    if init == "material":
        W0[0] = material_coefficients() / 400.0
        W1[0, 0] = 2.5
    elif init != "random":
        raise TdplayError(f"checkers learner: init must be 'material' or 'random', got {init!r}")
    return [a.astype(np.float32) for a in (W0, b0, W1, b1)]


def _mlp_weights(path: str, hidden: int) -> list[np.ndarray]:
    """[W0, b0, W1, b1] of a checkers 134-H-1 model file (``start_from`` with eval=mlp)."""
    from engine.value import load_model
    net, _ = load_model(path, game="checkers", encoder=ENCODER)
    weights = [a for layer in net.layers for a in (layer.weight.detach().numpy(), layer.bias.detach().numpy())]
    if len(weights) != 4 or weights[0].shape != (hidden, NFEAT) or weights[2].shape != (1, hidden):
        shape = "-".join(str(w.shape[1]) for w in weights[::2]) + f"-{weights[-2].shape[0]}"
        raise TdplayError(f"{path}: net {shape} does not match this learner's {NFEAT}-{hidden}-1 "
                          f"(set hidden={weights[0].shape[0]})")
    return [np.ascontiguousarray(a, np.float32) for a in weights]


def torch_net(weights: list[np.ndarray]):
    """Build the engine's torch MLP (``build_mlp``, tanh/tanh) holding ``weights``."""
    import torch

    from engine.value import build_mlp
    sizes = [weights[0].shape[1]] + [weights[i].shape[0] for i in range(0, len(weights), 2)]
    net = build_mlp(sizes, "tanh", "tanh")
    with torch.no_grad():
        for li, layer in enumerate(net.layers):
            layer.weight.copy_(torch.as_tensor(np.asarray(weights[2 * li], np.float32)))
            layer.bias.copy_(torch.as_tensor(np.asarray(weights[2 * li + 1], np.float32).reshape(-1)))
    return net


# ---- the learner ------------------------------------------------------------------------------
class CheckersTDLearner:
    game_name = "checkers"
    encoder_name = ENCODER
    model_suffix = ".pt"

    def __init__(self, game=None, hidden: int = 32, depth: int = 4, alpha: float | None = None, lam: float = 0.7,
                 td_leaf: bool = True, random_plies: int = 1, max_abs_score: int = 30, max_plies: int = 300,
                 init: str = "material", init_seed: int = 0, alpha_halflife: float = 10_000.0,
                 eval_depth: int = 2, tt_bits: int = 16, eval: str = "mlp", start_from: str = "",
                 alpha_min: float = 0.0, tuples: str = ""):
        from games.checkers import Checkers
        from games.checkers.openings import load_openings
        if eval not in ALPHA_DEFAULTS:
            raise TdplayError(f"checkers learner: eval must be 'mlp' or 'ntuple', got {eval!r}")
        self.eval = str(eval)
        alpha = ALPHA_DEFAULTS[self.eval] if alpha is None else alpha
        if hidden < 1 or depth < 1 or alpha <= 0 or not 0 <= lam <= 1 or random_plies < 0 or max_plies < 1 \
                or alpha_min < 0:
            raise TdplayError("checkers learner: need hidden >= 1, depth >= 1, alpha > 0, 0 <= lam <= 1, "
                              "random_plies >= 0, max_plies >= 1, alpha_min >= 0")
        self.game = game if game is not None else Checkers()
        if getattr(self.game, "name", None) != "checkers":
            raise TdplayError("the checkers learner trains checkers only")
        self.hidden, self.depth, self.alpha0, self.lam = int(hidden), int(depth), float(alpha), float(lam)
        self.td_leaf, self.random_plies, self.max_abs_score = bool(td_leaf), int(random_plies), int(max_abs_score)
        self.max_plies, self.init, self.init_seed = int(max_plies), str(init), int(init_seed)
        self.alpha_halflife, self.eval_depth, self.tt_bits = float(alpha_halflife), int(eval_depth), int(tt_bits)
        self.start_from, self.alpha_min = str(start_from), float(alpha_min)
        if self.eval == "ntuple":
            chosen = parse_tuples(tuples or "default", patterns.TUPLE_PRESETS)
            if self.start_from:
                if not self.start_from.endswith(".npz"):
                    raise TdplayError(f"checkers learner: with eval=ntuple start_from must be a pattern model "
                                      f"(.npz), got {self.start_from!r}")
                start = patterns.load_patterns(self.start_from).network
                if tuples and chosen != start.tuples:
                    raise TdplayError(f"checkers learner: start_from {self.start_from!r} has its own tuples; "
                                      f"leave tuples unset or give the same ones")
            elif self.init == "material":
                start = pattern_material_weights(chosen)
            elif self.init == "zero":
                start = NTupleNetwork(patterns.N_CELLS, patterns.N_VALUES, chosen)
            else:
                raise TdplayError(f"checkers learner: with eval=ntuple init must be 'material' or 'zero', "
                                  f"got {self.init!r}")
            self._tuples = start.tuples
            self.params, self.sizes = start.weights, patterns.pack_layout(start)
            self.encoder_name, self.model_suffix, self.eval_mode = patterns.ENCODER, ".npz", 2
        else:
            if tuples:
                raise TdplayError("checkers learner: tuples are the pattern network's (set eval=ntuple)")
            if self.start_from.endswith(".npz"):
                raise TdplayError(f"checkers learner: {self.start_from!r} is a pattern model: set eval=ntuple to "
                                  f"start from it (eval=mlp starts from a .pt)")
            start_weights = (_mlp_weights(self.start_from, self.hidden) if self.start_from
                             else initial_weights(self.hidden, self.init, self.init_seed))
            self.params, self.sizes = _flat(start_weights)
            self.eval_mode = 1
        self.games = 0
        self.wcdf = self.game.rules == "wcdf"
        # opening start positions (b, w, k, t, quiet, zobrist history)
        self.starts = []
        for moves in load_openings(max_abs_score=self.max_abs_score):
            s = self.game.new_initial_state()
            for m in moves:
                s = self.game.afterstate(s, self.game.parse_move(s, m))
            hist = np.array([zobrist(c & 0xFFFFFFFF, (c >> 32) & 0xFFFFFFFF, (c >> 64) & 0xFFFFFFFF, c >> 96)
                             for c in s.history], np.int64)
            self.starts.append((s.b, s.w, s.k, s.turn, s.quiet, hist))
        n = 1 << self.tt_bits
        self._tt = [np.zeros(n, np.int64), np.zeros(n, np.int32), np.zeros(n, np.int16), np.zeros(n, np.int8),
                    np.zeros(n, np.int16)]
        self._killers = np.zeros((MAXPLY + 2, 2), np.int64)
        self._history = np.zeros((2, 32 * 32), np.int64)
        rows = self.max_plies + 2
        self._X = np.zeros((rows if self.eval_mode == 1 else 1, NFEAT), np.float32)
        self._C = np.zeros((rows if self.eval_mode == 2 else 1, patterns.N_CELLS), np.int8)
        self._sgn = np.zeros(self.max_plies + 2, np.float32)
        self._ufix = np.zeros(self.max_plies + 2, np.float32)

    def alpha(self) -> float:
        """The step size after ``games`` games: halving every ``alpha_halflife``, never below ``alpha_min``
        (``training.schedules.halflife``'s rule; a game does not import the training layer)."""
        if self.alpha_halflife <= 0:
            return max(self.alpha_min, self.alpha0)
        return max(self.alpha_min, self.alpha0 * 0.5 ** (self.games / self.alpha_halflife))

    def config(self) -> dict[str, Any]:
        if self.eval == "ntuple":
            shape = {"eval": "ntuple", "encoder": patterns.ENCODER, "tuples": tuples_text(self._tuples)}
        else:
            shape = {"eval": "mlp", "encoder": ENCODER, "hidden": self.hidden}
        return {"game": "checkers", "rules": self.game.rules, **shape, "depth": self.depth, "alpha": self.alpha0, "alpha_halflife": self.alpha_halflife,
                "lam": self.lam, "td_leaf": self.td_leaf, "random_plies": self.random_plies,
                "max_abs_score": self.max_abs_score, "max_plies": self.max_plies, "init": self.init,
                "init_seed": self.init_seed, "eval_depth": self.eval_depth, "tt_bits": self.tt_bits,
                **({"start_from": self.start_from} if self.start_from else {}),
                **({"alpha_min": self.alpha_min} if self.alpha_min else {}),
                "update": "offline TD(lambda) at the end of each game"}

    def weights(self) -> list[np.ndarray]:
        """The MLP's layers [W0, b0, W1, b1] (eval=mlp)."""
        if self.eval != "mlp":
            raise TdplayError("checkers learner: weights() is the MLP's; eval=ntuple has pattern_network()")
        H, D = self.hidden, NFEAT
        p = self.params
        return [p[:H * D].reshape(H, D).copy(), p[H * D:H * D + H].copy(),
                p[H * D + H:H * D + 2 * H].reshape(1, H).copy(), p[H * D + 2 * H:].copy()]

    def play_episodes(self, n: int, seed: int) -> EpisodeStats:
        rng = np.random.default_rng(seed)
        returns = np.zeros(n)
        lengths = np.zeros(n, np.int64)
        reasons = np.zeros(4)
        tot_d, steps, mism, nodes = 0.0, 0, 0, 0
        for i in range(n):
            b, w, k, t, q, hist = self.starts[int(rng.integers(len(self.starts)))]
            gseed = int(rng.integers(2 ** 31 - 1))
            for a in self._tt:
                a[:] = 0
            self._history[:] = 0
            ns, res, plies, reason, mm, nd = selfplay_game(
                self.params, self.sizes, self.depth, b, w, k, t, q, hist, self.wcdf, self.random_plies, gseed,
                self.max_plies, self.td_leaf, *self._tt, self._killers, self._history, self._X, self._sgn,
                self._ufix, self.eval_mode, self._C)
            if self.eval_mode == 2:
                tot_d += pattern_td_update(self.params, self.sizes, self._C, self._sgn, self._ufix, ns, res,
                                           self.lam, self.alpha())
            else:
                tot_d += numba_td_update(self.params, self.sizes, self._X, self._sgn, self._ufix, ns, res,
                                         self.lam, self.alpha())
            self.games += 1
            self.last_game = (int(ns), float(res))      # the last game's steps and result (tests read its buffers)
            returns[i], lengths[i] = res, plies + 3
            reasons[reason] += 1
            steps += ns
            mism += mm
            nodes += nd
        extra = {"draw_rate": float(np.mean(returns == 0)) if n else 0.0,
                 "black_win_rate": float(np.mean(returns > 0)) if n else 0.0,
                 "max_plies_rate": reasons[3] / max(1, n), "pv_mismatch": mism / max(1, steps),
                 "nodes_per_game": nodes / max(1, n), "alpha": self.alpha()}
        return EpisodeStats(returns, lengths, tot_d / max(1, steps), extra)

    def state_dict(self) -> dict[str, Any]:
        return {"params": self.params.copy(), "sizes": self.sizes.copy(), "games": int(self.games),
                "config": self.config()}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        p = np.asarray(state["params"], np.float32)
        if p.shape != self.params.shape or list(np.asarray(state["sizes"])) != list(self.sizes):
            raise TdplayError(f"checkpoint net sizes {list(np.asarray(state['sizes']))} != {list(self.sizes)}")
        self.params = np.ascontiguousarray(p.copy())
        self.games = int(state["games"])

    def pattern_network(self) -> NTupleNetwork:
        """A copy of the pattern network (eval=ntuple) as ``engine.ntuple`` holds it."""
        return NTupleNetwork(patterns.N_CELLS, patterns.N_VALUES, self._tuples, weights=self.params.copy())

    def net(self) -> Net | PatternEval:
        """The current evaluation as the search takes it (a copy of the weights)."""
        if self.eval == "ntuple":
            return PatternEval(self.pattern_network())
        return Net(self.weights())

    def make_agent(self):
        from games.checkers.agents import AlphaBetaAgent
        a = AlphaBetaAgent(depth=self.eval_depth, net=self.net(), label="learner")
        a.name = f"learner(depth={self.eval_depth})"
        return a

    def save_model(self, path: str) -> None:
        """eval=mlp: an ``engine.value`` .pt; eval=ntuple: an ``engine.ntuple`` .npz (``eval=ntuple:model=``)."""
        if self.eval == "ntuple":
            save_network(path, self.pattern_network(), game="checkers", encoder=patterns.ENCODER,
                         config=self.config(), extra={"games": int(self.games)})
            return
        from engine.value import save_model
        save_model(path, torch_net(self.weights()), game="checkers", encoder=ENCODER,
                   meta={"learner": self.config(), "games": int(self.games)})


def _flat(weights: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    from games.checkers.search import flatten_weights
    p, s = flatten_weights(weights)
    return np.ascontiguousarray(p.astype(np.float32)), s


# the step size's default for each evaluation (``alpha`` unset): the MLP's weights; the pattern
# network's, as the step on the active weights' sum (each of the F weights moves by alpha / F)
ALPHA_DEFAULTS = {"mlp": 0.002, "ntuple": 0.1}

# the shipped model's run (models/checkers/MODEL.md): 15,000 games, ~25 min on one contended core
TRAIN_DEFAULTS = {"games": 15_000, "chunk": 100, "checkpoint_every": 1_000, "eval_every": 5_000,
                  "eval_games": 100, "eval_opponent": "alphabeta:depth=2"}


def make_learner(game, **settings: str) -> tuple[CheckersTDLearner, dict[str, Any]]:
    """``tdplay train checkers`` entry point: the learner with ``--set`` overrides, and run defaults.

    Settings (``--set KEY=VALUE``; the keyword arguments of ``CheckersTDLearner``):
        hidden: hidden units of the 134-H-1 tanh net (eval=mlp)
        depth: alpha-beta depth of every self-play move
        alpha: initial step size, halving every alpha_halflife games (unset: 0.002 for mlp, 0.1 for ntuple)
        lam: lambda of the end-of-game TD(lambda) / TD-Leaf(lambda) update
        td_leaf: learn on the principal-variation leaves of the searches (false: on the afterstates played)
        random_plies: uniformly random plies played after the three-move opening
        max_abs_score: use the openings whose stored search score is at most this (in absolute value)
        max_plies: a self-play game reaching this many plies is a draw
        init: initial net: material (a copy of the hand-written evaluation), or random (mlp) / zero (ntuple)
        init_seed: seed of the initial random weights
        alpha_halflife: games over which the step size halves
        alpha_min: the floor of the step-size schedule
        start_from: a model file whose weights the run starts from instead of init (eval=ntuple: a pattern .npz, its tuples; eval=mlp: a .pt of the same hidden), with a new step-size schedule
        eval_depth: alpha-beta depth of the learner in the periodic evaluation
        tt_bits: the self-play search's transposition table holds 2**tt_bits entries
        eval: the evaluation learned: mlp (the 134-H-1 tanh net, model.pt) or ntuple (the pattern network, model.npz)
        tuples: eval=ntuple's tuples of cells for a fresh start: a preset (default: 13 tuples, wide: 22) or
            cells such as "0,1,2,3,4,5,6,7 8,9,10,11,12,13,14,15" (a start_from file brings its own)

    example: tdplay train checkers --games 2000 --set depth=2 --out runs/checkers --eval-every 500
    """
    from engine.params import coerce_settings
    return CheckersTDLearner(game, **coerce_settings(CheckersTDLearner, settings)), dict(TRAIN_DEFAULTS)
