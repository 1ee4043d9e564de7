"""2048 multi-stage weights (``stages=``): the kernels against a slow Python reference update by update
(TD(0) and backward TC(lambda) with restarts, boards crossing a stage boundary), promotion once, search
with stages against a slow expectimax, model files, bad settings; and one-stage nets bit-identical to the
code before stages existed (digests of the weights after the same games)."""
from __future__ import annotations

import hashlib

import numpy as np
import pytest

from engine.game import TdplayError
from engine.search import Limits
from games.g2048 import kernels as B
from games.g2048.game import G2048
from games.g2048.learner import NTupleLearner, _promote
from games.g2048.model import convert_model, load_model, read_meta, save_model
from games.g2048.ntuple import NTupleNet, parse_patterns, parse_stages
from games.g2048.search import NTupleExpectimax

PATS = "0123 0145"   # small tables, the generic kernels
LOW = "256,512"      # boundaries random-ish play crosses from a new board



def _remap(b: int, f) -> int:
    out = 0
    for cell in range(16):
        r, c = divmod(cell, 4)
        r2, c2 = f(r, c)
        out |= ((b >> (4 * cell)) & 15) << (4 * (4 * r2 + c2))
    return out


def _images(b: int) -> list[int]:
    h = _remap(b, lambda r, c: (r, 3 - c))
    v = _remap(b, lambda r, c: (3 - r, c))
    hv = _remap(h, lambda r, c: (3 - r, c))
    t = lambda x: _remap(x, lambda r, c: (c, r))  # noqa: E731
    return [b, h, v, hv, t(b), t(h), t(v), t(hv)]


def _board(rows) -> int:
    b = 0
    for i, e in enumerate(rows):
        b |= e << (4 * i)
    return b


class StagedReference:
    """Multi-stage TD(0) / backward TD(lambda) with TC and restarts written out plainly."""

    def __init__(self, patterns, stages, W, alpha, lam=0.0, tc=False, restart=False, min_len=10, at=0.5):
        self.pats = parse_patterns(patterns)
        self.offs = np.cumsum([0] + [16 ** len(p) for p in self.pats]).tolist()
        self.exps = [t.bit_length() - 1 for t in parse_stages(stages)]
        self.W = W.copy()
        self.E = np.zeros_like(W)
        self.A = np.zeros_like(W)
        self.ready = [True] + [False] * len(self.exps)
        self.promotions = 0
        self.alpha, self.lam, self.tc = alpha, lam, tc
        self.restart, self.min_len, self.at = restart, min_len, at
        self.pending = None

    def stage(self, b: int) -> int:
        top = max((b >> (4 * c)) & 15 for c in range(16))
        return sum(top >= e for e in self.exps)

    def table(self, s: int) -> int:
        while s > 0 and not self.ready[s]:
            s -= 1
        return s

    def indices(self, b: int) -> list[int]:
        out = []
        for img in _images(b):
            for p, off in zip(self.pats, self.offs):
                out.append(off + sum(((img >> (4 * c)) & 15) << (4 * i) for i, c in enumerate(p)))
        return out

    def value(self, b: int) -> float:
        w = self.W[self.table(self.stage(b))]
        idx = self.indices(b)
        P = len(self.pats)
        s = [sum((float(w[idx[k * P + p]]) for p in range(P)), 0.0) for k in range(8)]
        return ((s[0] + s[1]) + (s[2] + s[3])) + ((s[4] + s[5]) + (s[6] + s[7]))

    def update(self, b: int, target: float) -> tuple[float, float]:
        """Returns (|error|, V(b) after the update, summed in feature order)."""
        s = self.stage(b)
        for k in range(1, s + 1):
            if not self.ready[k]:
                self.W[k], self.E[k], self.A[k] = self.W[k - 1], self.E[k - 1], self.A[k - 1]
                self.ready[k] = True
                self.promotions += 1
        w, E, A = self.W[s], self.E[s], self.A[s]
        idx = self.indices(b)
        v = 0.0
        for i in idx:
            v += float(w[i])
        step = self.alpha / len(idx) * (target - v)
        for i in idx:
            if self.tc:
                rate = np.float32(abs(E[i]) / A[i]) if A[i] > 0 else np.float32(1.0)
                w[i] = w[i] + np.float32(float(step) * float(rate))
                E[i] = E[i] + np.float32(step)
                A[i] = A[i] + np.float32(abs(step))
            else:
                w[i] = w[i] + np.float32(step)
        after = 0.0
        for i in idx:
            after += float(w[i])
        return abs(target - v), after

    def greedy(self, b: int):
        best, best_v = None, -1e300
        for d in range(4):
            a, r = B.move_int(b, d)
            if a != b:
                v = r + self.value(a)
                if v > best_v:
                    best, best_v = (a, r), v
        return best, best_v

    def play_td0(self, n: int, seed: int) -> list[int]:
        st = B.rng_state(seed)
        scores = []
        for _ in range(n):
            b, prev, score = int(B.new_board(st)), None, 0
            while True:
                best, v = self.greedy(b)
                if best is None:
                    break
                if prev is not None:
                    self.update(prev, v)
                prev = best[0]
                score += best[1]
                b = int(B.spawn(np.uint64(best[0]), st))
            if prev is not None:
                self.update(prev, 0.0)
            scores.append(score)
        return scores

    def play_backward(self, n: int, seed: int) -> list[int]:
        st = B.rng_state(seed)
        scores = []
        for _ in range(n):
            b, score0, moves0 = self.pending if self.pending else (int(B.new_board(st)), 0, 0)
            states, afters, rewards, before, score = [], [], [], [], 0
            while True:
                best, _ = self.greedy(b)
                if best is None:
                    break
                states.append(b)
                afters.append(best[0])
                rewards.append(best[1])
                before.append(score)
                score += best[1]
                b = int(B.spawn(np.uint64(best[0]), st))
            ret = 0.0
            for t in range(len(afters) - 1, -1, -1):
                _, v = self.update(afters[t], ret)
                if t > 0:
                    ret = rewards[t] + (1.0 - self.lam) * v + self.lam * ret
            T = len(afters)
            scores.append(score0 + score)
            if self.restart and T >= self.min_len:
                k = int(T * self.at)
                self.pending = (states[k], score0 + before[k], moves0 + k)
            else:
                self.pending = None
        return scores


