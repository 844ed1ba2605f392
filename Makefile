# Two commands for a fresh machine: `make book` and `make test`.
# Both create .venv from the pinned files when it is missing or stale.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
# uv installs the pinned set (pip itself included, pinned in the lock) in seconds; pip
# takes about 50 s for the same files.
UV_PIN := uv==0.9.5
UV := $(BIN)/python -m uv pip

export RERUN_ANALYTICS := false
# Python writes each module's .pyc on its first import and reads it afterwards. Where
# PYTHONDONTWRITEBYTECODE is set (as on the project's machines) every process would compile
# scipy, python-control and cvxpy from source again: 3 s more per process start, and a test
# run starts about 50 (measured: `import aw.cli` 4.9 s without .pyc, 1.7 s with). Empty is
# unset for Python; the .pyc go to .venv and to aw/__pycache__ (ignored by git). Compiling
# the whole environment at install instead (uv --compile-bytecode) costs 14 s.
export PYTHONDONTWRITEBYTECODE :=
export PYDEVD_DISABLE_FILE_VALIDATION := 1

.PHONY: book test kernels unit nbval lint bench clean env

env: $(STAMP)

$(STAMP): requirements.lock pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install -qq --disable-pip-version-check $(UV_PIN)
	$(UV) install -q --python $(BIN)/python -r requirements.lock
	$(UV) install -q --python $(BIN)/python --no-deps --no-build-isolation -e .
	$(BIN)/python -m ipykernel install --sys-prefix --name python3 >/dev/null
	$(BIN)/rerun analytics disable >/dev/null 2>&1 || true
	touch $(STAMP)

# Executes every chapter on every build (execute_notebooks: force in _config.yml, and
# --all drops Sphinx's own cache); a warning, e.g. a raising cell, fails the build.
# tools/build_book.py is `jupyter-book build --all -W --keep-going .` with Sphinx reading two
# chapters at a time (one kernel each, one BLAS thread each, on the two cores).
# tools/check_book.py then reads the pages as a reader would and fails on what must not be
# there (unrendered roles, plumbing cells, wide output lines, duplicate scripts, ...).
# Solver results are stored by the exact data of each SDP (aw.core.lmi.cache) in a directory that
# each run starts empty, so a design the chapters and tests share is solved once per run and
# every figure is still computed in the run; a result read back is re-checked in numpy.
SOLVE_CACHE := $(CURDIR)/_build/.aw_solve_cache

book: $(STAMP)
	rm -rf _build/.jupyter_cache $(SOLVE_CACHE)/book
	AW_SOLVE_CACHE=$(SOLVE_CACHE)/book $(ONE_THREAD) $(BIN)/python tools/build_book.py 2
	$(BIN)/python tools/check_book.py _build/html

# The kernel matrix (tools/blas_kernels): numpy's and scipy's OpenBLAS choose their kernels
# from the CPU, so a tolerance met by one kernel's bits only would pass here and fail on the
# next machine. `make test` runs ruff and every test under the first kernel; `make kernels`
# (CI's second half, .ci/run) runs every chapter under nbval under the first kernel, then the
# number-pinning tests (marker `pins`) and every chapter again under the others. `make book`
# executes every chapter as well (a raising cell fails the build), so the README's two
# commands run every test and every chapter's assertions once. One BLAS thread per process,
# two pytest workers (pytest-xdist) on the two cores.
KERNELS ?= $(shell tools/blas_kernels)
FIRST := $(firstword $(KERNELS))
OTHERS := $(wordlist 2,9,$(KERNELS))
ONE_THREAD := OPENBLAS_NUM_THREADS=1 OMP_NUM_THREADS=1 MKL_NUM_THREADS=1
PYTEST := $(ONE_THREAD) $(BIN)/python -m pytest -p no:randomly -n 2 --dist loadgroup
NBVAL := --nbval --nbval-current-env --nbval-cell-timeout=600

unit: $(STAMP)
	OPENBLAS_CORETYPE=$(FIRST) $(PYTEST) tests

nbval: $(STAMP)
	OPENBLAS_CORETYPE=$(FIRST) $(PYTEST) $(NBVAL) book

lint: $(STAMP)
	$(BIN)/ruff check aw tests benchmarks tools

test: $(STAMP) lint
	rm -rf $(SOLVE_CACHE)/test
	AW_SOLVE_CACHE=$(SOLVE_CACHE)/test/$(FIRST) OPENBLAS_CORETYPE=$(FIRST) $(PYTEST) tests
	mkdir -p $(SOLVE_CACHE)/test && touch $(SOLVE_CACHE)/test/.fresh

# After `make test` in the same checkout (as .ci/run does) the first kernel's chapters read
# the SDP results of that run's tests (chapter 5's Table I from the regression test's); run
# alone, each kernel's cache starts empty.
kernels: $(STAMP)
	@test -f $(SOLVE_CACHE)/test/.fresh || rm -rf $(SOLVE_CACHE)/test
	rm -f $(SOLVE_CACHE)/test/.fresh
	@echo "kernel matrix: the chapters under OPENBLAS_CORETYPE=$(FIRST)"
	AW_SOLVE_CACHE=$(SOLVE_CACHE)/test/$(FIRST) OPENBLAS_CORETYPE=$(FIRST) \
	  $(PYTEST) $(NBVAL) book
	@for k in $(OTHERS); do \
	  echo "kernel matrix: the pinning tests and the chapters under OPENBLAS_CORETYPE=$$k"; \
	  AW_SOLVE_CACHE=$(SOLVE_CACHE)/test/$$k OPENBLAS_CORETYPE=$$k \
	    $(PYTEST) $(NBVAL) -m pins tests book || exit 1; \
	done

bench: $(STAMP)
	$(BIN)/python benchmarks/bench_synthesis.py

clean:
	rm -rf _build
