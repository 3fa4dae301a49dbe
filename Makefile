# flutterrisk: set-up, demo, tests, benchmarks.
# Needs a Python 3.12, the interpreter the lock file is made and tested for: python3.12 or
# python3 on PATH, else one built by pyenv ($(pyenv root)/versions/3.12.*).
# `make PYTHON=/path/to/python` chooses another (with a warning when it is not 3.12).
#
# .venv is installed from the lock, $(LOCK): the exact version of every package, the
# transitive ones and the [dev] extra included. `make lock` regenerates it from a fresh
# resolution of pyproject.toml's ranges; `make test-latest` runs the tests on that fresh
# resolution without writing it (docs/DEPENDENCIES.md).

# Candidates in order of preference; each is run, since pyenv's shims exist for every
# installed version but fail for one that is not selected.
PY_OK := import sys; sys.exit(sys.version_info[:2] != (3, 12))
PYENV_DIR = $(shell pyenv root 2>/dev/null || echo "$${PYENV_ROOT:-$$HOME/.pyenv}")
PY_CANDIDATES = python3.12 python3 \
  $(sort $(wildcard $(PYENV_DIR)/versions/3.12*/bin/python3.12))
PYTHON ?= $(firstword $(foreach p,$(PY_CANDIDATES),$(if $(shell $(p) -c '$(PY_OK)' \
  >/dev/null 2>&1 && echo y),$(p))))
LOCK   := locks/py3.12.txt
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed-stamp
# a fresh resolution of pyproject.toml's ranges (make lock, make test-latest)
VENV_LATEST := .venv-latest
# Validation data (NASTRAN decks + f06/op4) live outside the project.
export FLUTTERRISK_VALIDATION_DIR ?= $(abspath ../shared/validation)
export NUMBA_CACHE_DIR ?= $(abspath .numba_cache)
export MPLBACKEND ?= Agg
# tests/test_lock.py compares the installed versions with this file (make's venv only)
export FLUTTERRISK_LOCK_FILE := $(abspath $(LOCK))
PYTEST_WORKERS ?= 2
# more pytest arguments, e.g. make test-latest PYTEST_ARGS='tests/bayes -x'
PYTEST_ARGS ?=

.PHONY: venv demo validate chromium test test-slow test-all bench lint typecheck clean \
  lock venv-latest test-latest docs

# stops when no interpreter is found, warns when it is not the locked 3.12
define CHECK_PYTHON
@if [ -z "$(PYTHON)" ]; then \
  echo "make: no Python 3.12 found (tried python3.12, python3 on PATH and pyenv's" >&2; \
  echo "  $(PYENV_DIR)/versions/3.12*). Install one, e.g. 'pyenv install 3.12' or" >&2; \
  echo "  'apt-get install python3.12 python3.12-venv', or point make at one:" >&2; \
  echo "  make PYTHON=/path/to/python3.12 ..." >&2; exit 1; fi
@if ! $(PYTHON) -c '$(PY_OK)' 2>/dev/null; then \
  echo "make: warning: $(PYTHON) is $$($(PYTHON) -V 2>&1), not the Python 3.12 that" >&2; \
  echo "  $(LOCK) is made and tested for: the install may fail or be untested." >&2; fi
endef

$(BIN)/python:
	$(CHECK_PYTHON)
	@echo "make: creating $(VENV) with $(PYTHON) ($$($(PYTHON) -V 2>&1))"
	$(PYTHON) -m venv $(VENV)

# Installs exactly the lock: pip at its locked version, then every locked package with the
# project in editable mode (pip refuses a lock that breaks pyproject's ranges), then
# removes whatever an earlier lock had installed that this one no longer has.
$(STAMP): pyproject.toml $(LOCK) | $(BIN)/python
	$(BIN)/python -m pip install --quiet --upgrade -c $(LOCK) pip
	$(BIN)/python -m pip install --quiet -r $(LOCK) -e '.[dev]'
	@extra=$$($(BIN)/python -m pip freeze --all --exclude-editable | grep -vxF -f $(LOCK) \
	  | sed 's/==.*//'); if [ -n "$$extra" ]; then \
	  echo "make: removing packages not in $(LOCK):" $$extra; \
	  $(BIN)/python -m pip uninstall --quiet -y $$extra; fi
	$(BIN)/python -m pip check
	touch $(STAMP)

