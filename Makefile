# Every target creates .venv first if it is missing; all are safe to re-run.
PY ?= python3.11
VENV := .venv
BIN := $(VENV)/bin
# The numba cache folder (.numba_cache/<hash of the sources>) is chosen by the package itself
# (engine/kernel_cache.py), the same for make, the tdplay command and the tests.

.PHONY: setup demo test test-slow bench egdb clean

$(BIN)/tdplay: pyproject.toml
	@test -x $(BIN)/python || $(PY) -m venv $(VENV) || python3 -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip
	@# CPU build of torch first, so the dependency resolver does not pull a multi-GB CUDA build
	$(BIN)/python -m pip install -q "torch==2.13.0"
	$(BIN)/python -m pip install -q -e ".[dev,gnubg,ray]"
	@touch $(BIN)/tdplay

# compile every game's kernels once (returns at once when they are cached); a failure only means
# that commands compile on first use, so it does not stop the targets that depend on setup
setup: $(BIN)/tdplay
	@$(BIN)/tdplay warmup || echo "tdplay warmup failed: kernels will compile on first use"

demo: setup
	$(BIN)/tdplay demo

test: setup
	$(BIN)/python -m pytest -q

test-slow: setup
	$(BIN)/python -m pytest -q -m slow

bench: setup
	$(BIN)/tdplay bench all

# the checkers endgame databases of up to 5 pieces (about 3.5 minutes, 60 MB in ~/.cache/tdplay/egdb/checkers;
# resumable); the alpha-beta agents probe them once built
egdb: setup
	$(BIN)/tdplay egdb checkers build --pieces 5

clean:
	rm -rf $(VENV) .numba_cache build *.egg-info
