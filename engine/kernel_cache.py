"""One numba cache for every entry point, keyed to the version of the sources.

Every ``@njit(cache=True)`` kernel of tdplay is compiled once and then loaded from disk. Numba's own
cache checks only the file a kernel is written in, not the kernels it calls in other modules, so an
edited callee could leave a stale compiled caller behind. Each version of the kernel sources therefore
gets a cache folder of its own, ``.numba_cache/<hash>`` in the repository root (or
``~/.cache/tdplay/numba/<hash>`` for an installed, read-only copy). The hash covers the files that
define cached kernels and every project module they import, directly or not (a kernel may read a
constant from one): editing a command, a report or the trainer's Python loop keeps the cache.

``configure()`` runs when ``engine`` is first imported, so the ``tdplay`` command, the tests and
``python -c "import games.backgammon ..."`` all use the same folder. It only sets
``NUMBA_CACHE_DIR``: a value the user set (anything tdplay did not put there itself) wins.

``tdplay warmup`` (run by ``make setup``) compiles every game's kernels once through each game's
``warmup()`` and records how long that took, so that a command which finds the cache cold for its
game can say how long the first compilation will take (``announce_compiles``).
"""
from __future__ import annotations

import ast
import hashlib
import json
import os
import sys
import time
from typing import IO, Iterable

from engine.files import atomic_write

# the sources whose kernels are cached (scripts and tests hold none)
SOURCES = ("engine", "games", "training", "eval")
# the repository (or site-packages) folder holding the packages; as numba sees module paths
ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
# marks a NUMBA_CACHE_DIR that tdplay set itself (a child process inherits it; it is recomputed)
_OURS = "TDPLAY_NUMBA_CACHE_DIR"
RECORD = "tdplay-warmup-{}.json"     # in a cache folder: what warming it took for a game
LAST_RECORD = "last-warmup-{}.json"  # in the cache root: a game's latest warm-up, for estimates

_hashes: dict[str, tuple[str, dict[str, int]]] = {}
MEMO = "source-hash-memo.json"       # in the cache root: the hash of the last file list and stat


def _files(root: str) -> list[str]:
    out = []
    for pkg in SOURCES:
        for dirpath, dirnames, filenames in os.walk(os.path.join(root, pkg)):
            dirnames[:] = sorted(d for d in dirnames if d != "__pycache__" and not d.startswith("."))
            out += [os.path.join(dirpath, n) for n in sorted(filenames) if n.endswith(".py")]
    return out


