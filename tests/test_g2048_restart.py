"""2048 backward TD(lambda) / TC(lambda) with restarts: kernel vs a slow Python reference, update by update;
restarts start from a recorded mid-game board; a resumed run equals the uninterrupted one."""
from __future__ import annotations

import numpy as np
import pytest

from engine.game import TdplayError
from games.g2048 import kernels as B
from games.g2048.game import G2048
from games.g2048.learner import NTupleLearner, make_learner
from games.g2048.ntuple import NTupleNet, parse_patterns
from training.trainer import SelfPlayTrainer, TrainConfig

PATS = "0123 0145"   # two short tuples: a small table, every path of the generic kernel



# ---------------------------------------------------------------------------------------------
# the slow reference: plain Python over Python-int boards (the rules come from the tested board module)
# ---------------------------------------------------------------------------------------------
def _remap(b: int, f) -> int:
    out = 0
    for cell in range(16):
        r, c = divmod(cell, 4)
        r2, c2 = f(r, c)
        out |= ((b >> (4 * cell)) & 15) << (4 * (4 * r2 + c2))
    return out


def _images(b: int) -> list[int]:
    """The 8 images in the kernels' order: b, h, v, hv and their transposes."""
    h = _remap(b, lambda r, c: (r, 3 - c))
    v = _remap(b, lambda r, c: (3 - r, c))
    hv = _remap(h, lambda r, c: (3 - r, c))
    t = lambda x: _remap(x, lambda r, c: (c, r))  # noqa: E731
    return [b, h, v, hv, t(b), t(h), t(v), t(hv)]


class Reference:
    """Backward TD(lambda)/TC(lambda) with restarts written out plainly, one update at a time."""

    def __init__(self, patterns, W, alpha, lam, tc, restart, min_len, at):
        self.pats = parse_patterns(patterns)
        self.offs = np.cumsum([0] + [16 ** len(p) for p in self.pats]).tolist()
        self.W = W.copy()
        self.E = np.zeros_like(W)
        self.A = np.zeros_like(W)
        self.alpha, self.lam, self.tc = alpha, lam, tc
        self.restart, self.min_len, self.at = restart, min_len, at
        self.pending = None          # (board, prefix score, prefix moves)
        self.trajectories = []       # per episode: the states before each move

    def indices(self, b: int) -> list[int]:
        out = []
        for img in _images(b):
            for p, off in zip(self.pats, self.offs):
                out.append(off + sum(((img >> (4 * c)) & 15) << (4 * i) for i, c in enumerate(p)))
        return out

    def value(self, b: int) -> float:
        idx = self.indices(b)
        P = len(self.pats)
        s = []
        for k in range(8):
            acc = 0.0
            for p in range(P):
                acc += float(self.W[idx[k * P + p]])
            s.append(acc)
        return ((s[0] + s[1]) + (s[2] + s[3])) + ((s[4] + s[5]) + (s[6] + s[7]))

    def update(self, b: int, target: float) -> tuple[list[int], float]:
        idx = self.indices(b)
        v = 0.0
        for i in idx:
            v += float(self.W[i])
        step = self.alpha / len(idx) * (target - v)
        for i in idx:
            if self.tc:
                a = self.A[i]
                rate = np.float32(abs(self.E[i]) / a) if a > 0 else np.float32(1.0)
                self.W[i] = self.W[i] + np.float32(float(step) * float(rate))
                self.E[i] = self.E[i] + np.float32(step)
                self.A[i] = self.A[i] + np.float32(abs(step))
            else:
                self.W[i] = self.W[i] + np.float32(step)
        return idx, abs(target - v)

    def play(self, n: int, seed: int) -> dict:
        st = B.rng_state(seed)
        res = {k: [] for k in ("scores", "lengths", "starts", "prefix_moves", "prefix_scores")}
        err = 0.0
        for _ in range(n):
            if self.pending:
                b, score0, moves0 = self.pending
            else:
                b, score0, moves0 = int(B.new_board(st)), 0, 0
            res["starts"].append(b)
            res["prefix_moves"].append(moves0)
            res["prefix_scores"].append(score0)
            states, afters, rewards, before = [], [], [], []
            score = 0
            while True:
                best, best_v = None, -1e300
                for d in range(4):
                    a, r = B.move_int(b, d)
                    if a != b:
                        v = r + self.value(a)
                        if v > best_v:
                            best, best_v = (a, r), v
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
                idx, e = self.update(afters[t], ret)
                err += e
                if t > 0:
                    v = 0.0
                    for i in idx:
                        v += float(self.W[i])
                    ret = rewards[t] + (1.0 - self.lam) * v + self.lam * ret
            T = len(afters)
            self.trajectories.append(states)
            res["scores"].append(score0 + score)
            res["lengths"].append(T)
            if self.restart and T >= self.min_len:
                k = int(T * self.at)
                self.pending = (states[k], score0 + before[k], moves0 + k)
            else:
                self.pending = None
        res["err"] = err
        return res


