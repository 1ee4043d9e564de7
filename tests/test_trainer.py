"""Self-play trainer: learning, checkpoints, resume (incl. kill -9), refusal of bad files."""
import os
import signal
import subprocess
import sys
import textwrap
import time

import numpy as np
import pytest
import torch

from engine.value import ModelFileError
from eval.evaluation import evaluate_agent
from processes import start_in_background, stop_and_wait, wait_until
from toygames import TicTacToe
from engine.checkpoint import load_checkpoint, save_checkpoint
from training.selfplay import TorchTDLearner
from training.trainer import SelfPlayTrainer, TrainConfig

HERE = os.path.dirname(os.path.abspath(__file__))


def make(tmp, games, seed=1, **kw):
    g = TicTacToe()
    learner = TorchTDLearner(g, g.encoder(), hidden=(16,), alpha=0.2, lam=0.7, epsilon=0.1, init_seed=seed)
    cfg = TrainConfig(games=games, chunk=10, checkpoint_every=20, out=str(tmp), seed=seed,
                      tensorboard=False, progress=False, **kw)
    return SelfPlayTrainer(g, learner, cfg, evaluation=evaluate_agent)


def weights(trainer):
    return [p.detach().clone() for p in trainer.learner.net.parameters()]


def test_resume_reproduces_the_uninterrupted_run(tmp_path):
    ev = dict(eval_every=20, eval_games=4, eval_opponent="random")
    straight = make(tmp_path / "a", 60, **ev)
    straight.run()
    first = make(tmp_path / "b", 30, **ev)
    first.run()
    resumed = make(tmp_path / "b", 60, **ev)
    resumed.run(resume=True)
    # the evaluations fall on the same games, with the same results, as the uninterrupted run's
    evals = [open(tmp_path / d / "eval.csv").read() for d in "ab"]
    assert evals[0] == evals[1] and [r.split(",")[0] for r in evals[0].splitlines()[1:]] == ["20", "40", "60"]
    assert resumed.games_played == 60
    for a, b in zip(weights(straight), weights(resumed)):
        torch.testing.assert_close(a, b, rtol=0, atol=0)
    # metrics continue without duplicated rows, and the curve is drawn
    rows = open(tmp_path / "b" / "metrics.csv").read().splitlines()
    assert [int(r.split(",")[0]) for r in rows[1:]] == list(range(10, 70, 10))
    seconds = [float(r.split(",")[1]) for r in rows[1:]]
    assert seconds == sorted(seconds)  # training time carries over a resume instead of restarting at 0
    assert (tmp_path / "b" / "learning_curve.png").stat().st_size > 1000


def test_a_second_run_in_the_same_folder_is_refused(tmp_path):
    make(tmp_path, 10).run()
    with pytest.raises(Exception, match="--resume"):
        make(tmp_path, 20).run()


def test_a_fresh_run_never_deletes_an_earlier_runs_metrics(tmp_path):
    """A folder whose checkpoint is gone but whose metrics hold rows: refused, the rows kept."""
    make(tmp_path, 20).run()
    os.remove(tmp_path / "checkpoint.pt")
    before = (tmp_path / "metrics.csv").read_text()
    with pytest.raises(Exception, match="earlier run's metrics.csv"):
        make(tmp_path, 20).run()
    assert (tmp_path / "metrics.csv").read_text() == before
    # a header with no rows (a run killed before its first chunk) is no run: a fresh start goes on
    (tmp_path / "metrics.csv").write_text(before.splitlines()[0] + "\n")
    make(tmp_path, 10).run()
    assert len((tmp_path / "metrics.csv").read_text().splitlines()) == 2


def test_resume_with_other_settings_is_refused(tmp_path):
    make(tmp_path, 10).run()
    other = make(tmp_path, 20, seed=5)
    with pytest.raises(Exception, match="other settings"):
        other.run(resume=True)


