"""One numba cache folder for every entry point, keyed to the sources; the compile notice; start-up."""
import io
import os
import shutil
import subprocess
import sys
import time

import pytest

from engine import kernel_cache

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
TDPLAY = os.path.join(os.path.dirname(sys.executable), "tdplay")


def env_without_cache_dir(**extra):
    env = {k: v for k, v in os.environ.items()
           if k not in ("NUMBA_CACHE_DIR", "TDPLAY_NUMBA_CACHE_DIR", "TDPLAY_COMPILE_NOTICE")}
    env.update(extra)
    return env


def run(cmd, env, stdin=""):
    return subprocess.run(cmd, cwd=ROOT, env=env, input=stdin, capture_output=True, text=True, timeout=900)


def cache_line(stdout: str) -> str:
    return next(line for line in stdout.splitlines() if line.startswith("cache: "))[len("cache: "):]


def test_the_command_and_an_import_pick_the_same_versioned_folder():
    expected = kernel_cache.package_cache_dir()
    assert os.path.dirname(expected) == os.path.join(ROOT, ".numba_cache")
    assert os.path.basename(expected) == kernel_cache.source_hash()
    env = env_without_cache_dir()
    r = run([TDPLAY, "warmup", "--check"], env)
    assert r.returncode == 0, r.stderr
    assert cache_line(r.stdout) == expected
    # a library user importing a kernel module directly (numba imported first, even)
    probe = ("import numba; import games.backgammon.kernels as K; "
             "print(numba.config.CACHE_DIR); print(K.gen_moves._cache._cache_path)")
    r = run([sys.executable, "-c", probe], env)
    assert r.returncode == 0, r.stderr
    config_dir, kernel_dir = r.stdout.split()
    assert config_dir == expected
    assert os.path.dirname(kernel_dir) == expected


def test_a_users_numba_cache_dir_wins_and_an_inherited_one_is_recomputed(tmp_path):
    mine = str(tmp_path / "mine")
    r = run([TDPLAY, "warmup", "--check"], env_without_cache_dir(NUMBA_CACHE_DIR=mine))
    assert cache_line(r.stdout) == mine and "set by you" in r.stdout
    # a value tdplay set in a parent process for other sources is not the user's choice
    stale = str(tmp_path / "stale")
    r = run([TDPLAY, "warmup", "--check"],
            env_without_cache_dir(NUMBA_CACHE_DIR=stale, TDPLAY_NUMBA_CACHE_DIR=stale))
    assert cache_line(r.stdout) == kernel_cache.package_cache_dir()


def copy_sources(dst):
    for pkg in kernel_cache.SOURCES:
        shutil.copytree(os.path.join(ROOT, pkg), dst / pkg,
                        ignore=shutil.ignore_patterns("__pycache__", "*.npz", "*.pt", "*.txt"))
    (dst / "pyproject.toml").write_text("")


def test_the_folder_changes_when_a_kernel_source_changes_and_only_then(tmp_path):
    copy_sources(tmp_path)
    root = str(tmp_path)
    h0 = kernel_cache.source_hash(root)
    assert h0 == kernel_cache.source_hash(ROOT)           # the contents decide, not where they are
    assert kernel_cache.package_cache_dir(root) == os.path.join(root, ".numba_cache", h0)
    # a callee in another module than the kernel that calls it: numba's own cache would not notice
    callee = tmp_path / "games" / "backgammon" / "kernels.py"
    callee.write_text(callee.read_text() + "\n# changed\n")
    kernel_cache._hashes.pop(root)
    h1 = kernel_cache.source_hash(root)
    assert h1 != h0
    # the stat memo: a later process finds the same hash, and a changed file is hashed again
    kernel_cache._hashes.pop(root)
    assert kernel_cache.source_hash(root) == h1
    # a module no kernel file imports (a report, the trainer's loop): the compiled kernels stay
    (tmp_path / "eval" / "stats.py").write_text("x = 1\n")
    (tmp_path / "training" / "trainer.py").write_text("y = 2\n")
    kernel_cache._hashes.pop(root)
    assert kernel_cache.source_hash(root) == h1
    # a module a kernel file imports at module level (a kernel may read its constants) counts
    engine_game = tmp_path / "engine" / "game.py"
    engine_game.write_text(engine_game.read_text() + "\nCONSTANT = 3\n")
    kernel_cache._hashes.pop(root)
    assert kernel_cache.source_hash(root) not in (h0, h1)


def test_hashing_the_sources_is_cheap():
    """Every import of the package pays it: a stat of each source file and one small read."""
    kernel_cache._hashes.pop(kernel_cache.ROOT, None)
    kernel_cache.source_hash()                            # writes the memo if needed
    times = []
    for _ in range(10):
        kernel_cache._hashes.pop(kernel_cache.ROOT, None)
        t = time.process_time()
        kernel_cache.source_hash()
        times.append(time.process_time() - t)
    assert min(times) < 0.01, times


def test_status_follows_the_index_files_the_warmup_recorded(tmp_path, monkeypatch):
    cache = str(tmp_path)
    src = kernel_cache.game_source_dir("checkers")
    assert src.endswith(os.path.join("games", "checkers"))
    monkeypatch.setattr(kernel_cache, "cache_root", lambda root=ROOT: str(tmp_path / "root"))
    assert kernel_cache.status("checkers", cache)[0] == "cold"
    kernel_cache._write(os.path.join(cache, kernel_cache.RECORD.format("checkers")), {"seconds": 40, "index_files": 3})
    sub = kernel_cache.numba_subdir(cache, src)
    os.makedirs(sub)
    open(os.path.join(sub, "bitboard.gen_moves-1.py311.nbi"), "w").close()
    assert kernel_cache.status("checkers", cache) == ("partial", 40.0)
    assert "up to ~27 s" in kernel_cache.notice_line(["checkers"], cache)   # two thirds still to compile
    for name in ("a-2", "b-3"):
        open(os.path.join(sub, f"search.{name}.py311.nbi"), "w").close()
    assert kernel_cache.status("checkers", cache)[0] == "warm"