def _pair(tc, restart, lam=0.5, min_len=10, at=0.5, seed=3):
    kw = dict(alpha=1.0 if tc else 0.1, lam=lam, tc=tc, backward=True, restart=restart,
              restart_min_length=min_len, restart_at=at)
    L = NTupleLearner(PATS, **kw)
    L.net.weights[:] = np.random.default_rng(seed).normal(0.0, 40.0, L.net.size).astype(np.float32)
    ref = Reference(PATS, L.net.weights, kw["alpha"], lam, tc, restart, min_len, at)
    return L, ref


@pytest.mark.parametrize("tc", [False, True])
@pytest.mark.parametrize("restart", [False, True])
def test_kernel_equals_the_reference_update_by_update(tc, restart):
    L, ref = _pair(tc, restart)
    for seed, n in ((11, 3), (12, 3)):  # two calls: a pending restart must carry over between them
        st = L.play_episodes(n, seed)
        r = ref.play(n, seed)
        for key in ("scores", "lengths", "starts", "prefix_moves", "prefix_scores"):
            assert L.last_episodes[key].tolist() == r[key], key
        np.testing.assert_array_equal(L.net.weights, ref.W)
        if tc:
            np.testing.assert_array_equal(L.E, ref.E)
            np.testing.assert_array_equal(L.A, ref.A)
        nupd = int(st.lengths.sum())
        assert st.td_error == pytest.approx(r["err"] / nupd, rel=1e-9)
    assert (L.last_episodes["prefix_moves"] > 0).any() == restart


def test_lambda_matters():
    a, b = NTupleLearner(PATS, backward=True, lam=0.0), NTupleLearner(PATS, backward=True, lam=0.5)
    a.play_episodes(5, 1)
    b.play_episodes(5, 1)
    assert not np.array_equal(a.net.weights, b.net.weights)


def test_restart_starts_from_a_recorded_mid_game_board():
    min_len, at = 150, 0.3  # a tiny net's games are 60-400 moves: both branches of the rule occur
    L, ref = _pair(True, True, min_len=min_len, at=at)
    n = 12
    L.play_episodes(n, 5)
    r = ref.play(n, 5)
    ep = L.last_episodes
    assert ep["starts"].tolist() == r["starts"]
    restarted = fresh = 0
    for g in range(n - 1):
        T = int(ep["lengths"][g])
        if T >= min_len:
            k = int(T * at)
            assert ep["starts"][g + 1] == ref.trajectories[g][k]           # the recorded state, not a new board
            assert ep["prefix_moves"][g + 1] == ep["prefix_moves"][g] + k
            restarted += 1
        else:
            assert ep["prefix_moves"][g + 1] == 0 and ep["prefix_scores"][g + 1] == 0
            fresh += 1
    assert restarted and fresh
    # the kernel's own evidence: a board after m moves holds 2..4 per spawn (m + 2 spawns in all)
    for g in range(n):
        m = int(ep["prefix_moves"][g])
        total = sum(1 << e for e in B.cells(int(ep["starts"][g])) if e)
        assert 2 * (m + 2) <= total <= 4 * (m + 2)
        assert ep["scores"][g] >= ep["prefix_scores"][g]
    assert (ep["prefix_moves"] > 20).any()