venv: $(STAMP)

# the main job on the bundled tail model (~3-4 min); report in out/demo/report.html
demo: $(STAMP)
	$(BIN)/flutterrisk run models/tail/demo/tail_job.toml --out out/demo

# the flutter validation table (ours vs NASTRAN f06 and published values)
validate: $(STAMP)
	$(BIN)/flutterrisk demo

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
	$(BIN)/python -m pytest -n $(PYTEST_WORKERS) --dist loadfile -q $(PYTEST_ARGS)

test-slow: $(STAMP)
	$(BIN)/python -m pytest -n $(PYTEST_WORKERS) --dist loadfile -q -m slow $(PYTEST_ARGS)

test-all: $(STAMP)
	$(BIN)/python -m pytest -n $(PYTEST_WORKERS) --dist loadfile -q -m 'slow or not slow' $(PYTEST_ARGS)

bench: $(STAMP)
	@for f in benchmarks/bench_*.py; do echo "== $$f"; $(BIN)/python $$f || exit 1; done

# the API documentation (Sphinx + numpydoc, docs/conf.py): any warning fails the build
docs: $(STAMP)
	$(BIN)/python -m sphinx -b html -W --keep-going -q docs docs/_build/html
	@echo "make: the API documentation is in docs/_build/html/index.html"

lint: $(STAMP)
	$(BIN)/ruff check src tests benchmarks analyses models docs
	$(BIN)/mypy

# A fresh venv with the newest versions pyproject.toml's ranges allow today (always built
# anew, so that nothing of an earlier resolution stays).
venv-latest:
	$(CHECK_PYTHON)
	rm -rf $(VENV_LATEST)
	$(PYTHON) -m venv $(VENV_LATEST)
	$(VENV_LATEST)/bin/python -m pip install --quiet --upgrade pip
	$(VENV_LATEST)/bin/python -m pip install --quiet -e '.[dev]'
	$(VENV_LATEST)/bin/python -m pip check

# Regenerates $(LOCK) from that fresh resolution; review `git diff $(LOCK)`, then `make`
# re-installs .venv from it.
lock: venv-latest
	@{ echo "# flutterrisk lock: every package make installs into .venv, at exact versions"; \
	  echo "# (pyproject.toml's dependencies and [dev] extra with all their dependencies)."; \
	  echo "# For $$($(VENV_LATEST)/bin/python -V) on $$(uname -s) $$(uname -m). Do not edit: regenerate"; \
	  echo "# with 'make lock' (docs/DEPENDENCIES.md). Resolved $$(date -u +%Y-%m-%d)."; \
	  $(VENV_LATEST)/bin/python -m pip freeze --all --exclude-editable \
	    | LC_ALL=C sort -f; } > $(LOCK).tmp
	mv $(LOCK).tmp $(LOCK)
	@git diff --stat -- $(LOCK) 2>/dev/null || true

# The default test suite on that fresh resolution, to see drift from the lock early (not
# part of .ci/run). Prints how the resolution differs from the lock, then runs pytest.
test-latest: venv-latest chromium
	@echo "make: $(VENV_LATEST) against $(LOCK) (< locked, > newest today):"
	@$(VENV_LATEST)/bin/python -m pip freeze --all --exclude-editable | LC_ALL=C sort -f \
	  | diff -I '^#' $(LOCK) - || true
	FLUTTERRISK_LOCK_FILE= NUMBA_CACHE_DIR=$(abspath .numba_cache-latest) \
	  $(VENV_LATEST)/bin/python -m pytest -n $(PYTEST_WORKERS) --dist loadfile -q $(PYTEST_ARGS)

clean:
	rm -rf $(VENV) $(VENV_LATEST) .numba_cache .numba_cache-latest .pytest_cache .mypy_cache .ruff_cache out \
	  docs/_build docs/analyses