def test_a_command_says_so_when_it_must_compile_and_not_when_it_need_not(tmp_path):
    cmd = [TDPLAY, "perft", "checkers", "--depth", "1"]
    cold = run(cmd, env_without_cache_dir(NUMBA_CACHE_DIR=str(tmp_path)))
    assert cold.returncode == 0, cold.stderr
    assert cold.stderr.count("compiling kernels, once") == 1, cold.stderr
    again = run(cmd, env_without_cache_dir(NUMBA_CACHE_DIR=str(tmp_path)))
    assert again.returncode == 0 and "compiling" not in again.stderr, again.stderr
    # a bad argument compiles nothing, so its error stays the only line
    bad = run([TDPLAY, "perft", "checkers", "--depth", "x"], env_without_cache_dir(NUMBA_CACHE_DIR=str(tmp_path / "n")))
    assert bad.returncode == 2 and len(bad.stderr.strip().splitlines()) == 1


def test_warm_records_each_game_and_skips_a_warm_one(tmp_path, monkeypatch):
    from engine.game import GameBase
    from engine.registry import register_game

    monkeypatch.setattr(kernel_cache, "cache_root", lambda root=ROOT: str(tmp_path / "root"))
    monkeypatch.setattr(kernel_cache, "active_dir", lambda: str(tmp_path / "cache"))
    calls = []

    class Probe(GameBase):
        name = "warm_probe"

        def warmup(self):
            calls.append(1)

    register_game("warm_probe", Probe)
    out = io.StringIO()
    assert kernel_cache.warm(["warm_probe"], out=out, jobs=1) == 0
    assert calls == [1] and "warm_probe ..." in out.getvalue()
    record = kernel_cache._read(str(tmp_path / "cache" / kernel_cache.RECORD.format("warm_probe")))
    assert record["index_files"] == 0 and record["seconds"] >= 0
    assert kernel_cache._read(str(tmp_path / "root" / kernel_cache.LAST_RECORD.format("warm_probe"))) == record
    out = io.StringIO()
    kernel_cache.warm(["warm_probe"], out=out, jobs=1)
    assert calls == [1] and "already compiled" in out.getvalue()
    out = io.StringIO()
    kernel_cache.warm(["warm_probe"], force=True, out=out, jobs=1)
    assert calls == [1, 1]


@pytest.mark.parametrize("game", ["backgammon", "checkers"])
def test_play_reaches_its_prompt_without_importing_torch(game):
    probe = ("import sys, io; from scripts.cli import main; sys.stdin = io.StringIO('quit\\n'); "
             f"rc = main(['play', '{game}', '--seed', '1']); "
             "print('TORCH' if 'torch' in sys.modules else 'NO-TORCH', rc)")
    r = run([sys.executable, "-c", probe], dict(os.environ))
    assert r.returncode == 0, r.stderr
    assert r.stdout.split()[-2:] == ["NO-TORCH", "0"], r.stdout[-500:]


def test_the_torch_free_model_reader_gives_torchs_weights():
    import numpy as np

    from engine.value import NumbaMLP, load_model, load_numba_model
    for path, game in (("models/backgammon/model.pt", "backgammon"), ("models/checkers/model.pt", "checkers")):
        fast, info = load_numba_model(os.path.join(ROOT, path), game=game)
        net, ref_info = load_model(os.path.join(ROOT, path), game=game)
        assert info == ref_info
        assert fast.config() == net.config()
        assert np.array_equal(fast.params, NumbaMLP.from_torch(net).params)


def test_the_torch_free_reader_builds_nothing_but_tensors(tmp_path):
    """A pickle naming any other callable is left to torch's weights-only loader, which refuses it."""
    import pickle
    import zipfile

    from engine.value import ModelFileError, _read_plain_model, load_numba_model

    class Evil:
        def __reduce__(self):
            return (os.system, ("echo owned > " + str(tmp_path / "owned"),))

    path = tmp_path / "evil.pt"
    with zipfile.ZipFile(path, "w") as z:
        z.writestr("evil/data.pkl", pickle.dumps({"format": "tdplay-model", "state_dict": Evil()}, protocol=2))
        z.writestr("evil/byteorder", "little")
    assert _read_plain_model(str(path)) is None
    with pytest.raises(ModelFileError):
        load_numba_model(str(path))
    assert not (tmp_path / "owned").exists()


@pytest.mark.slow
@pytest.mark.parametrize("game", ["backgammon", "checkers"])
def test_play_reaches_its_first_prompt_within_3_cpu_seconds_warm(game):
    """CPU seconds of the whole command (start-up, imports, model, first prompt, quit), so that
    other work on a shared machine does not decide the result; on an idle machine wall time is
    about the same."""
    cmd = [TDPLAY, "play", game, "--seed", "1"]
    _cpu_seconds(cmd)                                      # compiles whatever is not cached yet
    best = min(_cpu_seconds(cmd) for _ in range(3))
    assert best < 3.0, best


def _cpu_seconds(cmd):
    import resource

    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    r = run(cmd, dict(os.environ), stdin="quit\n")
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    assert r.returncode == 0, r.stderr
    return (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