@pytest.mark.slow   # compiles a preset backward kernel that no other default test needs (about 35 s)
def test_preset_kernel_equals_generic():
    kw = dict(backward=True, lam=0.5, tc=True, alpha=1.0, restart=True)
    a, b = NTupleLearner("sj2014_4", **kw), NTupleLearner("sj2014_4", **kw)
    b.net = NTupleNet("sj2014_4", generic=True)
    sa, sb = a.play_episodes(8, 2), b.play_episodes(8, 2)
    assert np.array_equal(sa.returns, sb.returns) and np.array_equal(a.net.weights, b.net.weights)
    assert np.array_equal(a.E, b.E) and np.array_equal(a.restart_state, b.restart_state)


def _trainer(tmp, games, learner):
    cfg = TrainConfig(games=games, chunk=5, checkpoint_every=10, out=str(tmp), seed=4,
                      tensorboard=False, progress=False)
    return SelfPlayTrainer(G2048(), learner, cfg)


def test_resume_equals_the_uninterrupted_run(tmp_path):
    kw = dict(backward=True, lam=0.5, tc=True, alpha=1.0, restart=True, restart_min_length=10)
    straight = _trainer(tmp_path / "a", 30, NTupleLearner(PATS, **kw))
    straight.run()
    first = _trainer(tmp_path / "b", 15, NTupleLearner(PATS, **kw))
    first.run()
    assert first.learner.restart_state[0] == 1   # the checkpoint falls inside a restart chain
    resumed = _trainer(tmp_path / "b", 30, NTupleLearner(PATS, **kw))
    resumed.run(resume=True)
    for x, y in ((straight.learner.net.weights, resumed.learner.net.weights),
                 (straight.learner.E, resumed.learner.E), (straight.learner.A, resumed.learner.A),
                 (straight.learner.restart_state, resumed.learner.restart_state),
                 (straight.learner.restart_board, resumed.learner.restart_board)):
        np.testing.assert_array_equal(x, y)
    rows = [open(tmp_path / d / "metrics.csv").read().splitlines() for d in "ab"]
    strip = lambda rs: [",".join(c for i, c in enumerate(r.split(",")) if i not in (1, 2)) for r in rs]  # noqa: E731
    assert strip(rows[0]) == strip(rows[1])   # same games, scores, fresh-game counts (times aside)
    assert "fresh_score_mean" in rows[0][0] and "fresh_games" in rows[0][0]


def test_settings_are_checked_and_old_state_loads():
    with pytest.raises(TdplayError, match="backward"):
        NTupleLearner(PATS, restart=True)
    with pytest.raises(TdplayError, match="restart_at"):
        NTupleLearner(PATS, backward=True, restart=True, restart_at=1.0)
    with pytest.raises(TdplayError, match="workers"):
        NTupleLearner(PATS, backward=True, workers=2)
    L, _ = make_learner(None, patterns=PATS, backward="true", restart="true", restart_min_length="20",
                        restart_at="0.25")
    assert (L.backward, L.restart, L.restart_min_length, L.restart_at) == (True, True, 20, 0.25)
    old = NTupleLearner(PATS, tc=True, alpha=1.0)
    old.net.weights[:] = np.random.default_rng(0).normal(0.0, 1.0, old.net.size).astype(np.float32)
    state = old.state_dict()
    assert "restart_state" not in state
    new = NTupleLearner(PATS, tc=True, alpha=1.0, backward=True, restart=True)
    new.load_state_dict(state)   # a state written before restarts existed starts with none pending
    assert new.restart_state[0] == 0 and np.array_equal(new.net.weights, old.net.weights)