def _imported_modules(path: str, root: str, data: bytes) -> list[str]:
    """The dotted names a source file imports at module level (relative ones resolved)."""
    try:
        tree = ast.parse(data, filename=path)
    except SyntaxError:
        return []
    package = os.path.relpath(os.path.dirname(path), root).replace(os.sep, ".")
    names: list[str] = []
    # module-level imports only: a kernel can read a module's globals, not a function's locals
    nodes = list(tree.body)
    top: list[ast.stmt] = []
    while nodes:
        node = nodes.pop()
        top.append(node)
        if isinstance(node, (ast.If, ast.Try)):
            nodes += node.body + node.orelse + getattr(node, "finalbody", [])
            nodes += [s for h in getattr(node, "handlers", []) for s in h.body]
    for node in top:
        if isinstance(node, ast.Import):
            names += [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                parts = package.split(".")
                parts = parts[: len(parts) - node.level + 1]
                base = ".".join(parts + ([base] if base else []))
            names.append(base)
            names += [f"{base}.{alias.name}" for alias in node.names]
    return names


def _kernel_closure(root: str, contents: dict[str, bytes]) -> set[str]:
    """The files defining cached kernels plus every project file they import, directly or not."""
    by_module: dict[str, str] = {}
    for path in contents:
        rel = os.path.relpath(path, root)[: -len(".py")].replace(os.sep, ".")
        by_module[rel[: -len(".__init__")] if rel.endswith(".__init__") else rel] = path
    todo = [p for p, data in contents.items() if b"cache=True" in data]
    seen: set[str] = set()
    while todo:
        path = todo.pop()
        if path in seen:
            continue
        seen.add(path)
        for name in _imported_modules(path, root, contents[path]):
            parts = name.split(".")
            # a module and the packages above it (their __init__ runs on import)
            for i in range(1, len(parts) + 1):
                target = by_module.get(".".join(parts[:i]))
                if target is not None and target not in seen:
                    todo.append(target)
    return seen


def _scan(root: str) -> tuple[str, dict[str, int]]:
    """(hash of the kernel sources under ``root``, cached-kernel count per source folder).

    Reading every file costs tens of milliseconds on a busy machine, so the result is memoised in
    the cache root under the files' paths, sizes and modification times (a few stat calls); any
    change to those reads and hashes the contents again."""
    if root in _hashes:
        return _hashes[root]
    files = _files(root)
    stamp = hashlib.blake2b(digest_size=16)
    for path in files:
        st = os.stat(path)
        stamp.update(f"{path}\0{st.st_size}\0{st.st_mtime_ns}\0".encode())
    memo_path = os.path.join(cache_root(root), MEMO)
    memo = _read(memo_path)
    if memo.get("stamp") == stamp.hexdigest() and isinstance(memo.get("kernels"), dict):
        _hashes[root] = (str(memo["hash"]), {str(k): int(v) for k, v in memo["kernels"].items()})
        return _hashes[root]
    h = hashlib.blake2b(digest_size=8)
    kernels: dict[str, int] = {}
    contents: dict[str, bytes] = {}
    for path in files:
        with open(path, "rb") as f:
            contents[path] = f.read()
        n = contents[path].count(b"cache=True")
        if n:
            kernels[os.path.dirname(path)] = kernels.get(os.path.dirname(path), 0) + n
    for path in sorted(_kernel_closure(root, contents)):
        h.update(os.path.relpath(path, root).replace(os.sep, "/").encode() + b"\0")
        h.update(contents[path])
        h.update(b"\0")
    _hashes[root] = (h.hexdigest(), kernels)
    _write(memo_path, {"stamp": stamp.hexdigest(), "hash": h.hexdigest(), "kernels": kernels})
    return _hashes[root]


def source_hash(root: str = ROOT) -> str:
    """A hash of the kernel files and the project modules they import (relative paths, contents)."""
    return _scan(root)[0]


def cache_root(root: str = ROOT) -> str:
    """``<repo>/.numba_cache`` for a checkout, else a user cache folder."""
    if os.path.isfile(os.path.join(root, "pyproject.toml")) and os.access(root, os.W_OK):
        return os.path.join(root, ".numba_cache")
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return os.path.join(base, "tdplay", "numba")


def package_cache_dir(root: str = ROOT) -> str:
    """The folder tdplay picks for this version of the sources."""
    return os.path.join(cache_root(root), source_hash(root))


def user_cache_dir() -> str | None:
    """A NUMBA_CACHE_DIR the user set (not one tdplay set for this or a parent process)."""
    value = os.environ.get("NUMBA_CACHE_DIR", "")
    if not value or value == os.environ.get(_OURS):
        return None
    return value


def configure() -> str:
    """Point numba's cache at the folder for this source version unless the user chose one; return
    the folder in use. Safe to call more than once, and after numba was imported."""
    chosen = user_cache_dir()
    if chosen is None:
        chosen = package_cache_dir()
        os.environ["NUMBA_CACHE_DIR"] = chosen
        os.environ[_OURS] = chosen
    config = sys.modules.get("numba.core.config")
    if config is not None and getattr(config, "CACHE_DIR", None) != chosen:
        config.reload_config()
    return chosen


def active_dir() -> str:
    """The cache folder numba writes to in this process."""
    config = sys.modules.get("numba.core.config")
    if config is not None and getattr(config, "CACHE_DIR", ""):
        return config.CACHE_DIR
    return os.environ.get("NUMBA_CACHE_DIR") or package_cache_dir()


def _short(path: str) -> str:
    try:
        rel = os.path.relpath(path)
    except ValueError:
        return path
    return rel if not rel.startswith("..") else path


# --- how warm is a game's part of the cache -------------------------------------------------------
def numba_subdir(cache_dir: str, source_dir: str) -> str:
    """Where numba keeps the kernels of the modules in ``source_dir`` (its cache locator's rule)."""
    source_dir = os.path.abspath(source_dir)
    digest = hashlib.sha1(source_dir.encode()).hexdigest()
    return os.path.join(cache_dir, f"{os.path.basename(source_dir)}_{digest}")


def game_source_dir(name: str) -> str | None:
    """The package folder of a registered game, found without importing the game."""
    from importlib.metadata import entry_points
    from importlib.util import find_spec

    for ep in [*entry_points(group="tdplay.games"), *entry_points(group="tdplay.environments")]:
        if ep.name == name:
            module = ep.value.split(":")[0]
            try:
                spec = find_spec(module)
            except (ImportError, ValueError):
                return None
            if spec is None or not spec.origin:
                return None
            if spec.submodule_search_locations:
                return os.path.abspath(list(spec.submodule_search_locations)[0])
            return os.path.dirname(os.path.abspath(spec.origin))
    return None


def index_files(cache_dir: str, source_dir: str) -> int:
    """How many kernels of ``source_dir``'s modules the cache folder holds."""
    try:
        return sum(1 for f in os.listdir(numba_subdir(cache_dir, source_dir)) if f.endswith(".nbi"))
    except OSError:
        return 0


def _read(path: str) -> dict:
    try:
        with open(path) as f:
            data = json.load(f)
        return data if isinstance(data, dict) else {}
    except (OSError, ValueError):
        return {}


def _write(path: str, data: dict) -> None:
    try:
        os.makedirs(os.path.dirname(path), exist_ok=True)
        with atomic_write(path, "w") as f:
            json.dump(data, f, indent=1, sort_keys=True)
    except OSError:
        pass


def _record(name: str, cache_dir: str) -> dict:
    """What the warm-up of this folder took for ``name``, else the latest warm-up elsewhere."""
    return (_read(os.path.join(cache_dir, RECORD.format(name)))
            or _read(os.path.join(cache_root(), LAST_RECORD.format(name))))


def status(name: str, cache_dir: str | None = None) -> tuple[str, float | None]:
    """("warm" | "partial" | "cold", estimated seconds to compile or None) for game ``name``.

    Cold: none of the game's kernels are in the folder. Partial: fewer than the last warm-up
    compiled. The estimate is what the last ``tdplay warmup`` of this game took."""
    cache_dir = cache_dir or active_dir()
    src = game_source_dir(name)
    if src is None:
        return "warm", None
    rec = _record(name, cache_dir) or {}
    has_kernels = _scan(ROOT)[1].get(src, 0) > 0 if src.startswith(ROOT) else True
    expected = int(rec.get("index_files", 1 if has_kernels else 0))
    n = index_files(cache_dir, src)
    seconds = rec.get("seconds")
    if n >= expected:
        return "warm", None
    return ("cold" if n == 0 else "partial"), (float(seconds) if seconds is not None else None)


_NOTICE = "TDPLAY_COMPILE_NOTICE"   # "<token>:<game>,<game>": set by a command, inherited by its workers


def _estimate(names: list[str], cache_dir: str) -> float | None:
    """Seconds the last warm-up of these games took, scaled by the share of their kernels not cached."""
    total = 0.0
    for name in names:
        src = game_source_dir(name)
        rec = _record(name, cache_dir)
        if src is None or not rec or rec.get("seconds") is None:
            if src is not None and _scan(ROOT)[1].get(src, 1):
                return None
            continue
        expected = max(1, int(rec.get("index_files", 1)))
        missing = max(0, expected - index_files(cache_dir, src)) / expected
        total += float(rec["seconds"]) * missing
    return total


def notice_line(names: list[str], cache_dir: str | None = None) -> str:
    cache_dir = cache_dir or active_dir()
    seconds = _estimate(names, cache_dir)
    if seconds is None:
        estimate = ": a minute or so"
    elif seconds >= 1:
        estimate = f": up to ~{round(seconds)} s"
    else:   # every kernel the warm-up compiles is cached: a new signature, or an edited file's kernel
        estimate = ""
    games = f"{', '.join(names)}; " if names else ""
    return (f"tdplay: compiling kernels, once{estimate} ({games}cache {_short(cache_dir)}; "
            "'tdplay warmup' compiles every game's)")


def announce_compiles(names: Iterable[str]) -> None:
    """From now on, the first time numba has to compile a kernel (a cache miss, not a load) in this
    process or in a worker process it starts, print ``notice_line`` once to stderr, before the
    compilation starts. Warm commands print nothing."""
    os.environ[_NOTICE] = f"{os.getpid()}-{time.time_ns()}:{','.join(names)}"
    _listen()


def _listen() -> None:
    """Install the compile listener if a command asked for one (``announce_compiles``)."""
    spec = os.environ.get(_NOTICE)
    if not spec or getattr(_listen, "installed", False):
        return
    from numba.core import event

    token, _, names = spec.partition(":")

    class FirstCompile(event.Listener):
        done = False

        def on_start(self, ev):
            if self.done:
                return
            self.done = True
            cache_dir = active_dir()
            try:   # once per command, whichever of its processes compiles first
                os.makedirs(cache_dir, exist_ok=True)
                os.close(os.open(os.path.join(cache_dir, f".notice-{token}"), os.O_CREAT | os.O_EXCL | os.O_WRONLY))
            except FileExistsError:
                return
            except OSError:
                pass
            print(notice_line([n for n in names.split(",") if n], cache_dir), file=sys.stderr, flush=True)

        def on_end(self, ev):
            pass

    event.register("numba:compile", FirstCompile())
    _listen.installed = True
    if token.startswith(f"{os.getpid()}-"):   # the command's own process tidies the marker up
        import atexit

        atexit.register(lambda: _remove(os.path.join(active_dir(), f".notice-{token}")))


def _remove(path: str) -> None:
    try:
        os.remove(path)
    except OSError:
        pass


def report(names: Iterable[str] | None = None, out: IO[str] | None = None) -> None:
    """The folder numba uses here and how warm each game's part of it is (``tdplay warmup --check``)."""
    import numba  # noqa: F401  (so that the folder printed is the one numba itself reads)

    from engine.registry import game_names

    out = out if out is not None else sys.stdout
    names = list(names) if names is not None else game_names()
    whose = "NUMBA_CACHE_DIR, set by you" if user_cache_dir() else "this version of the sources"
    print(f"cache: {active_dir()}", file=out)
    print(f"({whose})", file=out)
    for name in names:
        state, seconds = status(name)
        src = game_source_dir(name)
        n = index_files(active_dir(), src) if src else 0
        est = f", ~{round(seconds)} s to compile" if seconds is not None and state != "warm" else ""
        print(f"  {name:<12} {state} ({n} kernels cached{est})", file=out)


# --- warming ----------------------------------------------------------------------------------------
def warm(names: Iterable[str] | None = None, force: bool = False, out: IO[str] | None = None,
         jobs: int | None = None) -> int:
    """Compile each game's kernels once (its ``warmup()``), with a progress line per game, and record
    the time and kernel count for ``status``. With ``jobs`` > 1 (default: the cores this process may
    use) games are warmed side by side in child processes. Returns the number of games that failed."""
    from engine.registry import game_names

    out = out if out is not None else sys.stderr
    names = list(names) if names is not None else game_names()
    cache_dir = active_dir()
    todo = []
    print(f"warming numba kernels in {_short(cache_dir)} (once per version of the sources)", file=out, flush=True)
    for name in names:
        if not force and status(name, cache_dir)[0] == "warm" and \
                _read(os.path.join(cache_dir, RECORD.format(name))):
            print(f"  {name}: already compiled", file=out, flush=True)
        else:
            todo.append(name)
    if jobs is None:
        jobs = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)
    if jobs <= 1 or len(todo) <= 1:
        return sum(not _warm_one(name, cache_dir, out) for name in todo)
    import subprocess
    from concurrent.futures import ThreadPoolExecutor

    def child(name: str) -> tuple[int, str]:
        code = f"import sys; from engine import kernel_cache as k; sys.exit(0 if k._warm_one({name!r}) else 1)"
        r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
        return r.returncode, (r.stderr.strip() or f"  {name} ... failed (exit status {r.returncode})")

    from concurrent.futures import as_completed

    print(f"  {', '.join(todo)}: {min(jobs, len(todo))} processes side by side", file=out, flush=True)
    failed = 0
    with ThreadPoolExecutor(jobs) as pool:
        for future in as_completed([pool.submit(child, name) for name in todo]):
            rc, text = future.result()
            print(text, file=out, flush=True)
            failed += rc != 0
    return failed


def _warm_one(name: str, cache_dir: str | None = None, out: IO[str] | None = None) -> bool:
    from engine.registry import load_game

    out = out if out is not None else sys.stderr
    cache_dir = cache_dir or active_dir()
    print(f"  {name} ...", end="", file=out, flush=True)
    t0, c0 = time.perf_counter(), time.process_time()
    try:
        load_game(name).warmup()
    except Exception as e:  # noqa: BLE001 - one game's failure must not stop the others
        print(f" failed after {time.perf_counter() - t0:.0f} s: {type(e).__name__}: {e}", file=out, flush=True)
        return False
    seconds = time.perf_counter() - t0
    src = game_source_dir(name)
    n = index_files(cache_dir, src) if src else 0
    rec = {"seconds": round(seconds, 1), "cpu_seconds": round(time.process_time() - c0, 1), "index_files": n}
    _write(os.path.join(cache_dir, RECORD.format(name)), rec)
    _write(os.path.join(cache_root(), LAST_RECORD.format(name)), rec)
    print(f" {seconds:.0f} s (CPU {rec['cpu_seconds']:.0f} s; {n} kernels)", file=out, flush=True)
    return True