def _random_stage0(L, seed=3, sd=40.0):
    L.net.weights[0] = np.random.default_rng(seed).normal(0.0, sd, L.net.size).astype(np.float32)


@pytest.mark.parametrize("tc", [False, True])
def test_td0_kernel_equals_the_reference_across_stages(tc):
    L = NTupleLearner(PATS, alpha=1.0 if tc else 0.1, tc=tc, stages=LOW)
    _random_stage0(L, sd=2.0)   # small enough that learning soon plays well enough to reach 256
    ref = StagedReference(PATS, LOW, L.net.weights, L.alpha, tc=tc)
    for seed in (11, 12):
        st = L.play_episodes(20, seed)
        assert st.returns.astype(int).tolist() == ref.play_td0(20, seed)
        np.testing.assert_array_equal(L.net.weights, ref.W)
        if tc:
            np.testing.assert_array_equal(L.E, ref.E)
            np.testing.assert_array_equal(L.A, ref.A)
        assert L.net.stage_ready.tolist() == [int(r) for r in ref.ready]
    assert L.net.stage_ready[1] == 1          # the games crossed 256
    assert not np.array_equal(L.net.weights[0], L.net.weights[1])


@pytest.mark.parametrize("tc", [False, True])
def test_backward_restart_kernel_equals_the_reference_across_stages(tc):
    kw = dict(alpha=1.0 if tc else 0.1, lam=0.5, tc=tc, backward=True, restart=True, restart_min_length=10,
              restart_at=0.5)
    L = NTupleLearner(PATS, stages=LOW, **kw)
    _random_stage0(L)
    ref = StagedReference(PATS, LOW, L.net.weights, kw["alpha"], lam=0.5, tc=tc, restart=True)
    for seed in (49, 50):   # two calls: a pending restart and the promoted stages carry over
        st = L.play_episodes(4, seed)
        assert st.returns.astype(int).tolist() == ref.play_backward(4, seed)
        np.testing.assert_array_equal(L.net.weights, ref.W)
        if tc:
            np.testing.assert_array_equal(L.E, ref.E)
            np.testing.assert_array_equal(L.A, ref.A)
        assert L.net.stage_ready.tolist() == [int(r) for r in ref.ready]
    assert L.net.stage_ready[1] == 1 and (L.last_episodes["prefix_moves"] > 0).any()