def test_kill_minus_nine_loses_at_most_the_games_since_the_checkpoint(tmp_path):
    out = tmp_path / "run"
    script = textwrap.dedent(f"""
        import sys; sys.path.insert(0, {HERE!r})
        from test_trainer import make
        make({str(out)!r}, 100000).run()
    """)
    proc = subprocess.Popen([sys.executable, "-c", script], cwd=HERE, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    ck = out / "checkpoint.pt"
    deadline = time.time() + 120
    while time.time() < deadline and not (ck.exists() and load_checkpoint(str(ck))["games_played"] >= 40):
        time.sleep(0.2)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    played = load_checkpoint(str(ck))["games_played"]
    assert played >= 40 and played % 10 == 0
    resumed = make(out, played + 20)
    resumed.run(resume=True)  # the real checkpoint is always whole and resumable
    assert not [p for p in os.listdir(out) if ".tmp" in p]  # a torn temp file from the kill is cleaned up
    straight = make(tmp_path / "straight", played + 20)
    straight.run()
    for a, b in zip(weights(straight), weights(resumed)):
        torch.testing.assert_close(a, b, rtol=0, atol=0)


def test_learning_beats_random_at_tictactoe(tmp_path):
    from eval.tournament import Tournament, TournamentConfig
    t = make(tmp_path, 600)
    t.learner.epsilon = 0.2
    t.run()
    cfg = TournamentConfig(["learned", "random"], games=200, seed=3, record_moves=False, bootstrap=0)
    r = Tournament(TicTacToe(), cfg, players={"learned": t.learner.make_agent()}).run().pairs[0]
    assert r.losses < r.wins  # greedy 1-ply after 600 self-play games: clearly better than random
    assert r.score > 0.65


def test_checkpoint_refuses_foreign_truncated_and_mismatched_files(tmp_path):
    path = tmp_path / "ck.pt"
    save_checkpoint(str(path), game="tictactoe", encoder="ttt19_v1", games_played=3, chunks_done=1,
                    config={"a": 1}, learner_state={"w": np.arange(4.0), "nested": {"n": 2}})
    ck = load_checkpoint(str(path), game="tictactoe", encoder="ttt19_v1")
    np.testing.assert_array_equal(ck["learner"]["w"], np.arange(4.0))
    with pytest.raises(ModelFileError, match="for game 'tictactoe', not 'checkers'"):
        load_checkpoint(str(path), game="checkers")
    with pytest.raises(ModelFileError, match="encoder"):
        load_checkpoint(str(path), encoder="other_v2")
    data = path.read_bytes()
    (tmp_path / "trunc.pt").write_bytes(data[: len(data) // 2])
    with pytest.raises(ModelFileError, match="corrupt"):
        load_checkpoint(str(tmp_path / "trunc.pt"))
    (tmp_path / "junk.pt").write_bytes(b"hello, not a checkpoint")
    with pytest.raises(ModelFileError, match="corrupt"):
        load_checkpoint(str(tmp_path / "junk.pt"))
    torch.save({"format": "something-else"}, tmp_path / "foreign.pt")
    with pytest.raises(ModelFileError, match="not a tdplay training checkpoint"):
        load_checkpoint(str(tmp_path / "foreign.pt"))
    with pytest.raises(ModelFileError, match="no such file"):
        load_checkpoint(str(tmp_path / "missing.pt"))
    with pytest.raises(ModelFileError, match="a folder, not a model or checkpoint file"):
        load_checkpoint(str(tmp_path))
    np.savez(tmp_path / "n.npz", weights=np.zeros(3))   # a zip archive, but not torch's
    with pytest.raises(ModelFileError, match="not a torch model or checkpoint file"):
        load_checkpoint(str(tmp_path / "n.npz"))


class Evil:
    def __reduce__(self):
        return (os.system, ("echo pwned > /dev/null",))


def test_checkpoint_never_unpickles_arbitrary_objects(tmp_path):
    torch.save({"format": "tdplay-checkpoint", "x": Evil()}, tmp_path / "evil.pt")
    with pytest.raises(ModelFileError, match="corrupt.*never unpickles") as refused:
        load_checkpoint(str(tmp_path / "evil.pt"))
    assert "weights_only" not in str(refused.value)   # torch's own message suggests loading it unsafely


def test_periodic_evaluation_plays_the_learner_against_the_opponent(tmp_path):
    import csv
    t = make(tmp_path, 600, eval_every=300, eval_games=100, eval_opponent="random")
    t.learner.epsilon = 0.2
    t.run()
    with open(tmp_path / "eval.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert [int(r["games"]) for r in rows] == [300, 600] and {r["opponent"] for r in rows} == {"random"}
    last = rows[-1]
    # TicTacToe returns ±1 / 0, so points = 2 * score - 1; the trained agent beats random
    assert float(last["points"]) == pytest.approx(2 * float(last["score"]) - 1, abs=1e-3)
    assert float(last["score"]) > 0.6 and 0 < float(last["ci"]) < 0.3


def test_an_error_between_chunks_keeps_the_games_played_and_one_inside_a_chunk_does_not(tmp_path):
    def broken_evaluation(*args, **kw):
        raise RuntimeError("evaluation broke")

    g = TicTacToe()
    learner = TorchTDLearner(g, g.encoder(), hidden=(16,), alpha=0.2, lam=0.7, epsilon=0.1, init_seed=1)
    cfg = TrainConfig(games=100, chunk=10, checkpoint_every=20, out=str(tmp_path), seed=1, tensorboard=False,
                      progress=False, eval_every=30, eval_games=10, eval_opponent="random")
    with pytest.raises(RuntimeError, match="evaluation broke"):
        SelfPlayTrainer(g, learner, cfg, evaluation=broken_evaluation).run()
    # the last periodic checkpoint was at 20 games; the error came after game 30's chunk: kept
    assert load_checkpoint(str(tmp_path / "checkpoint.pt"), game=g.name)["games_played"] == 30
    resumed = make(tmp_path, 100, eval_every=30, eval_games=10, eval_opponent="random")
    resumed.run(resume=True)   # the evaluation that failed is played first, then the run goes on
    with open(tmp_path / "eval.csv") as f:
        assert [line.split(",")[0] for line in f.read().split()[1:]] == ["30", "60", "90"]

    def broken_chunk(n, seed):
        raise RuntimeError("chunk broke")

    make(tmp_path / "b", 100).run()
    again = make(tmp_path / "b", 200)
    again.learner.play_episodes = broken_chunk
    with pytest.raises(RuntimeError, match="chunk broke"):
        again.run(resume=True)
    assert load_checkpoint(str(tmp_path / "b" / "checkpoint.pt"), game=g.name)["games_played"] == 100


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT])
def test_tdplay_train_stops_on_kill_like_ctrl_c_even_in_the_background(tmp_path, sig):
    """``kill`` / ``kill -INT`` of a background run (whose shell ignores SIGINT) ends it with the
    resume message and an intact checkpoint."""
    out = tmp_path / "bg"
    tdplay = os.path.join(os.path.dirname(sys.executable), "tdplay")
    proc = start_in_background([tdplay, "train", "backgammon", "--games", "10000000", "--out", str(out), "--chunk",
                                "50", "--checkpoint-every", "50", "--eval-every", "0", "--no-tensorboard",
                                "--no-progress"])
    ck = out / "checkpoint.pt"
    assert wait_until(ck.exists, 180, step=0.2)
    _, err, _ = stop_and_wait(proc, sig, timeout=60)
    assert proc.returncode == 130 and "continue with --resume" in err and "Traceback" not in err
    assert load_checkpoint(str(ck))["games_played"] % 50 == 0
