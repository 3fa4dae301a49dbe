# flutterrisk: set-up, demo, tests, benchmarks.
# Needs a Python 3.12 or 3.13 interpreter: python3.12, python3.13 or python3 on PATH, else
# one built by pyenv ($(pyenv root)/versions/3.12.*, 3.13.*); without one it falls back,
# with a warning, to a Python 3.11 (the older PyMC 5 / ArviZ 0.23 stack).
# `make PYTHON=/path/to/python` chooses another.

# Candidates in order of preference; each is run, since pyenv's shims exist for every
# installed version but fail for one that is not selected.
PY_OK := import sys; sys.exit(not (3, 12) <= sys.version_info[:2] <= (3, 13))
PYENV_DIR = $(shell pyenv root 2>/dev/null || echo "$${PYENV_ROOT:-$$HOME/.pyenv}")
PY_CANDIDATES = python3.12 python3.13 python3 \
  $(sort $(wildcard $(PYENV_DIR)/versions/3.12*/bin/python3.12)) \
  $(sort $(wildcard $(PYENV_DIR)/versions/3.13*/bin/python3.13))
PY_NEW = $(firstword $(foreach p,$(PY_CANDIDATES),$(if $(shell $(p) -c '$(PY_OK)' \
  >/dev/null 2>&1 && echo y),$(p))))
# the older, still supported stack (PyMC 5.28 / ArviZ 0.23) when no 3.12/3.13 is found
PY_OLD = $(firstword $(foreach p,python3.11 python3 $(sort $(wildcard \
  $(PYENV_DIR)/versions/3.11*/bin/python3.11)),$(if $(shell $(p) -c \
  'import sys; sys.exit(sys.version_info[:2] != (3, 11))' >/dev/null 2>&1 && echo y),$(p))))
PYTHON ?= $(or $(PY_NEW),$(PY_OLD))
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed-stamp
# Validation data (NASTRAN decks + f06/op4) live outside the project.
export FLUTTERRISK_VALIDATION_DIR ?= $(abspath ../shared/validation)
export NUMBA_CACHE_DIR ?= $(abspath .numba_cache)
export MPLBACKEND ?= Agg
PYTEST_WORKERS ?= 2

.PHONY: venv demo validate chromium test test-slow test-all bench lint typecheck clean

$(BIN)/python:
	@if [ -z "$(PYTHON)" ]; then \
	  echo "make: no Python 3.12, 3.13 or 3.11 found (tried python3.12, python3.13, python3.11," >&2; \
	  echo "  python3 on PATH and pyenv's $(PYENV_DIR)/versions/3.1[123]*). Install one, e.g." >&2; \
	  echo "  'pyenv install 3.12' or 'apt-get install python3.12 python3.12-venv', or point" >&2; \
	  echo "  make at one: make PYTHON=/path/to/python3.12 ..." >&2; exit 1; fi
	@if ! $(PYTHON) -c '$(PY_OK)' 2>/dev/null; then \
	  echo "make: warning: no Python 3.12/3.13 found; using $(PYTHON) ($$($(PYTHON) -V 2>&1))," >&2; \
	  echo "  the older supported stack (PyMC 5.28 / ArviZ 0.23). Install Python 3.12 for the" >&2; \
	  echo "  current one (PyMC 6 / ArviZ 1.x): 'pyenv install 3.12'." >&2; fi
	@echo "make: creating $(VENV) with $(PYTHON) ($$($(PYTHON) -V 2>&1))"
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip

$(STAMP): pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install --quiet -e '.[dev]'
	touch $(STAMP)

venv: $(STAMP)

# the main job on the bundled tail model (~1-2 min); report in out/demo/report.html
demo: $(STAMP)
	$(BIN)/flutterrisk run models/tail/demo/tail_job.toml --out out/demo

# the flutter validation table (ours vs NASTRAN f06 and published values)
validate: $(STAMP)
	$(BIN)/flutterrisk demo --validation

# Debian's chromium for the report's headless-browser test: installed when it can be
# (root or passwordless sudo with apt-get), never a failure (the test is skipped without it)
chromium:
	@if command -v chromium >/dev/null 2>&1 || command -v chromium-browser >/dev/null 2>&1; then :; \
	elif ! command -v apt-get >/dev/null 2>&1; then \
	  echo "make: no apt-get: chromium not installed, the report's browser test is skipped"; \
	elif [ "$$(id -u)" = 0 ]; then \
	  DEBIAN_FRONTEND=noninteractive apt-get install -y -q chromium >/dev/null 2>&1 \
	    || echo "make: apt-get install chromium failed: the report's browser test is skipped"; \
	elif command -v sudo >/dev/null 2>&1 && sudo -n true 2>/dev/null; then \
	  sudo -n env DEBIAN_FRONTEND=noninteractive apt-get install -y -q chromium >/dev/null 2>&1 \
	    || echo "make: apt-get install chromium failed: the report's browser test is skipped"; \
	else echo "make: not root and no sudo: chromium not installed, the report's browser test is skipped"; fi

test: $(STAMP) chromium
	$(BIN)/python -m pytest -n $(PYTEST_WORKERS) --dist loadfile -q

test-slow: $(STAMP)
	$(BIN)/python -m pytest -n $(PYTEST_WORKERS) --dist loadfile -q -m slow

test-all: $(STAMP)
	$(BIN)/python -m pytest -n $(PYTEST_WORKERS) --dist loadfile -q -m 'slow or not slow'

bench: $(STAMP)
	@for f in benchmarks/bench_*.py; do echo "== $$f"; $(BIN)/python $$f || exit 1; done

lint: $(STAMP)
	$(BIN)/ruff check src tests benchmarks analyses models
	$(BIN)/mypy

clean:
	rm -rf $(VENV) .numba_cache .pytest_cache .mypy_cache .ruff_cache out