def test_backward_crosses_16384_from_a_restart_board():
    """An episode restarted on a board with two 8192s merges into 16384: the next stage is promoted there."""
    b = _board([13, 13, 1, 2, 3, 4, 5, 6, 1, 2, 3, 4, 0, 0, 0, 0])
    L = NTupleLearner(PATS, alpha=1.0, lam=0.5, tc=True, backward=True, restart=True, stages="16384,32768")
    _random_stage0(L)
    ref = StagedReference(PATS, "16384,32768", L.net.weights, 1.0, lam=0.5, tc=True, restart=True)
    L.restart_state[:] = [1, 100, 7]
    L.restart_board[0] = np.uint64(b)
    ref.pending = (b, 100, 7)
    assert L.play_episodes(3, 5).returns.astype(int).tolist() == ref.play_backward(3, 5)
    np.testing.assert_array_equal(L.net.weights, ref.W)
    np.testing.assert_array_equal(L.E, ref.E)
    assert L.net.stage_ready.tolist() == [1, 1, 0] and ref.promotions == 1


def test_promotion_copies_once():
    W = np.random.default_rng(0).normal(size=(3, 50)).astype(np.float32)
    E, A = W * 2, W * 3
    ready = np.array([1, 0, 0], np.uint8)
    _promote(W, E, A, ready, 2)
    assert ready.tolist() == [1, 1, 1]
    for k in (1, 2):
        np.testing.assert_array_equal(W[k], W[0])
        np.testing.assert_array_equal(E[k], E[0])
        np.testing.assert_array_equal(A[k], A[0])
    before = W[1].copy()
    W[0] += 1.0
    _promote(W, E, A, ready, 2)
    np.testing.assert_array_equal(W[1], before)


# digests of the weights (and TC accumulators) after these games: first computed with the code before stages,
# computed again when the spawns moved to the kernels' own generator (kernels.rng_state); the stages must not
# move them, and a change to a one-stage kernel that does must be deliberate
HEAD_DIGESTS = {
    ("sj2014_4", "td0"): "9340a186d199ef3d", ("sj2014_4", "td0tc"): "c48e61d64ee99e81",
    ("sj2014_4", "bwd"): "339c97998be8bb1c", ("0123 4567", "td0"): "8d48065f27790233",
    ("0123 4567", "td0tc"): "0dbc49590687d465", ("0123 4567", "bwd"): "66025f9ff12cefba",
    ("4x6patt", "td0"): "34ba289f2eef1e02",
}


def _digest(L) -> str:
    h = hashlib.sha256(L.net.weights.tobytes())
    if L.tc:
        h.update(L.E.tobytes())
        h.update(L.A.tobytes())
    return h.hexdigest()[:16]


@pytest.mark.parametrize("pats", ["sj2014_4", "0123 4567", "4x6patt"])
def test_one_stage_is_bit_identical_to_the_code_before_stages(pats):
    n = 6 if pats == "4x6patt" else 40
    L = NTupleLearner(pats, alpha=0.1)
    L.play_episodes(n, 5)
    L.play_episodes(n, 6)
    assert _digest(L) == HEAD_DIGESTS[(pats, "td0")]
    assert "stages" not in L.config() and L.net.weights.ndim == 1
    if pats == "4x6patt":
        return
    L = NTupleLearner(pats, alpha=0.1, tc=True)
    L.play_episodes(n, 5)
    assert _digest(L) == HEAD_DIGESTS[(pats, "td0tc")]
    L = NTupleLearner(pats, alpha=1.0, lam=0.5, tc=True, backward=True, restart=True, init=1000.0)
    L.play_episodes(n, 5)
    L.play_episodes(n, 7)
    assert _digest(L) == HEAD_DIGESTS[(pats, "bwd")]


# ---------------------------------------------------------------------------------------------
# search
# ---------------------------------------------------------------------------------------------
def _staged_net(tables=2):
    rng = np.random.default_rng(7)
    net = NTupleNet(PATS, rng.normal(0.0, 40.0, (tables, NTupleNet(PATS).size)).astype(np.float32), stages=LOW)
    return net


