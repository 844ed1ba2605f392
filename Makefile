# Two commands for a fresh machine: `make book` and `make test`.
# Both create .venv from the pinned files when it is missing or stale.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

export RERUN_ANALYTICS := false
export PYDEVD_DISABLE_FILE_VALIDATION := 1

.PHONY: book test unit nbval lint bench clean env

env: $(STAMP)

$(STAMP): requirements.lock pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install -qq --upgrade pip
	$(BIN)/python -m pip install -qq -r requirements.lock
	$(BIN)/python -m pip install -qq --no-deps --no-build-isolation -e .
	$(BIN)/python -m ipykernel install --sys-prefix --name python3 >/dev/null
	$(BIN)/rerun analytics disable >/dev/null 2>&1 || true
	touch $(STAMP)

# Executes every chapter on every build (execute_notebooks: force in _config.yml, and
# --all drops Sphinx's own cache); a warning, e.g. a raising cell, fails the build.
# tools/check_book.py then reads the pages as a reader would and fails on what must not be
# there (unrendered roles, plumbing cells, wide output lines, duplicate scripts, ...).
book: $(STAMP)
	rm -rf _build/.jupyter_cache
	$(BIN)/jupyter-book build --all -W --keep-going .
	$(BIN)/python tools/check_book.py _build/html

unit: $(STAMP)
	$(BIN)/python -m pytest tests

nbval: $(STAMP)
	$(BIN)/python -m pytest --nbval --nbval-current-env --nbval-cell-timeout=600 -p no:randomly book

lint: $(STAMP)
	$(BIN)/ruff check aw tests benchmarks

test: $(STAMP) lint unit nbval

bench: $(STAMP)
	$(BIN)/python benchmarks/bench_synthesis.py

clean:
	rm -rf _build