def _ref_search(ref: StagedReference, b: int, ply: int) -> list[float]:
    def dec(b, k):
        best = None
        for d in range(4):
            a, r = B.move_int(b, d)
            if a != b:
                v = r + after(a, k - 1)
                best = v if best is None or v > best else best
        return 0.0 if best is None else best

    def after(a, k):
        if k == 0:
            return ref.value(a)
        n, s = 0, 0.0
        for i in range(16):
            if (a >> (4 * i)) & 15 == 0:
                n += 1
                s += 0.9 * dec(a | (1 << (4 * i)), k)
                s += (1.0 - 0.9) * dec(a | (2 << (4 * i)), k)
        return s / n

    out = []
    for d in range(4):
        a, r = B.move_int(b, d)
        out.append(r + after(a, ply - 1) if a != b else -np.inf)
    return out


BOARDS = [_board([7, 7, 3, 1, 2, 0, 0, 1, 0, 0, 0, 0, 0, 0, 0, 1]),      # 128+128: a move reaches stage 1
          _board([8, 8, 5, 1, 2, 3, 0, 1, 4, 0, 2, 0, 0, 1, 0, 0]),      # 256+256: stage 2, valued on table 1
          _board([9, 3, 5, 1, 2, 3, 6, 1, 4, 7, 2, 1, 0, 1, 0, 0]),      # stage 2 throughout
          _board([1, 2, 0, 0, 0, 1, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0])]      # stage 0


@pytest.mark.parametrize("ply", [1, 2])
def test_search_with_stages_equals_a_slow_expectimax(ply):
    net = _staged_net()
    assert net.stage_ready.tolist() == [1, 1, 0]
    ref = StagedReference(PATS, LOW, net.weights, 0.1)
    ref.ready = [True, True, False]
    ex = NTupleExpectimax(net, Limits(depth=ply))
    for b in BOARDS:
        got = ex.scores(b)
        want = _ref_search(ref, b, ply)
        assert got == pytest.approx(want, rel=1e-12, abs=1e-9)
        assert net.value(b) == pytest.approx(ref.value(b), rel=1e-12)


def test_learner_agent_and_batch_games_use_the_stages():
    L = NTupleLearner(PATS, stages=LOW)
    _random_stage0(L)
    L.play_episodes(4, 1)
    ag = L.make_agent(ply=2)
    s, m, e = ag.search.play(2, 3)
    assert len(s) == 2 and m.min() > 0


# ---------------------------------------------------------------------------------------------
# model files and settings
# ---------------------------------------------------------------------------------------------
@pytest.mark.parametrize("dtype", ["float32", "float16", "sparse16"])
def test_model_round_trip(tmp_path, dtype):
    L = NTupleLearner(PATS, alpha=0.1, stages=LOW)
    _random_stage0(L, sd=2.0)
    L.play_episodes(40, 2)
    R = int(L.net.stage_ready.sum())
    assert R >= 2
    path = str(tmp_path / "m.npz")
    L.save_model(path, dtype=dtype)
    net, meta = load_model(path)
    assert meta["stages"] == [256, 512] and meta["stage_tables"] == R and net.stages == (256, 512)
    assert net.weights.shape == (R, L.net.size) and net.stage_ready.tolist() == L.net.stage_ready.tolist()
    if dtype == "float32":
        np.testing.assert_array_equal(net.weights, L.net.weights[:R])
    else:
        np.testing.assert_allclose(net.weights, L.net.weights[:R], rtol=1e-3, atol=1e-3)
    if dtype == "float32":
        for b in BOARDS:
            assert net.value(b) == L.net.value(b)
    assert read_meta(path)["stages"] == [256, 512]
    with pytest.raises(TdplayError, match="multi-stage net") as e:
        convert_model(path, str(tmp_path / "m.w"))
    assert "\n" not in str(e.value)
    convert_model(path, str(tmp_path / "m2.npz"))
    assert load_model(str(tmp_path / "m2.npz"))[0].stages == (256, 512)
    from games.g2048.agents import make_ntuple_agent
    ag = make_ntuple_agent(G2048(), model=path, ply=1)
    assert ag.play_games(1, 0)["returns"][0] > 0


def test_training_continues_from_models_and_checkpoints(tmp_path):
    one = NTupleLearner(PATS)
    one.net.weights[:] = 1.5
    one.save_model(str(tmp_path / "one.npz"))
    L = NTupleLearner(PATS, stages=LOW, start_from=str(tmp_path / "one.npz"))
    assert L.net.stage_ready.tolist() == [1, 0, 0] and (L.net.weights[0] == 1.5).all()
    L.play_episodes(10, 4)
    state = L.state_dict()
    M = NTupleLearner(PATS, stages=LOW)
    M.load_state_dict(state)
    assert M.net.stage_ready.tolist() == L.net.stage_ready.tolist()
    L.play_episodes(5, 9)
    M.play_episodes(5, 9)
    np.testing.assert_array_equal(L.net.weights, M.net.weights)
    L.save_model(str(tmp_path / "st.npz"))
    N = NTupleLearner(PATS, stages=LOW, start_from=str(tmp_path / "st.npz"))
    assert N.net.stage_ready.tolist() == L.net.stage_ready.tolist()
    with pytest.raises(TdplayError, match="stages"):
        NTupleLearner(PATS, stages="1024", start_from=str(tmp_path / "st.npz"))
    with pytest.raises(TdplayError, match="stages"):
        NTupleLearner(PATS, start_from=str(tmp_path / "st.npz"))


def test_a_staged_run_starts_from_a_one_stage_runs_checkpoint_with_its_step_sizes(tmp_path):
    """``start_from=RUN/checkpoint.pt``: stage 0 takes that run's weights *and* TC accumulators, so the
    new run's first updates are the ones the old run would have made on stage-0 boards."""
    from engine.checkpoint import save_checkpoint
    one = NTupleLearner(PATS, tc=True, alpha=1.0, backward=True, lam=0.5)
    one.play_episodes(30, 2)
    path = str(tmp_path / "checkpoint.pt")
    save_checkpoint(path, game="2048", encoder=one.encoder_name, games_played=30, chunks_done=1,
                    config={}, learner_state=one.state_dict())
    L = NTupleLearner(PATS, tc=True, alpha=1.0, backward=True, lam=0.5, stages=LOW, start_from=path)
    assert L.net.stage_ready.tolist() == [1, 0, 0]
    np.testing.assert_array_equal(L.net.weights[0], one.net.weights)
    np.testing.assert_array_equal(L.E[0], one.E)
    np.testing.assert_array_equal(L.A[0], one.A)
    assert (L.E[1:] == 0).all() and L.config()["start_from"] == path
    # the same checkpoint into a one-stage learner is that run continued (its restart state aside)
    M = NTupleLearner(PATS, tc=True, alpha=1.0, backward=True, lam=0.5, start_from=path)
    one.play_episodes(5, 11)
    M.play_episodes(5, 11)
    np.testing.assert_array_equal(M.net.weights, one.net.weights)
    with pytest.raises(TdplayError, match="temporal-coherence"):
        plain = NTupleLearner(PATS)
        save_checkpoint(path, game="2048", encoder=plain.encoder_name, games_played=0, chunks_done=0,
                        config={}, learner_state=plain.state_dict())
        NTupleLearner(PATS, tc=True, start_from=path)


@pytest.mark.parametrize("bad, why", [
    ("16384,8192", "increase"), ("16384,16384", "increase"), ("128", "power of two from 256"),
    ("300", "power of two from 256"), ("65536", "power of two from 256"), ("big", "expected tiles"),
    ("16384,", "expected tiles")])
def test_bad_stages_are_refused_in_one_line(bad, why):
    with pytest.raises(TdplayError, match=why) as e:
        NTupleLearner(PATS, stages=bad)
    assert "\n" not in str(e.value)


def test_stage_settings_that_do_not_combine():
    from games.g2048.learner import make_learner
    with pytest.raises(TdplayError, match="lam=0"):
        NTupleLearner(PATS, stages="16384", lam=0.5)
    with pytest.raises(TdplayError, match="workers=1"):
        NTupleLearner(PATS, stages="16384", workers=2)
    L, _ = make_learner(None, patterns=PATS, stages="16384,32768", backward="true", lam="0.5")
    assert L.config()["stages"] == "16384,32768" and L.net.weights.shape == (3, L.net.size)
    assert NTupleLearner(PATS, stages="none").net.stages == ()
